"""Shared fixtures of the protocol tests: the DBC and the host firmware library."""
import pytest

from walknet_sim import protocol


@pytest.fixture(scope="session")
def db():
    return protocol.load_dbc()


@pytest.fixture(scope="session")
def fw():
    from walknet_sim.firmware import Firmware
    try:
        return Firmware()
    except FileNotFoundError as e:  # a missing library is a broken build, not a reason to skip
        pytest.fail(f"host library not built ({e}): run `make host` or `make test`")
