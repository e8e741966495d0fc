"""Check 5 inside the VM: walknet-flash over a real kernel CAN bus (python-can's socketcan
interface on vcan2), against six host builds of the C bootloader (walknet_sim.flash.hostrig,
which talks socketcan too). The same update as tests/flash/test_flash_six.py on the virtual
bus, but through AF_CAN sockets, the kernel's loopback and can-isotp's socket timing.
RESULTS/flash.json has the exit code, the tool's output and, per leg, whether its application
region equals the image (state VALID), whether its config page is unchanged and its mode; the
host asserts (tests/socketcan/check_vm_results.py)."""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
import time
from pathlib import Path

from walknet_sim import protocol
from walknet_sim.flash import cli, image
from walknet_sim.flash.contract import constants
from walknet_sim.flash.hostrig import HostRig

import guest_common as g

CHANNEL = "vcan2"


def main() -> int:
    c = constants()
    tmp = Path(tempfile.mkdtemp(prefix="flash-", dir=os.environ.get("TMPDIR")))
    old = image.synthetic(2 * 1024, 0x010000, c.WN_HW_ID_HOST_MODEL, seed=21, state=c.WN_IMAGE_STATE_VALID)
    new = image.synthetic(4 * 1024 + 512, 0x010100, c.WN_HW_ID_HOST_MODEL, seed=22)
    path = tmp / "walknet-leg.bin"
    path.write_bytes(new)
    st = c.WN_IMAGE_HEADER_OFFSET + c.HEADER_FIELDS["state"][0]
    want = new[:st] + c.WN_IMAGE_STATE_VALID.to_bytes(4, "little") + new[st + 4:]
    out = io.StringIO()
    with HostRig(tmp / "rig", image=old, interface="socketcan", channel=CHANNEL) as rig:
        configs = {leg: rig.config_page(leg) for leg in protocol.LEGS}
        t0 = time.monotonic()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            # emulated CPU beside other work: wider waits than on a real tester (P2, P2*, N_Bs,
            # N_Cr + 5 s), and attempts enough for a leg (a thread of this same starved process)
            # that answers too late: measured at a load average of 11 to 13, five of six legs
            # failed with "no response" after 2 s margins and 2 attempts
            rc = cli.main(["write", str(path), "--legs", "all", "--interface", "socketcan",
                           "--channel", CHANNEL, "--no-progress", "--timeout-margin", "5.0",
                           "--attempts", "4"])
        seconds = time.monotonic() - t0
        time.sleep(0.3)
        legs = {leg: {"region_ok": rig.app_region(leg, len(want)) == want,
                      "config_ok": rig.config_page(leg) == configs[leg],
                      "mode": rig.mode(leg)} for leg in protocol.LEGS}
    g.write("flash.json", {"exit": rc, "seconds": seconds, "output": out.getvalue(), "legs": legs,
                                "image_bytes": len(new), "channel": CHANNEL})
    print(out.getvalue())
    return 0 if rc == 0 and all(v["region_ok"] and v["config_ok"] for v in legs.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
