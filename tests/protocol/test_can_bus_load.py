"""Bus load of the protocol from the DBC, worst-case bit stuffing (docs/can_protocol.md)."""
from walknet_sim import protocol


def test_frame_bits_known_values():
    # classic 11-bit frames incl. 3 bit interframe space: 8 bytes = 111 bits, 135 stuffed
    assert protocol.frame_bits(8, worst_case_stuffing=False) == 111
    assert protocol.frame_bits(8) == 135
    assert protocol.frame_bits(0) == 55
    assert protocol.frame_bits(3) == 85


def test_bus_load_sums_the_cycle_times(db):
    r = protocol.bus_load(db)
    expect = 6 * 100 * 135 + 50 * 85 + 6 * 10 * protocol.frame_bits(7) + 6 * 1 * 135
    assert r["bits_per_s"] == expect
    assert r["bus_load_500k"] == expect / 500_000
    assert r["bus_load_1M"] == expect / 1_000_000
    assert "EMERGENCY_STOP" not in r["messages"]  # events are not steady-state load


def test_target_at_most_20_percent_of_500k(db):
    assert protocol.bus_load_500k(db) <= 0.20


def test_compact_layout_not_larger(db):
    for m in db.messages:
        assert protocol.compact_dlc(m) <= m.length
    assert protocol.compact_dlc(db.get_message_by_name("LEG_STATE_L1")) == 8  # 61 bits of signals
    assert protocol.bus_load(db, compact=True)["bits_per_s"] <= protocol.bus_load(db)["bits_per_s"]
