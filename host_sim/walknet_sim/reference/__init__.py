"""Float reference models of the firmware modules (the golden models the C code is checked against)."""
