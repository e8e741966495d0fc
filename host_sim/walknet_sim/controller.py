"""The [controller] table of a scenario: the firmware's own configuration (wn_config_t of
firmware/include/walknet/config.h), set by its C field names, passed to each leg through its
config struct (never by rebuilding the firmware).

    [controller]
    state_net = "mixed"            # excitatory | inhibitory | mixed (Figs 3a, 2, Table 1)
    mmc_iterations = 6
    [controller.coordination]      # every leg
    r2_contra = 0.3
    [controller.R2.movement]       # one leg (L1 ... R3), over the table for every leg
    swing_speed = 0.45

A sweep names the same fields with dots: "controller.coordination.r2_contra",
"controller.R2.movement.swing_speed".

    [controller]
    preset = "paper"               # the paper's controller alone: every addition off

`preset` picks the config the fields start from: "defaults" (wn_config_default: the paper's
controller plus the additions of docs/firmware.md section 3) or "paper" (wn_config_paper:
every addition off); `walknet-sim run --controller paper` sets it from the command line.

Values are in the units config.h gives (the Q16 fields as SI floats, the integer fields as
integers, state_net by name). The names come from the header through cffi and the legal
ranges from the firmware's wn_config_check, so nothing is listed here a second time. Not
settable: `leg` and `geometry` (they are the robot the plant is built from) and
`movement.control_period_ms` (the harness's tick and the bus's cycle times).
"""
from __future__ import annotations

import functools
from typing import Any, Mapping, Optional

from .firmware import LEGS, Firmware, _cdef_text, to_q16
from .scenario import ScenarioError

NOT_SETTABLE = ("leg", "geometry", "movement.control_period_ms")
PRESETS = ("defaults", "paper")  # wn_config_default, wn_config_paper


class ControllerError(ScenarioError):
    """A [controller] key or value the firmware cannot take; the message names the key."""


@functools.lru_cache(maxsize=1)
def _ffi():
    from cffi import FFI

    ffi = FFI()
    ffi.cdef(_cdef_text())
    return ffi


@functools.lru_cache(maxsize=1)
def fields() -> dict[str, Any]:
    """Every settable field of wn_config_t by dotted name -> its cffi type."""
    ffi = _ffi()
    out: dict[str, Any] = {}

    def walk(ctype, prefix: str) -> None:
        for name, f in ctype.fields:
            dotted = prefix + name
            if dotted in NOT_SETTABLE:
                continue
            if f.type.kind == "struct":
                walk(f.type, dotted + ".")
            elif f.type.kind in ("primitive", "enum"):
                out[dotted] = f.type
            # arrays exist only in geometry, which is not settable

    walk(ffi.typeof("wn_config_t"), "")
    return out


def _enum_names(ctype) -> dict[str, int]:
    """state_net's names as a scenario writes them: WN_STATE_NET_MIXED -> "mixed"."""
    names = {}
    for value, cname in ctype.elements.items():
        names[cname.rsplit("_", 1)[-1].lower()] = value
    return names


def _convert(key: str, ctype, value: Any) -> Any:
    """A scenario value as the C field takes it (Q16 raw, integer, enum value)."""
    if ctype.kind == "enum":
        names = _enum_names(ctype)
        if not isinstance(value, str) or value not in names:
            raise ControllerError(f"scenario key '{key}': one of {', '.join(names)}, got {value!r}")
        return names[value]
    cname = ctype.cname
    if cname == "int32_t":  # wn_q16_t
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ControllerError(f"scenario key '{key}': expected a number, got {value!r}")
        if not -32768.0 <= value < 32768.0:
            raise ControllerError(f"scenario key '{key}': {value} does not fit Q15.16")
        return to_q16(float(value))
    if cname in ("uint8_t", "uint16_t"):
        top = 255 if cname == "uint8_t" else 65535
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= top:
            raise ControllerError(f"scenario key '{key}': expected an integer 0..{top}, got {value!r}")
        return value
    raise ControllerError(f"scenario key '{key}': field of type {cname} is not settable")


def flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested table as one level of dotted keys: {"a": {"b": 1}} -> {"a.b": 1}."""
    flat = {}
    for k, v in table.items():
        if isinstance(v, Mapping):
            flat.update(flatten(v, f"{prefix}{k}."))
        else:
            flat[prefix + k] = v
    return flat


def split(table: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """The table as (fields for every leg, {leg: fields for that leg}), dotted, checked by
    name and type (not yet by range: that needs the firmware, see configs())."""
    if not isinstance(table, Mapping):
        raise ControllerError("scenario key 'controller': expected a table")
    known = fields()
    common: dict[str, Any] = {}
    per_leg: dict[str, dict[str, Any]] = {}
    for key, value in table.items():
        if key == "preset":
            preset_of(table)  # checked here, read by configs()
            continue
        if key in LEGS:
            if not isinstance(value, Mapping):
                raise ControllerError(f"scenario key 'controller.{key}': expected a table")
            target, prefix, items = per_leg.setdefault(key, {}), f"controller.{key}.", flatten(value)
        else:
            target, prefix = common, "controller."
            items = flatten({key: value})
        for name, v in items.items():
            full = prefix + name
            if name not in known:
                hint = (" (the robot's geometry and leg, and the control period, are not controller keys)"
                        if any(name == n or name.startswith(n + ".") for n in NOT_SETTABLE) else
                        f" (known: preset, {', '.join(sorted(known))}; or a leg {', '.join(LEGS)})")
                raise ControllerError(f"unknown scenario key '{full}'{hint}")
            _convert(full, known[name], v)
            target[name] = v
    return common, per_leg


def normalise(table: Mapping[str, Any]) -> dict[str, Any]:
    """The table checked by name and type, as a nested dict for scenario.json (ints that
    stand for Q16 numbers become floats, so a file round-trips to the same run)."""
    common, per_leg = split(table)
    known = fields()
    out: dict[str, Any] = {}
    if "preset" in table:
        out["preset"] = preset_of(table)

    def put(d: dict, dotted: str, v: Any) -> None:
        *path, last = dotted.split(".")
        for p in path:
            d = d.setdefault(p, {})
        d[last] = float(v) if known[dotted].kind == "primitive" and known[dotted].cname == "int32_t" else v

    for name, v in common.items():
        put(out, name, v)
    for leg, items in per_leg.items():
        for name, v in items.items():
            put(out.setdefault(leg, {}), name, v)
    return out


def _owner(cfg, dotted: str) -> tuple[Any, str]:
    """The struct that holds a dotted field, and the field's own name."""
    *path, last = dotted.split(".")
    obj = cfg
    for p in path:
        obj = getattr(obj, p)
    return obj, last


def _set(cfg, dotted: str, raw: Any) -> None:
    setattr(*_owner(cfg, dotted), raw)


def _get(cfg, dotted: str) -> Any:
    return getattr(*_owner(cfg, dotted))


def preset_of(table: Mapping[str, Any]) -> str:
    """The table's preset ("defaults" when it names none)."""
    preset = table.get("preset", "defaults")
    if preset not in PRESETS:
        raise ControllerError(f"scenario key 'controller.preset': one of {', '.join(PRESETS)}, "
                              f"got {preset!r}")
    return preset


def legal_bound(fw: Firmware, cfg, leg: str, name: str, preset: str = "defaults") -> Optional[str]:
    """The legal value nearest the one that cfg holds for `name`, which wn_config_check
    refuses, found by asking wn_config_check itself (bisection between the leg's default and
    the refused value; a range is an interval), so that the ranges stay written once, in
    firmware/core/config.c. None if the default is refused too (a constraint between fields,
    such as the PEP behind the AEP, which no value of this field alone can meet)."""
    ctype = fields()[name]
    if ctype.kind == "enum":
        return None
    raw = _get(cfg[0], name)
    default = _get(fw.config_struct(leg, preset)[0], name)

    def refused(v: int) -> bool:
        _set(cfg[0], name, v)
        bad = fw.lib.wn_config_check(cfg)
        return bad != fw.ffi.NULL and fw.ffi.string(bad).decode() == name

    try:
        if refused(default):
            return None
        ok, no = default, raw
        while abs(no - ok) > 1:
            mid = (ok + no) // 2
            if refused(mid):
                no = mid
            else:
                ok = mid
    finally:
        _set(cfg[0], name, raw)
    value = f"{ok / 65536.0:.6g}" if ctype.cname == "int32_t" else str(ok)  # Q16 or an integer
    return f"{'at most' if raw > default else 'at least'} {value}"


def configs(fw: Firmware, table: Mapping[str, Any]) -> Optional[dict[str, Any]]:
    """One wn_config_t per leg (cffi structs): the preset's config (wn_config_default or
    wn_config_paper), then the table's fields for every leg, then that leg's own; each checked
    with the firmware's wn_config_check. None for an empty table (the firmware's defaults)."""
    if not table or dict(table) == {"preset": "defaults"}:
        return None
    common, per_leg = split(table)
    preset = preset_of(table)
    known = fields()
    out = {}
    for leg in LEGS:
        cfg = fw.config_struct(leg, preset)
        mine = dict(common, **per_leg.get(leg, {}))
        for name, v in mine.items():
            _set(cfg[0], name, _convert(name, known[name], v))
        bad = fw.lib.wn_config_check(cfg)
        if bad != fw.ffi.NULL:
            field_name = fw.ffi.string(bad).decode()
            where = (f"controller.{leg}.{field_name}" if field_name in per_leg.get(leg, {})
                     else f"controller.{field_name}")
            value = mine.get(field_name)
            got = f"{value!r}" if value is not None else "the default, against the keys you set"
            bound = legal_bound(fw, cfg, leg, field_name, preset)
            legal = f"; {bound}" if bound else ""
            raise ControllerError(f"scenario key '{where}': out of the firmware's range for {leg} "
                                  f"(wn_config_check in firmware/core/config.c), got {got}{legal}")
        out[leg] = cfg
    return out
