"""walknet-sim sweep: many runs of a scenario, on all local cores or on a Dask cluster.

A sweep file (TOML):

    [base]                       # any scenario keys (scenario.py), the same for every run
    duration_s = 10.0
    [grid]                       # dotted keys -> lists; the runs are the product of the lists
    speed_mps = [0.1, 0.2]
    "start.mode" = ["random"]
    "start.seed" = [1, 2, 3]
    "controller.coordination.r2_contra" = [0.2, 0.4]
    [random]                     # optional, instead of or beside [grid]: n seeded samples
    n = 100
    seed = 7
    "controller.coordination.r3_contra" = { min = 0.01, max = 0.05 }   # uniform
    "start.seed" = { min = 1, max = 10000 }                              # integers: uniform ints

With both tables every random sample is combined with every grid point. Every run is
validated (scenario keys and the firmware's ranges, by name) before the first one starts.

One row per run in DIR/results.parquet (pyarrow; pandas, polars and DuckDB read it) and
DIR/results.csv: run_id (a hash of the run's full scenario and of the host library that ran
it), firmware (that library's hash, as the worker saw it), one column per swept key under
its dotted name, every numeric summary metric of `walknet-sim run` (lists and tables
flattened with dots: "gait_fractions.tripod", "steps_per_leg.R2"), wall_time_s and error.
A run that fails is a row with its error. The tables are rewritten at most every 10 s while
runs finish and at the end, also on Ctrl-C or a crash of the engine, so an interrupted sweep
keeps what it did; run again with the same --out and the runs already
in the table are skipped (--retry-failed runs the failed ones again).

Engines: "local" (a process pool of --workers processes, default all cores) or "dask"
(distributed: --scheduler ADDRESS of a running cluster, e.g. SLURM through dask-jobqueue; without
it a LocalCluster of --workers processes). Workers write no shared files: a run goes into a
temporary directory of its worker, results come back as rows. --keep-runs keeps each run's
directory (can.log, trace.csv, summary.json; no pictures) under DIR/runs/<run_id>/ on the
machine of the worker that ran it.
"""
from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import os
import random
import shutil
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any, Iterable, Optional

from . import scenario as scenario_mod
from .scenario import ScenarioError

RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
FIRST_COLUMNS = ("run_id", "error", "wall_time_s", "firmware")
SKIPPED_METRICS = ("speed_range_mps",)  # the same for every run: the firmware's constant
SCHEDULER_TIMEOUT_S = 10.0
"""How long a sweep waits for a Dask scheduler (--scheduler) to answer."""
WRITE_EVERY_S = 10.0
"""The tables are rewritten at most this often while runs finish, and at the end."""


class SweepError(ScenarioError):
    """A sweep file that cannot run; the message names the offending key."""


# -- the sweep file ---------------------------------------------------------------------

def _set_dotted(data: dict, dotted: str, value: Any) -> None:
    *path, last = dotted.split(".")
    d = data
    for p in path:
        nxt = d.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise SweepError(f"sweep key '{dotted}': '{p}' is not a table")
        d = nxt
    d[last] = value


def _sample(key: str, spec: Any, rng: random.Random) -> Any:
    if not isinstance(spec, dict) or set(spec) != {"min", "max"}:
        raise SweepError(f"sweep key 'random.{key}': expected {{ min = ..., max = ... }}, got {spec!r}")
    lo, hi = spec["min"], spec["max"]
    for v in (lo, hi):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SweepError(f"sweep key 'random.{key}': min and max must be numbers, got {spec!r}")
    if lo > hi:
        raise SweepError(f"sweep key 'random.{key}': min > max")
    if isinstance(lo, int) and isinstance(hi, int):
        return rng.randint(lo, hi)
    return rng.uniform(float(lo), float(hi))


