#!/usr/bin/env python3
"""Experiment 2: the gait against speed (the classic figure of the literature).

Over the supported speed range, several random starts per speed: step period, swing and
stance duration, duty factor, the share of time in each gait class, tripod coordination
strength and the contralateral and ipsilateral phases, each with its spread over starts.
The paper: "With increasing walking speed the typical change of coordination from the
tetrapod to the tripod gait (Graham 1972) is found"; stance duration falls with speed while
swing duration stays about constant (period ~ Tsw + L/v). Writes results.json, table.md and
gait_speed.png.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

NAME = "gait_speed"
CLASSES = ("tripod", "tetrapod", "wave", "all_down", "other")
MEASURES = ("mean_period_s", "mean_swing_duration_s", "mean_stance_duration_s", "mean_duty_factor",
            "tripod_coordination_strength", "mean_body_speed_mps")
CONTRA = ("R1/L1", "R2/L2", "R3/L3")
IPSI = ("L1/L2", "L2/L3", "R1/R2", "R2/R3")
PHASES = tuple(f"phase_contralateral.{k}.phase" for k in CONTRA) + tuple(f"phase_ipsilateral.{k}.phase" for k in IPSI)


def circ_stats(values) -> dict:
    """Circular mean of phases (cycles) over the starts, the resultant length R and the
    circular standard deviation sqrt(-2 ln R) in cycles (0 when every start gives the same)."""
    a = common.finite(values)
    if a.size == 0:
        return {"mean": None, "R": None, "sd": None, "n": 0}
    z = np.mean(np.exp(2j * np.pi * a))
    r = min(1.0, float(abs(z)))
    sd = float(np.sqrt(-2.0 * np.log(r)) / (2 * np.pi)) if r > 0 else None
    return {"mean": float(np.angle(z) / (2 * np.pi) % 1.0), "R": r, "sd": sd, "n": int(a.size)}


NEAR = 0.08
"""How close to 1/2 or to 1/3, 2/3 a contralateral phase counts as that pattern, cycles."""


def contra_pattern(values) -> dict:
    """How many contralateral phases lie near 1/2 (alternation, the tripod's), near 1/3 or 2/3
    (the insect's tetrapod) or elsewhere (NEAR, cycles)."""
    out = {"half": 0, "third": 0, "else": 0}
    for p in common.finite(values):
        if abs(p - 0.5) <= NEAR:
            out["half"] += 1
        elif min(abs(p - 1 / 3), abs(p - 2 / 3)) <= NEAR:
            out["third"] += 1
        else:
            out["else"] += 1
    return out


def _pm(s: dict, spec: str = "{:.3f}", scale: float = 1.0) -> str:
    """mean ± sd of a stats() dict."""
    if s["mean"] is None:
        return "-"
    return f"{spec.format(scale * s['mean'])} ± {spec.format(scale * (s['sd'] or 0.0))}"


def _phases(ph: dict, keys) -> str:
    """The pairs' mean phases and the largest spread over the starts among them."""
    sds = [ph[k]["sd"] for k in keys if ph[k]["sd"] is not None]
    means = " ".join(common.fmt(ph[k]["mean"], "{:.2f}") for k in keys)
    return f"{means} (sd <= {max(sds):.2f})" if sds else means


def main() -> int:
    args = common.parser(NAME, __doc__).parse_args()
    t0 = time.perf_counter()
    rows = common.run(common.sweep_spec(NAME, args.quick, args.timing, args.controller, args.addition, args.without), args.out / "runs", args, source=f"{NAME}.toml")
    speeds = sorted({r["speed_mps"] for r in rows})
    results: dict = {"speeds": {}}
    table_rows = []
    for v in speeds:
        rs = [r for r in rows if r["speed_mps"] == v and not r.get("error")]
        d = {m: common.stats(r.get(m) for r in rs) for m in MEASURES}
        d["gait_fractions"] = {c: common.stats(r.get(f"gait_fractions.{c}") for r in rs) for c in CLASSES}
        d["phases"] = {p.rsplit(".", 1)[0].split(".", 1)[1]: circ_stats(r.get(p) for r in rs) for p in PHASES}
        d["falls"] = int(sum(r.get("falls") or 0 for r in rs))
        d["runs"] = len(rs)
        # each start's own phases: a mean over starts hides two patterns (1/3 and 2/3)
        d["per_start"] = [{"seed": r.get("start.seed"), **{k: r.get(f"phase_contralateral.{k}.phase") for k in CONTRA}}
                          for r in sorted(rs, key=lambda r: r.get("start.seed") or 0)]
        d["contra_pattern"] = contra_pattern(r.get(f"phase_contralateral.{k}.phase") for r in rs for k in CONTRA)
        results["speeds"][str(v)] = d
        g = d["gait_fractions"]
        ph = d["phases"]
        table_rows.append([
            f"{v:.2f}", d["runs"], d["falls"],
            *(_pm(d[m]) for m in ("mean_period_s", "mean_swing_duration_s", "mean_stance_duration_s")),
            _pm(d["mean_duty_factor"], "{:.2f}"),
            *(_pm(g[c], "{:.0f}", 100.0) + " %" if g[c]["mean"] is not None else "-"
              for c in ("all_down", "wave", "tetrapod", "tripod", "other")),
            _pm(d["tripod_coordination_strength"], "{:.2f}"),
            _phases(ph, CONTRA), _phases(ph, IPSI)])
    _figure(results, speeds, args.out / "gait_speed.png")
    table = common.md_table(["v m/s", "runs", "falls", "period s", "swing s", "stance s", "duty",
                             "all down", "wave", "tetrapod", "tripod", "other", "tripod strength",
                             "contra phase R1/L1 R2/L2 R3/L3", "ipsi phase L1/L2 L2/L3 R1/R2 R2/R3"], table_rows)
    table += (f"\nMean ± sd over {max(d['runs'] for d in results['speeds'].values())} random starts per speed; "
              "phases: circular means over the starts, sd the largest circular standard deviation "
              "among the pairs (cycles).\n")
    table += "\nThe contralateral phase of each start (R1/L1, R2/L2, R3/L3), against the insect's: " \
             "1/3 or 2/3 in the tetrapod gait, 1/2 in the tripod (Graham 1985, Wilson 1966). Near: within 0.08.\n\n"
    table += common.md_table(["v m/s", "each start: R1/L1 R2/L2 R3/L3", "near 1/2", "near 1/3 or 2/3", "else"],
                             [[f"{v:.2f}",
                               "; ".join(" ".join(common.fmt(p[k], "{:.2f}") for k in CONTRA)
                                         for p in results["speeds"][str(v)]["per_start"]),
                               *(results["speeds"][str(v)]["contra_pattern"][c] for c in ("half", "third", "else"))]
                              for v in speeds])
    common.write(args.out, NAME, results, table, t0)
    return 0


def _figure(results: dict, speeds: list[float], path: Path) -> None:
    plt = common.pyplot()

    S = results["speeds"]
    v = np.array(speeds)

    def series(m, key="mean", group=None):
        """One measure over the speeds (group: a nested table such as "phases")."""
        return np.array([np.nan if (d := (S[str(s)][group] if group else S[str(s)])[m][key]) is None else d
                         for s in speeds])

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    ax = axes[0]
    for m, label, c in (("mean_period_s", "step period", "#333333"), ("mean_stance_duration_s", "stance", "#2c7fb8"),
                        ("mean_swing_duration_s", "swing", "#d95f0e")):
        ax.errorbar(v, series(m), yerr=series(m, "sd"), marker="o", ms=4, capsize=3, label=label, color=c)
    ax.set_xlabel("speed command v (m/s)")
    ax.set_ylabel("duration (s)")
    ax.set_title("Stance shortens with speed, swing stays")
    ax.legend()
    ax = axes[1]
    bottom = np.zeros(len(speeds))
    colours = {"wave": "#8e6bbf", "tetrapod": "#2c7fb8", "tripod": "#2ca02c", "all_down": "#bbbbbb", "other": "#d62728"}
    width = 0.8 * (np.min(np.diff(v)) if len(v) > 1 else 0.02)
    for c in ("wave", "tetrapod", "tripod", "all_down", "other"):
        frac = np.array([S[str(s)]["gait_fractions"][c]["mean"] or 0.0 for s in speeds])
        ax.bar(v, frac, width=width, bottom=bottom, color=colours[c], label=c)
        bottom += frac
    ax.set_xlabel("speed command v (m/s)")
    ax.set_ylabel("share of time")
    ax.set_ylim(0, 1)
    ax.set_title("Gait class of each tick: wave -> tetrapod -> tripod")
    ax.legend(fontsize=8, loc="lower left")
    ax = axes[2]
    ax.errorbar(v, series("mean_duty_factor"), yerr=series("mean_duty_factor", "sd"), marker="o", ms=4,
                capsize=3, label="duty factor", color="#333333")
    ax.errorbar(v, series("tripod_coordination_strength"), yerr=series("tripod_coordination_strength", "sd"),
                marker="s", ms=4, capsize=3, label="tripod coordination strength", color="#2ca02c")
    ax.errorbar(v, series("R2/L2", group="phases"), yerr=series("R2/L2", "sd", "phases"), marker="^", ms=4,
                capsize=3, label="contralateral phase R2/L2", color="#2c7fb8")
    ax.errorbar(v, series("L2/L3", group="phases"), yerr=series("L2/L3", "sd", "phases"), marker="v", ms=4,
                capsize=3,
                label="ipsilateral phase L2/L3 (1/6 wave, 1/3 tetrapod, 1/2 tripod)", color="#8e6bbf")
    for y in (1 / 6, 1 / 3, 0.5):
        ax.axhline(y, color="#999999", lw=0.8, ls=":")
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("speed command v (m/s)")
    ax.set_title("Duty falls; tripod strength, ipsilateral phase rise")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.suptitle("The gait against speed (mean ± sd over random starts; gait measures after 6 s)")
    common.save_figure(fig, path)


if __name__ == "__main__":
    sys.exit(main())
