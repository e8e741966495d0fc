"""The golden vectors: regenerated from the DBC they are the committed file, and cantools
encodes and decodes every one of them (the C tests check the same bytes)."""
import importlib.util
import json

from walknet_sim.paths import ROOT

GOLDEN = ROOT / "can_protocol" / "golden_vectors.json"


def _make_golden():
    spec = importlib.util.spec_from_file_location("make_golden", ROOT / "can_protocol/tools/make_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_regenerated_vectors_equal_committed():
    mg = _make_golden()
    assert mg.dumps(mg.golden(ROOT / "can_protocol" / "walknet.dbc")) == GOLDEN.read_text()


def test_every_vector_byte_for_byte(db):
    vs = json.loads(GOLDEN.read_text())["vectors"]
    assert {v["message"] for v in vs} == {m.name for m in db.messages}
    for v in vs:
        m = db.get_message_by_name(v["message"])
        data = bytes.fromhex(v["data"])
        assert m.frame_id == v["frame_id"] and len(data) == v["dlc"] == m.length
        assert m.encode(v["raw"], scaling=False) == data
        assert m.encode(v["signals"]) == data  # physical values round-trip too
        assert m.decode(data, scaling=False, decode_choices=False) == v["raw"]
        for name, q in v.get("q16", {}).items():
            assert abs(q / 65536 - v["signals"][name]) <= 0.5 / 65536 + 1e-12