def expand(spec: dict) -> list[dict[str, Any]]:
    """The runs of a sweep: a list of {dotted key: value}, in a fixed order."""
    unknown = set(spec) - {"base", "grid", "random"}
    if unknown:
        raise SweepError(f"unknown sweep key '{sorted(unknown)[0]}' (known: base, grid, random)")
    grid = spec.get("grid", {})
    if not isinstance(grid, dict):
        raise SweepError("sweep key 'grid': expected a table of dotted keys -> lists")
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise SweepError(f"sweep key 'grid.{k}': expected a non-empty list, got {v!r}")
    keys = list(grid)
    points = [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]
    rnd = spec.get("random")
    if rnd is None:
        return points
    if not isinstance(rnd, dict) or "n" not in rnd:
        raise SweepError("sweep key 'random': expected a table with n, seed and dotted keys")
    n, seed = rnd.get("n"), rnd.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepError(f"sweep key 'random.n': a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise SweepError(f"sweep key 'random.seed': an integer, got {seed!r}")
    specs = {k: v for k, v in rnd.items() if k not in ("n", "seed")}
    clash = set(specs) & set(grid)
    if clash:
        raise SweepError(f"sweep key '{sorted(clash)[0]}': in both [grid] and [random]")
    rng = random.Random(seed)
    samples = [{k: _sample(k, s, rng) for k, s in specs.items()} for _ in range(n)]
    return [dict(p, **s) for s in samples for p in points]


def scenario_dict(base: dict, settings: dict[str, Any]) -> dict:
    data = copy.deepcopy(base)
    for k, v in settings.items():
        _set_dotted(data, k, v)
    return data


def firmware_id() -> str:
    """The host library's content hash (paths.HOST_LIB): which firmware a row comes from."""
    from . import paths

    try:
        return hashlib.sha256(Path(paths.HOST_LIB).read_bytes()).hexdigest()[:16]
    except FileNotFoundError:
        return "no-library"


def run_id(data: dict, firmware: str = "") -> str:
    """A run's identity: the hash of its whole scenario and of the firmware that runs it, so
    a changed base, or a rebuilt firmware, is a new run (its old row is not reused)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":")) + firmware
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Sweep:
    """A loaded, validated sweep: its runs as (run_id, settings, scenario dict)."""

    def __init__(self, spec: dict, source: str = "sweep"):
        base = spec.get("base", {})
        if not isinstance(base, dict):
            raise SweepError("sweep key 'base': expected a table of scenario keys")
        self.base = base
        self.settings = expand(spec)
        self.keys = list(dict.fromkeys(k for s in self.settings for k in s))
        self.runs: list[tuple[str, dict, dict]] = []
        seen = set()
        fw = None
        self.firmware = firmware_id()
        for i, s in enumerate(self.settings):
            data = scenario_dict(base, s)
            try:
                sc = scenario_mod.from_dict(data)
                if sc.controller:  # the ranges are the firmware's: check them now, not mid-sweep
                    from . import controller
                    from .firmware import Firmware

                    fw = fw or Firmware()
                    controller.configs(fw, sc.controller)
            except ScenarioError as e:
                raise SweepError(f"{source}, run {i} ({_describe(s)}): {e}") from None
            rid = run_id(sc.to_dict(), self.firmware)
            if rid not in seen:
                seen.add(rid)
                self.runs.append((rid, s, data))

    @classmethod
    def load(cls, path: str | Path, timing: Optional[dict] = None,
             controller: Optional[str] = None) -> "Sweep":
        """timing: [timing] keys that override the base's (the command line's --timing ...);
        controller: the base's [controller] preset (--controller paper); a key swept in [grid]
        or [random] still wins for its runs."""
        spec = scenario_mod.read_toml(path, "sweep", SweepError)
        base = spec.setdefault("base", {})
        if isinstance(base, dict):
            if timing:
                base["timing"] = dict(base.get("timing", {}), **timing)
            if controller is not None:
                base["controller"] = dict(base.get("controller", {}), preset=controller)
        return cls(spec, source=str(path))


def _describe(settings: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in settings.items()) or "base"


# -- one run ------------------------------------------------------------------------------

def flatten_metrics(summary: dict, prefix: str = "") -> dict[str, float]:
    """Every numeric value of a summary, nested tables and lists flattened with dots."""
    out: dict[str, float] = {}
    for k, v in summary.items():
        name = prefix + str(k)
        if name in SKIPPED_METRICS:
            continue
        if isinstance(v, bool):
            out[name] = float(v)
        elif isinstance(v, (int, float)):
            out[name] = float(v)
        elif isinstance(v, dict):
            out.update(flatten_metrics(v, name + "."))
        elif isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            out.update({f"{name}.{i}": float(x) for i, x in enumerate(v)})
    return out


_RUN_TMP: Optional[str] = None
"""The temporary directory of the run this process is in (a local worker removes it when stopped)."""


def run_one(rid: str, settings: dict, data: dict, keep_dir: Optional[str] = None) -> dict[str, Any]:
    """Run one scenario (no pictures, no progress bar) and return its row. Never raises:
    a failure is a row with its error."""
    from .simulation import run_scenario

    row: dict[str, Any] = {"run_id": rid, "error": None, "firmware": firmware_id()}
    row.update({k: v for k, v in settings.items()})
    t0 = time.perf_counter()
    try:
        sc = scenario_mod.from_dict(data)
        sc.output.video = False
        if keep_dir:
            out = Path(keep_dir) / rid
            summary = run_scenario(sc, out, progress=False, pictures=False)
        else:
            global _RUN_TMP
            with tempfile.TemporaryDirectory(prefix="walknet-sweep-") as tmp:
                _RUN_TMP = tmp
                try:
                    summary = run_scenario(sc, Path(tmp), progress=False, pictures=False)
                finally:
                    _RUN_TMP = None
        row.update(flatten_metrics(summary))
        row["error"] = summary.get("error")
    except Exception as e:  # noqa: BLE001  (a sweep reports a broken run, it does not die of it)
        row["error"] = f"{type(e).__name__}: {e}"
        row["traceback"] = traceback.format_exc(limit=5)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


# -- the table ------------------------------------------------------------------------------

def _columns(rows: list[dict], keys: list[str]) -> list[str]:
    rest = sorted({c for r in rows for c in r} - set(FIRST_COLUMNS) - set(keys))
    return [*FIRST_COLUMNS, *keys, *rest]


def _arrow_type(values: list):
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return pa.string()
    if kinds <= {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    if kinds <= {bool}:
        return pa.bool_()
    return pa.string()


def _cell(v: Any) -> Any:
    """A table cell: a swept whole table or array (`terrain = [...]`) as JSON, which any
    reader parses back, not Python's repr; everything else as it is."""
    return json.dumps(v, sort_keys=True) if isinstance(v, (dict, list, tuple)) else v


def write_tables(out_dir: Path, rows: list[dict], keys: list[str]) -> None:
    """results.parquet and results.csv, each written to a temporary name and renamed, so a
    crash never leaves half a table."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = _columns(rows, keys)
    arrays = {}
    for c in cols:
        values = [_cell(r.get(c)) for r in rows]
        t = _arrow_type(values)
        if t == pa.string():
            values = [None if v is None else str(v) for v in values]
        arrays[c] = pa.array(values, type=t)
    table = pa.table(arrays)
    tmp = out_dir / (RESULTS_PARQUET + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out_dir / RESULTS_PARQUET)
    tmp = out_dir / (RESULTS_CSV + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: ("" if r.get(c) is None else _cell(r.get(c))) for c in cols})
    os.replace(tmp, out_dir / RESULTS_CSV)


def read_rows(out_dir: Path) -> list[dict]:
    path = Path(out_dir) / RESULTS_PARQUET
    if not path.exists():
        return []
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except Exception as e:  # noqa: BLE001  (pyarrow: ArrowInvalid, OSError, ... for a damaged file)
        csv_path = path.with_name(RESULTS_CSV)
        kept = (f"{csv_path} is intact (nothing was run or written)" if csv_path.exists()
                else f"there is no {RESULTS_CSV} beside it")
        raise SweepError(f"{path} cannot be read ({type(e).__name__}: {' '.join(str(e).split())}); {kept}: "
                         f"move {RESULTS_PARQUET} away to start a new table in {path.parent}") from None
    if rows and "run_id" not in rows[0]:
        raise SweepError(f"{path} is not a sweep's table (no run_id column)")
    for r in rows:  # parquet gives NaN-free None already; drop columns a row never had
        for k in [k for k, v in r.items() if v is None and k not in FIRST_COLUMNS]:
            del r[k]
    return rows


# -- engines ----------------------------------------------------------------------------------

def _worker_signals() -> None:
    """A local worker's signals: an interrupt is the parent's to handle (a Ctrl-C reaches the
    whole process group, a `kill -INT` or a batch system's only the parent; either way the
    parent stops the workers, so both end alike), and SIGTERM, how the parent stops them,
    ends the process at once, removing the temporary directory of the run it was in. (An
    exception would not do: the pool's worker loop catches everything a task raises and
    takes the next task.)"""
    import signal

    def stop(*_):
        if _RUN_TMP is not None:
            shutil.rmtree(_RUN_TMP, ignore_errors=True)
        os._exit(143)

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, stop)


def _stop_workers(ex, timeout_s: float = 5.0) -> None:
    """Stop a process pool's workers now, in the middle of their runs. The pool's own
    shutdown waits for the runs to finish and, after an interrupt, can wait for ever (a
    worker blocked reading its next task); the executor keeps its processes in `_processes`
    (CPython 3.8-3.13), there is no public handle."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for pr in procs:
        if pr.is_alive():
            pr.terminate()
    deadline = time.monotonic() + timeout_s
    for pr in procs:
        pr.join(max(0.0, deadline - time.monotonic()))
        if pr.is_alive():
            pr.kill()
            pr.join(1.0)


def _local(todo, workers: int, keep_dir: Optional[str]) -> Iterable[dict]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # spawn: a worker starts clean (no Box2D world or open bus inherited from this process)
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_worker_signals)
    try:
        futures = {ex.submit(run_one, rid, s, d, keep_dir): (rid, s) for rid, s, d in todo}
        for fut in as_completed(futures):
            yield _result(fut, *futures[fut])
    except BaseException:  # an interrupt, or the consumer closing this generator early
        # Not cancelled first: the pool, broken by the stop, gives every pending future its
        # error, and Python 3.11.2's pool raises InvalidStateError (in its own thread) for a
        # cancelled one.
        _stop_workers(ex)
        raise
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def _result(fut, rid: str, settings: dict) -> dict:
    """The row of a finished future; a worker that died (a crash in C, a lost Dask worker)
    is an error row of its run, not the end of the sweep."""
    try:
        return fut.result()
    except Exception as e:  # noqa: BLE001
        return dict(settings, run_id=rid, error=f"worker failed: {type(e).__name__}: {e}")


def _dask_client(workers: int, scheduler: Optional[str], timeout_s: float):
    """A client of the cluster at `scheduler`, or of a LocalCluster of `workers` processes
    (then also that cluster, to close); an unreachable scheduler is a SweepError after timeout_s."""
    from distributed import Client, LocalCluster

    if not scheduler:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster), cluster
    import logging

    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)  # the one line below says it, not distributed's log
    try:
        return Client(scheduler, timeout=timeout_s), None
    except Exception as e:  # noqa: BLE001  (OSError for a timeout, ValueError for an address, ...)
        raise SweepError(f"--scheduler {scheduler}: no Dask scheduler answered within {timeout_s:g} s "
                         f"({type(e).__name__}: {' '.join(str(e).split())})") from None
    finally:
        quiet.setLevel(level)


def _dask(todo, client, cluster, keep_dir: Optional[str]) -> Iterable[dict]:
    from distributed import as_completed

    try:
        futures = {client.submit(run_one, rid, s, d, keep_dir, key=f"walknet-run-{rid}", pure=False): (rid, s)
                   for rid, s, d in todo}
        for fut in as_completed(list(futures)):
            yield _result(fut, *futures[fut])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(sweep: Sweep, out_dir: Path, workers: Optional[int] = None, engine: str = "local",
              scheduler: Optional[str] = None, keep_runs: bool = False, retry_failed: bool = False,
              progress: bool = True, scheduler_timeout_s: float = SCHEDULER_TIMEOUT_S) -> list[dict]:
    """Run what is not yet in DIR's table; returns every row of the table afterwards."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise SweepError(f"--out {out_dir}: a file, not a directory")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SweepError(f"--out {out_dir}: cannot create the directory: {e.strerror or e}") from None
    workers = workers or os.cpu_count() or 1
    if engine not in ("local", "dask"):
        raise SweepError(f"--engine: local or dask, got {engine!r}")
    if scheduler and engine != "dask":
        raise SweepError("--scheduler needs --engine dask")
    rows = read_rows(out_dir)
    order = {rid: i for i, (rid, _, _) in enumerate(sweep.runs)}   # this sweep's runs, in its order
    done = {r["run_id"] for r in rows if not (retry_failed and r.get("error"))}
    rows = [r for r in rows if r["run_id"] in done]
    todo = [(rid, s, d) for rid, s, d in sweep.runs if rid not in done]
    (out_dir / "sweep.json").write_text(json.dumps(
        {"base": sweep.base, "keys": sweep.keys, "runs": len(sweep.runs), "engine": engine,
         # a running cluster has the workers it has: --workers does not size it
         "workers": None if scheduler else workers, "scheduler": scheduler}, indent=2, sort_keys=True) + "\n")
    keep_dir = str((out_dir / "runs").resolve()) if keep_runs else None
    # a scheduler that does not answer is refused before the progress bar is drawn
    if engine == "local":
        results = _local(todo, workers, keep_dir)
    else:
        results = _dask(todo, *_dask_client(workers, scheduler, scheduler_timeout_s), keep_dir)
    bar = None
    if progress and todo:
        try:
            from tqdm import tqdm
            bar = tqdm(total=len(todo), unit="run", desc="walknet-sim sweep")
        except ImportError:
            bar = None
    t0 = time.perf_counter()
    written = t0
    try:
        for row in results:
            rows.append(row)
            # Rewriting the whole table costs more the longer it is: at most every
            # WRITE_EVERY_S, so a crash loses no more than that of finished runs.
            if time.perf_counter() - written >= WRITE_EVERY_S:
                write_tables(out_dir, rows, sweep.keys)
                written = time.perf_counter()
            if bar is not None:
                bar.update(1)
    finally:  # also on Ctrl-C or a failing engine: what finished is kept
        results.close()  # an early end stops the engine's workers now, not when collected
        if bar is not None:
            bar.close()
        # The workers finish in the machine's order; the table is in the sweep's (rows of
        # other sweeps in the same table after them, as they were), so that the same sweep
        # gives the same file.
        rows.sort(key=lambda r: order.get(r["run_id"], len(order)))
        if rows:
            write_tables(out_dir, rows, sweep.keys)
    wall = time.perf_counter() - t0
    mine = [r for r in rows if r["run_id"] in order]
    failed = sum(1 for r in mine if r.get("error"))
    sim = sum(r.get("sim_time_s") or 0.0 for r in mine if r["run_id"] in {t[0] for t in todo})
    where = f"the Dask cluster at {scheduler}" if scheduler else f"{workers} worker(s) ({engine})"
    rate = f"{sim / wall:.1f} simulated s per wall s on {where}" if todo and wall > 0 else "nothing to run"
    print(f"walknet-sim sweep: {len(todo)} run(s) now, {len(sweep.runs) - len(todo)} already in the table, "
          f"{failed} failed; {wall:.1f} s wall, {rate}")
    print(f"results: {out_dir / RESULTS_PARQUET}, {out_dir / RESULTS_CSV}")
    return rows
