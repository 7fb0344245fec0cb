"""Scenario sweeps: parameter grids and Monte Carlo samples, run in a local process pool or on a Dask cluster.

:func:`sweep` runs one scenario many times and writes, under ``out``:

* ``runs/``: one Parquet dataset partitioned by run (``runs/run=<id>/part-0.parquet``): the columns ``time``,
  the recorded variables and the run's parameters (constant columns); ``pandas.read_parquet(out / "runs")``
  adds the partition column ``run``;
* ``summary.parquet``: one row a run: ``run``, the parameters (a column each, named as given), ``status``
  (``ok`` / ``failed``), ``error``, ``wall_time_s`` and one column per metric (named as given);
* ``status/run-<id>.json``: the record of each finished run (what ``summary.parquet`` is assembled from),
  written after its partition; a run whose record exists for the same scenario, FMU files, options and
  parameters is not run again (resume after a crash or Ctrl-C); ``sweep.json``: the specification.

Metrics: ``VARIABLE:max|min|rms|mean`` of any recorded result (over every recorded sample), or a name a
system registers (:func:`cosim.describe.registry.metrics`).

Seeds: Monte Carlo draw ``k`` (``k`` = 0 .. N-1) of parameter ``NAME`` comes from
``numpy.random.SeedSequence([seed, k, crc32(NAME)])``: the same for any N, any order of the distributions
and at every grid point (common random numbers when a grid and Monte Carlo are combined).

Execution: a pool of ``workers`` processes (default: the usable cores; pythonfmu FMUs in one process share
one interpreter and its GIL, so threads would not run in parallel) that live for the whole sweep, so each
FMU is extracted, its library loaded and its Python module imported once per worker. With ``client`` (a
``dask.distributed.Client``) the runs go to the cluster instead; the FMU files resolved on the client are
sent to the workers once (``client.scatter``), so every worker runs the same binaries without a build, and
the workers write their partitions to ``out``, which must be a shared location. A worker process runs one
co-simulation at a time (a lock; use one thread per Dask worker process).

FMU instances are reused between the runs of one sweep in a worker process (``reuse=True``, the default): a
:class:`cosim.fmi.unit.UnitPool` per worker hands :class:`cosim.Execution` its units, reset by fmi2Reset where the
FMU resets completely (freed and instantiated again otherwise), and keeps the model descriptions read once.
What a run costs beyond its steps (model descriptions, instantiation, initialization, equilibrium, freeing),
with and without reuse, is measured by ``benchmarks/sweep.py``.
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import hashlib
import itertools
import json
import math
import os
import re
import sys
import tempfile
import threading
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from numbers import Integral, Real
from pathlib import Path

import numpy as np
import pandas as pd

from ..describe.spans import is_span, span
from ..errors import SimulationError, UserError, close_matches, did_you_mean
from ..run.config import PER_RUN

STATISTICS = ("max", "min", "rms", "mean")
DISTRIBUTIONS = ("normal", "uniform", "lognormal")
_DIST_RE = re.compile(r"^\s*([a-z]+)\s*\(\s*([^,()]*?)\s*,\s*([^,()]*?)\s*\)\s*$")


# ------------------------------------------------------------------------------------------- specification
@dataclass(frozen=True)
class Distribution:
    """``normal(mu, sigma)``, ``uniform(a, b)`` or ``lognormal(mu, sigma)`` (mu, sigma of log(value))."""

    kind: str
    a: float
    b: float

    def sample(self, rng: np.random.Generator) -> float:
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        return float(rng.lognormal(self.a, self.b))

    def __str__(self) -> str:
        return f"{self.kind}({self.a!r},{self.b!r})"


def parse_distribution(text: str | Distribution | tuple, name: str = "") -> Distribution:
    """A :class:`Distribution` from ``"normal(mu,sigma)"``, ``"uniform(a,b)"``, ``"lognormal(mu,sigma)"`` or a
    tuple ``(kind, p1, p2)``; :class:`UserError` (one line) for anything else."""
    if isinstance(text, Distribution):
        return text
    where = f"--dist {name}={text}" if name else f"distribution {text!r}"
    if isinstance(text, (tuple, list)):
        if len(text) != 3:
            raise UserError(f"{where}: expected (kind, p1, p2)")
        kind, a, b = str(text[0]), text[1], text[2]
    else:
        m = _DIST_RE.match(str(text))
        if not m:
            raise UserError(f"{where}: expected normal(mu,sigma), uniform(a,b) or lognormal(mu,sigma)")
        kind, a, b = m.groups()
    if kind not in DISTRIBUTIONS:
        raise UserError(f"{where}: unknown distribution {kind!r}; expected one of {', '.join(DISTRIBUTIONS)}")
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        raise UserError(f"{where}: parameters must be numbers") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise UserError(f"{where}: parameters must be finite")
    if kind == "uniform" and not a < b:
        raise UserError(f"{where}: uniform(a,b) needs a < b")
    if kind in ("normal", "lognormal") and not b > 0.0:
        raise UserError(f"{where}: sigma must be > 0")
    return Distribution(kind, a, b)


def _number(text: str) -> int | float | str:
    text = text.strip()
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_values(name: str, text: str) -> list:
    """Values of ``--grid NAME=TEXT``: ``v1,v2,...`` (numbers or words), ``START:STOP:N`` (N points) or
    ``START:STOP/STEP`` (cosim.describe.spans, the same forms as every command's)."""
    text = text.strip()
    if is_span(text) and isinstance(_number(text.split(":")[0]), (int, float)):
        return span(text, f"--grid {name}={text}")
    values = [_number(v) for v in text.split(",") if v.strip()]
    if not values:
        raise UserError(f"--grid {name}={text}: empty list of values")
    return values


def _named(items: list[str], option: str, usage: str) -> Iterator[tuple[str, str]]:
    """``["NAME=TEXT", ...]`` -> (NAME, TEXT) one by one: a missing ``=`` or component, or a name given twice,
    is a UserError naming ``option`` (``usage``: the expected form)."""
    seen: set[str] = set()
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or "." not in name:
            raise UserError(f"{option} {item!r}: expected {usage}")
        if name in seen:
            raise UserError(f"{option} {name}: given twice")
        seen.add(name)
        yield name, text


def parse_grid(items: list[str]) -> dict[str, list]:
    """``["NAME=v1,v2", "NAME=START:STOP:N", ...]`` -> {NAME: values} (order kept)."""
    return {name: parse_values(name, text) for name, text in
            _named(items, "--grid", "COMPONENT.NAME=v1,v2,..., COMPONENT.NAME=START:STOP:N or "
                                    "COMPONENT.NAME=START:STOP/STEP")}


def parse_dists(items: list[str]) -> dict[str, Distribution]:
    return {name: parse_distribution(text, name) for name, text in
            _named(items, "--dist", "COMPONENT.NAME=normal(mu,sigma) (or uniform, lognormal)")}


def _column_values(values: list) -> list:
    """One type per grid column: all whole numbers stay int, numbers become float, otherwise strings."""
    if all(isinstance(v, Integral) and not isinstance(v, bool) for v in values):
        return [int(v) for v in values]
    if all(isinstance(v, Real) and not isinstance(v, bool) for v in values):
        return [float(v) for v in values]
    return [str(v) for v in values]


def runs(grid: dict[str, list] | None = None, monte_carlo: int | None = None,
         dist: dict[str, str | Distribution] | None = None, seed: int = 0) -> list[dict]:
    """The parameters of every run, in run-id order: the Cartesian product of ``grid`` (first name
    outermost), each point combined with the ``monte_carlo`` draws of ``dist``."""
    grid = {k: _column_values(list(v)) for k, v in (grid or {}).items()}
    for k, v in grid.items():
        if not v:
            raise UserError(f"grid {k}: empty list of values")
    dists = {k: parse_distribution(v, k) for k, v in (dist or {}).items()}
    if monte_carlo is not None:
        if isinstance(monte_carlo, bool) or not isinstance(monte_carlo, (int, np.integer)) or monte_carlo < 1:
            raise UserError(f"--monte-carlo {monte_carlo!r}: expected a whole number of samples >= 1")
        if not dists:
            raise UserError("--monte-carlo needs at least one --dist NAME=normal(mu,sigma) (or uniform, lognormal)")
    elif dists:
        raise UserError("--dist needs --monte-carlo N (the number of samples)")
    both = sorted(set(grid) & set(dists))
    if both:
        raise UserError(f"{both[0]}: both in --grid and in --dist")
    if not grid and not dists:
        raise UserError("nothing to sweep: give --grid NAME=... or --monte-carlo N --dist NAME=...")
    samples = [{}]
    if dists:
        samples = [{name: d.sample(np.random.default_rng(np.random.SeedSequence(
            [int(seed), k, zlib.crc32(name.encode())]))) for name, d in dists.items()}
            for k in range(int(monte_carlo))]
    points = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]
    return [{**p, **s} for p in points for s in samples]


# ------------------------------------------------------------------------------------------- metrics
def _stat(values: np.ndarray, stat: str) -> float:
    if stat == "max":
        return float(np.max(values))
    if stat == "min":
        return float(np.min(values))
    if stat == "mean":
        return float(np.mean(values))
    return float(np.sqrt(np.mean(values * values)))


def _split_metric(name: str, registered: dict) -> tuple[str, str] | None:
    """(variable, statistic) of a generic metric, None for a registered one."""
    if name in registered:
        return None
    var, sep, stat = name.rpartition(":")
    if sep and stat in STATISTICS and var:
        return var, stat
    if sep and var:
        raise UserError(f"--metric {name}: unknown statistic {stat!r}; expected one of {', '.join(STATISTICS)}")
    known = sorted(registered)
    hint = did_you_mean(close_matches(name, known))
    listed = f" (registered: {', '.join(known)})" if known and not hint else ""
    raise UserError(f"--metric {name}: not VARIABLE:{'|'.join(STATISTICS)} and not a registered metric{hint}{listed}")


def evaluate_metrics(df: pd.DataFrame, names: list[str], registered: dict, parameters: dict) -> dict[str, float]:
    out: dict[str, float] = {}
    for name in names:
        generic = _split_metric(name, registered)
        if generic is None:
            out[name] = float(registered[name](df, parameters=dict(parameters)))
        else:
            out[name] = _stat(df[generic[0]].to_numpy(float), generic[1])
    return out


# ------------------------------------------------------------------------------------------- worker side
@dataclass
class _Job:
    """What every run of one sweep shares (sent to each worker once)."""

    system: object  # cosim.System with absolute FMU paths
    scenario: str  # registry name (the system's name)
    out: str
    config: object  # cosim.RunConfig of every run (stop time, step, outputs resolved; runtime "python": the files)
    metrics: list[str]
    fmus: dict[str, tuple[str, bytes]] | None = None  # component -> (file name, bytes) when shipped
    ident: str = ""
    reuse: bool = True  # keep the units between runs (fmi2Reset) where valid


_LOCK = threading.Lock()  # one co-simulation at a time per process (pythonfmu: one interpreter, one GIL)
_WORKER_JOB: _Job | None = None
_SYSTEMS: dict[str, object] = {}


def _init_worker(job: _Job) -> None:
    global _WORKER_JOB
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER_JOB = job


def _write_atomic(path: Path, write) -> None:
    """``write(tmp)`` then rename over ``path`` (readers never see half a file; the tmp name starts with '.')."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _worker_system(job: _Job):
    """The job's System; shipped FMU files written once per worker into a local cache (by content hash)."""
    system = _SYSTEMS.get(job.ident)
    if system is not None:
        return system
    system = job.system
    if job.fmus:
        system = copy.deepcopy(system)
        cache = Path(tempfile.gettempdir()) / "cosim-sweep-fmus"
        for comp, (filename, data) in job.fmus.items():
            target = cache / hashlib.sha1(data).hexdigest() / filename
            if not target.exists():
                _write_atomic(target, lambda p, d=data: p.write_bytes(d))
            system.components[comp].fmu = str(target)
    _SYSTEMS[job.ident] = system
    return system


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return " | ".join(line.strip() for line in text.splitlines() if line.strip())


def _partition(out: str, run: int) -> Path:
    return Path(out) / "runs" / f"run={run}" / "part-0.parquet"


def _record_path(out: str | Path, run: int) -> Path:
    return Path(out) / "status" / f"run-{run}.json"


def run_warnings(out: str | Path, run: int) -> list[str]:
    """The warnings of run ``run`` of the sweep written into ``out``, one line each (the plausibility checks beyond
    their thresholds, :mod:`cosim.run.invariants`; the summary's ``warnings`` counts them): its record's."""
    try:
        return list(json.loads(_record_path(out, run).read_text()).get("warnings", []))
    except (OSError, ValueError) as exc:
        raise UserError(f"{_record_path(out, run)}: cannot read the run's record ({exc})") from None


def _write_partition(out: str, run: int, df: pd.DataFrame, parameters: dict) -> None:
    """``time``, the recorded columns and one constant column per parameter, written by pyarrow directly.
    Dictionary encoding only for the parameter columns: on the float results it costs 4x the rest of the write
    (28 ms against 4 ms for a 10 001 x 27 tractor run) and saves nothing."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = len(df)
    values = np.ascontiguousarray(df.to_numpy(float).T)  # one copy; not df[name] per column (each copies attrs)
    columns = {"time": pa.array(df.index.to_numpy(float))}
    for name, column in zip(df.columns, values):
        columns[str(name)] = pa.array(column)
    for name, value in parameters.items():
        columns[name] = pa.array(np.full(n, value)) if isinstance(value, float) else pa.array([value] * n)
    table = pa.table(columns)
    _write_atomic(_partition(out, run), lambda p: pq.write_table(table, p, use_dictionary=list(parameters)))


_POOL: list = [None, None]  # (job ident, UnitPool): this worker's units, kept between the runs of one sweep


def _worker_pool(job: _Job):
    from ..fmi.unit import UnitPool

    if not job.reuse:
        return None
    if _POOL[0] != job.ident:
        if _POOL[1] is not None:
            _POOL[1].close()
        _POOL[:] = [job.ident, UnitPool()]
    return _POOL[1]


def execute(job: _Job, run: int, parameters: dict, key: str) -> dict:
    """One run: co-simulate, write its partition and record, return the record (worker side)."""
    from ..describe.registry import metrics as registered_metrics
    from ..run.execution import Execution

    with _LOCK:
        system = _worker_system(job)
        pool = _worker_pool(job)
        record = {"run": run, "key": key, "parameters": parameters, "status": "ok", "error": "", "warnings": [],
                  "wall_time_s": 0.0, "metrics": {}, "worker": f"{os.uname().nodename}:{os.getpid()}"}
        t0 = time.perf_counter()
        df = None
        try:
            base = job.config.parameters or {}
            ex = Execution(system, job.config, parameters={**base, **parameters} if base else parameters, pool=pool)
            with ex:
                ex.initialize()
                ex.run()
                df = ex.result()
        except SimulationError as exc:
            record.update(status="failed", error=_one_line(exc))
            df = exc.partial if isinstance(exc.partial, pd.DataFrame) else None
        except UserError as exc:  # this run's values (e.g. outside a declared range): nothing ran
            record.update(status="failed", error=_one_line(exc))
        except Exception as exc:  # noqa: BLE001 - any failure of one run is recorded; the sweep goes on
            record.update(status="failed", error=f"{type(exc).__name__}: {_one_line(exc)}")
        record["wall_time_s"] = time.perf_counter() - t0
        if df is not None:
            # the plausibility checks beyond their thresholds (cosim.run.invariants) and the run's other warnings,
            # one line each: the summary counts them, the record keeps them
            record["warnings"] = [str(w) for w in df.attrs.get("warnings", [])]
            # metrics see what they see when evaluated from a stored partition: no attrs (pandas deep-copies the
            # attrs, run metadata, on every column access: 0.3 ms each for the tractor)
            df.attrs = {}
        if df is not None and len(df):
            _write_partition(job.out, run, df, parameters)
        if record["status"] == "ok":
            registered = registered_metrics(job.scenario)
            for name in job.metrics:
                try:
                    record["metrics"].update(evaluate_metrics(df, [name], registered, parameters))
                except Exception as exc:  # noqa: BLE001
                    record.update(status="failed", error=f"metric {name}: {type(exc).__name__}: {_one_line(exc)}")
                    break
        _write_atomic(_record_path(job.out, run), lambda p: p.write_text(json.dumps(record)))
        return record


def _execute_local(run: int, parameters: dict, key: str) -> dict:
    return execute(_WORKER_JOB, run, parameters, key)


# ------------------------------------------------------------------------------------------- backends
def _preload(job: _Job) -> list[str]:
    """Work every worker's first run would repeat, done once before the pool forks (the workers inherit it):
    the imports of the partition writer, the compiled loop and the metrics (``fn.prepare``), FMU extraction.
    For the tractor that is 0.45 s a worker, on the critical path of every worker of a sweep. Returns the
    unpacked FMUs' keys: the folders live until :func:`cosim.fmi.unpack.release` (the backend's ``close``)."""
    import pyarrow.parquet  # noqa: F401

    from ..describe.registry import metrics as registered_metrics
    from ..fmi.unpack import acquire
    from ..run import fastloop  # noqa: F401

    held = [acquire(Path(comp.fmu))[0] for comp in job.system.components.values()]
    registered = registered_metrics(job.scenario)
    for name in job.metrics:
        prepare = getattr(registered.get(name), "prepare", None)
        if prepare is not None:
            try:
                prepare()
            except Exception:  # noqa: BLE001 - the workers meet the problem again and record it with the run
                pass
    return held


class _LocalBackend:
    # one run per process: a broken pool then loses only runs that were running, each charged one attempt
    ahead = 1

    def __init__(self, workers: int, job: _Job) -> None:
        import multiprocessing

        # fork when it is safe (no other thread in this process: the CLI, scripts): no re-import of the caller's
        # __main__ and a fast start; spawn otherwise (threads, e.g. a notebook kernel or a Dask client)
        safe = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
        self.slots, self.job = workers, job
        self._held = _preload(job) if safe else []
        self._ctx = multiprocessing.get_context("fork" if safe else "spawn")
        self.pool = self._new_pool()

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(self.slots, mp_context=self._ctx, initializer=_init_worker,
                                      initargs=(self.job,))

    def submit(self, run: int, parameters: dict, key: str):
        return self.pool.submit(_execute_local, run, parameters, key)

    @staticmethod
    def wait(futures, timeout: float):
        return cf.wait(futures, timeout=timeout, return_when=cf.FIRST_COMPLETED)[0]

    def broken(self, exc: BaseException) -> bool:
        if isinstance(exc, cf.process.BrokenProcessPool):
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._new_pool()
            return True
        return False

    @staticmethod
    def release(fut) -> None:
        pass

    def close(self, cancel: bool = False) -> None:
        from ..fmi.unpack import release

        self.pool.shutdown(wait=not cancel, cancel_futures=cancel)
        for key in self._held:
            release(key)
        self._held = []


class _DaskBackend:
    # two runs per worker slot: a worker finishing a run starts the next one at once, instead of idling while the
    # record travels to the client and the next run comes back through the scheduler (~28 ms a run measured)
    ahead = 2

    def __init__(self, client, job: _Job) -> None:
        self.client = client
        self.job = client.scatter(job, broadcast=True, hash=False)
        self.slots = max(1, sum(client.nthreads().values()))

    def submit(self, run: int, parameters: dict, key: str):
        return self.client.submit(execute, self.job, run, parameters, key, pure=False,
                                  key=f"cosim-sweep-run-{run}-{key[:12]}-{time.time_ns()}")

    @staticmethod
    def wait(futures, timeout: float):
        from distributed import wait

        try:
            return wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED").done
        except TimeoutError:
            return set()

    def broken(self, exc: BaseException) -> bool:
        return False  # the scheduler reschedules a lost worker's tasks itself (KilledWorker after retries)

    @staticmethod
    def release(fut) -> None:
        fut.release()  # the record is here and on disk: a worker leaving must not make the cluster recompute it

    def close(self, cancel: bool = False) -> None:
        self.job.release()  # the client belongs to the caller; futures in flight are cancelled by _drive


# ------------------------------------------------------------------------------------------- progress
class _Progress:
    """``sweep NAME: [####......] 12/48  done 11  failed 1  running 2  remaining 34  ETA 1m23s`` on stderr."""

    def __init__(self, name: str, total: int, skipped: int, enabled: bool = True, stream=None) -> None:
        self.name, self.total, self.skipped = name, total, skipped
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = enabled and self.stream.isatty()
        self.t0 = time.perf_counter()
        self._last = -1e9
        self._text = ""

    @staticmethod
    def _clock(s: float) -> str:
        s = int(round(s))
        return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else (f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")

    def update(self, ok: int, failed: int, running: int, remaining: int, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < (0.5 if self.tty else 10.0):
            return
        self._last = now
        finished = ok + failed
        fresh = finished - self.skipped
        left = running + remaining
        eta = "--" if fresh <= 0 else self._clock((now - self.t0) / fresh * left)
        frac = finished / self.total if self.total else 1.0
        bar = "#" * int(round(24 * frac))
        text = (f"sweep {self.name}: [{bar:<24}] {finished}/{self.total}  done {ok}  failed {failed}  "
                f"running {running}  remaining {remaining}  ETA {eta}  ({self._clock(now - self.t0)})")
        if self.tty:
            self.stream.write("\r" + text.ljust(len(self._text)))
        else:
            self.stream.write(text + "\n")
        self._text = text
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._text:
            self.stream.write("\n")
            self.stream.flush()


# ------------------------------------------------------------------------------------------- the sweep
def _fmu_files(infos: dict) -> dict[str, Path]:
    return {comp: Path(info.path).resolve() for comp, info in infos.items()}


def _check_spec(system, run_list: list[dict], config):
    """An Execution built (not run) with the scenario's own values: unknown names, outputs, step, method ->
    UserError; every swept name and value checked against its variable's type. A value outside its variable's
    range is not a bad specification (a Monte Carlo draw can fall there): that run is recorded as failed."""
    from ..describe.checks import merge_parameters
    from ..run.execution import Execution

    ex = Execution(system, config)
    seen: dict[str, set] = {}
    for params in run_list:
        for name, value in params.items():
            if value in seen.setdefault(name, set()):
                continue
            seen[name].add(value)
            _, problems = merge_parameters(system, ex.infos, {name: value}, ranges=False)
            if problems:
                raise UserError(f"{name}={value!r}: {problems[0]}")
    return ex


def _needed_outputs(system, outputs, metric_names: list[str], registered: dict) -> list[str] | None:
    base = list(outputs) if outputs is not None else list(system.outputs or [])
    if not base:
        return None  # every output of every unit is recorded
    for name in metric_names:
        generic = _split_metric(name, registered)
        extra = [generic[0]] if generic else list(getattr(registered[name], "outputs", []))
        base += [c for c in extra if c not in base]
    return base


def _summary_frame(records: list[dict], columns: list[str], metric_names: list[str],
                   dtypes: dict[str, str]) -> pd.DataFrame:
    rows = []
    for r in sorted(records, key=lambda r: r["run"]):
        row = {"run": r["run"], **{c: r["parameters"].get(c) for c in columns}, "status": r["status"],
               "error": r["error"], "warnings": len(r.get("warnings", [])), "wall_time_s": r["wall_time_s"]}
        row.update({m: r["metrics"].get(m, math.nan) for m in metric_names})
        rows.append(row)
    df = pd.DataFrame(rows, columns=["run", *columns, "status", "error", "warnings", "wall_time_s", *metric_names])
    df["run"] = df["run"].astype("int64")
    df["warnings"] = df["warnings"].astype("int64")
    for c in columns:
        df[c] = df[c].astype(dtypes[c])
    for m in metric_names:
        df[m] = df[m].astype("float64")
    df["wall_time_s"] = df["wall_time_s"].astype("float64")
    return df


def _dtype(values: list) -> str:
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int64"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "float64"
    return "object"


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def sweep(
    scenario,
    grid: dict[str, list] | None = None,
    monte_carlo: int | None = None,
    metrics: list[str] = (),
    workers: int | None = None,
    client=None,
    *,
    dist: dict[str, str | Distribution] | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    progress: bool = True,
    plot: str | Path | None = None,
    retry_failed: bool = False,
    reuse: bool = True,
    config=None,
    **options,
) -> pd.DataFrame:
    """Run ``scenario`` over a parameter ``grid`` ({name: values}, Cartesian product) and/or ``monte_carlo``
    samples of ``dist`` ({name: "normal(mu,sigma)" | "uniform(a,b)" | "lognormal(mu,sigma)"}), evaluate
    ``metrics`` per run and return the summary DataFrame (one row a run, also ``out/summary.parquet``).

    ``workers`` local processes (default: the usable cores), or the Dask cluster of ``client``. ``out``
    (default: a new temporary folder, ``df.attrs["out"]``) holds ``runs/``, ``summary.parquet`` and the
    per-run records; runs already complete there are skipped (failed ones too, unless ``retry_failed``).
    ``plot``: a PNG of every metric against every swept parameter (scatter matrix for Monte Carlo).
    ``reuse``: each worker keeps its FMU instances between runs and re-initializes them with fmi2Reset where
    that is valid (:class:`cosim.fmi.unit.UnitPool`); False instantiates every unit for every run (same results).
    The runs' options are a :class:`cosim.RunConfig` (``config`` and/or its fields as keywords, e.g.
    ``stop_time``, ``step``, ``method``, ``outputs``, ``every``, ``runtime``, ``parameters`` under the swept ones),
    except the per-run ones of :data:`cosim.run.config.PER_RUN`. Bad specifications raise :class:`UserError`
    before any run.
    """
    from ..describe.registry import metrics as registered_metrics
    from ..describe.scenario import load
    from ..describe.system import System
    from ..run.config import build

    config = build(config, **options)
    given = config.changed()
    for name in PER_RUN:
        if name in given:
            raise UserError(f"sweep: option {name} applies to one run (cosim.simulate), not to a sweep; leave it out")
    run_list = runs(grid, monte_carlo, dist, seed)
    metric_names = list(dict.fromkeys(metrics or ()))
    system = scenario if isinstance(scenario, System) else load(scenario)
    registry_name = system.name
    registered = registered_metrics(registry_name)
    for name in metric_names:
        _split_metric(name, registered)
    needed = _needed_outputs(system, config.outputs, metric_names, registered)
    ex = _check_spec(system, run_list, config.replace(outputs=needed, progress=False))
    recorded = [f"{c}.{v}" for c, v in ex.record]
    for name in metric_names:
        generic = _split_metric(name, registered)
        if generic is not None and generic[0] not in recorded:
            raise UserError(f"--metric {name}: {generic[0]!r} is not a recorded output"
                            f"{did_you_mean(close_matches(generic[0], recorded))}")
    files = _fmu_files(ex.infos)
    resolved = copy.deepcopy(system)
    for comp, path in files.items():
        resolved.components[comp].fmu = str(path)
    digests = {comp: hashlib.sha1(path.read_bytes()).hexdigest() for comp, path in files.items()}
    method = config.method
    spec = {"scenario": registry_name, "source": str(system.source), "stop_time": ex.stop_time,
            "step": ex.step_size, "method": method, "outputs": needed, "every": config.every, "fmus": digests}
    # the other options that change results, where set: a sweep of defaults keeps the key it always had
    spec.update({k: v for k, v in config.recorded().items() if k not in spec and k != "runtime" and k in given})
    base_key = hashlib.sha1(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()
    keys = [hashlib.sha1((base_key + json.dumps(p, sort_keys=True)).encode()).hexdigest() for p in run_list]

    out = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix=f"cosim-sweep-{registry_name}-"))
    out.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(k for p in run_list for k in p))
    dtypes = {c: _dtype([p[c] for p in run_list]) for c in columns}
    (out / "sweep.json").write_text(json.dumps(
        {**spec, "runtime": ex.runtime, "runtimes": ex.runtimes, "runtime_requested": config.runtime,
         "grid": {k: list(v) for k, v in (grid or {}).items()},
         "monte_carlo": monte_carlo, "dist": {k: str(parse_distribution(v, k)) for k, v in (dist or {}).items()},
         "seed": seed, "metrics": metric_names, "runs": len(run_list)}, indent=1, default=str))

    records: dict[int, dict] = {}
    for run, key in enumerate(keys):
        path = _record_path(out, run)
        if not path.exists():
            continue
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if rec.get("key") != key or rec.get("retry") or (retry_failed and rec.get("status") != "ok"):
            continue
        if rec.get("status") == "ok" and "warnings" not in rec:  # an earlier version's record: its checks unknown
            continue
        missing = [m for m in metric_names if m not in rec["metrics"]]
        if rec["status"] == "ok" and missing:  # metrics added since: evaluated from the stored partition
            try:
                df = pd.read_parquet(_partition(out, run)).set_index("time")
                rec["metrics"].update(evaluate_metrics(df, missing, registered, rec["parameters"]))
            except Exception:  # noqa: BLE001 - partition unusable: run again
                continue
            _write_atomic(path, lambda p, r=rec: p.write_text(json.dumps(r)))
        records[run] = rec
    skipped = len(records)
    todo = [r for r in range(len(run_list)) if r not in records]

    run_config = config.replace(stop_time=ex.stop_time, step=ex.step_size, outputs=needed, progress=False,
                                runtime="python")  # the FMU files are resolved already (``resolved``)
    job = _Job(resolved, registry_name, str(out.resolve()), run_config, metric_names, ident=base_key, reuse=reuse)
    bar = _Progress(registry_name, len(run_list), skipped, enabled=progress)
    if progress and skipped:
        sys.stderr.write(f"sweep {registry_name}: {skipped} of {len(run_list)} runs already complete in {out}, "
                         "skipped\n")
    if todo:
        if client is not None:
            job.fmus = {comp: (path.name, path.read_bytes()) for comp, path in files.items()}
            backend = _DaskBackend(client, job)
        else:
            backend = _LocalBackend(max(1, min(int(workers or _default_workers()), len(todo))), job)
        _drive(backend, todo, run_list, keys, records, bar, out)
    bar.close()

    summary = _summary_frame(list(records.values()), columns, metric_names, dtypes)
    _write_atomic(out / "summary.parquet", lambda p: summary.to_parquet(p, index=False))
    summary.attrs["out"] = str(out)
    if plot is not None:
        plot_summary(summary, plot, grid=[k for k, v in (grid or {}).items() if len(v) > 1],
                     monte_carlo=list(dist or {}), metrics=metric_names, title=registry_name)
    return summary


def _drive(backend, todo: list[int], run_list, keys, records: dict, bar: _Progress, out: Path) -> None:
    """Keep every worker slot busy (slots + a few queued), collect records, retry runs lost with a crashed
    worker process once, record them as failed the second time."""
    queue = list(reversed(todo))
    inflight: dict = {}
    attempts: dict[int, int] = {}
    ahead = backend.ahead  # tasks in flight per worker slot

    def counts():
        failed = sum(1 for r in records.values() if r["status"] != "ok")
        return len(records) - failed, failed, min(len(inflight), backend.slots), len(queue) + max(
            0, len(inflight) - backend.slots)

    def fail(run: int, message: str, retry: bool = False) -> None:
        """Record a run the workers could not report on; ``retry``: run it again when the sweep is re-run."""
        rec = {"run": run, "key": keys[run], "parameters": run_list[run], "status": "failed", "error": message,
               "wall_time_s": math.nan, "metrics": {}, "worker": "", "retry": retry}
        _write_atomic(_record_path(out, run), lambda p: p.write_text(json.dumps(rec)))
        records[run] = rec

    try:
        while queue or inflight:
            while queue and len(inflight) < backend.slots * ahead:
                run = queue.pop()
                attempts[run] = attempts.get(run, 0) + 1
                inflight[backend.submit(run, run_list[run], keys[run])] = run
            bar.update(*counts())
            for fut in backend.wait(set(inflight), timeout=1.0):
                run = inflight.pop(fut)
                exc = fut.exception()
                if exc is None:
                    records[run] = fut.result()
                    backend.release(fut)
                elif backend.broken(exc):  # the local pool lost a process: every run in flight is resubmitted
                    lost = [run, *inflight.values()]
                    inflight.clear()
                    for r in lost:
                        if attempts[r] >= 2:
                            fail(r, f"worker process died twice running it ({type(exc).__name__})", retry=True)
                        else:
                            queue.append(r)
                    break
                else:
                    fail(run, f"{type(exc).__name__}: {_one_line(exc)}")
            bar.update(*counts(), force=not queue and not inflight)
    except BaseException:
        for fut in inflight:
            fut.cancel()
        backend.close(cancel=True)
        raise
    backend.close()


# ------------------------------------------------------------------------------------------- plot
def plot_summary(summary: pd.DataFrame, path: str | Path, grid: list[str], monte_carlo: list[str],
                 metrics: list[str], title: str = "") -> list[Path]:
    """Every metric against every swept grid parameter (one line per value of a second grid parameter), and for
    Monte Carlo a scatter matrix of the sampled parameters and the metrics. Returns the PNGs written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok = summary[summary["status"] == "ok"]
    written: list[Path] = []
    if not metrics:
        return written
    if grid:
        fig, axes = plt.subplots(len(metrics), len(grid), figsize=(4.2 * len(grid), 3.0 * len(metrics)),
                                 squeeze=False)
        for i, m in enumerate(metrics):
            for j, p in enumerate(grid):
                ax = axes[i, j]
                other = next((g for g in grid if g != p), None)
                groups = ok.groupby(other, sort=True) if other is not None else [(None, ok)]
                for value, g in groups:
                    g = g.groupby(p, sort=True)[m].mean()  # Monte Carlo samples at a grid point: their mean
                    x = g.index.to_numpy()
                    numeric = np.issubdtype(np.asarray(x).dtype, np.number)
                    ax.plot(x if numeric else [str(v) for v in x], g.to_numpy(), "o-",
                            label=None if other is None else f"{other}={value}")
                ax.set_xlabel(p)
                ax.set_ylabel(m)
                ax.grid(alpha=0.3)
                if other is not None and i == 0:
                    ax.legend(fontsize=7)
        fig.suptitle(f"sweep {title}".strip())
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    if monte_carlo:
        target = path if not grid else path.with_name(f"{path.stem}-scatter{path.suffix}")
        cols = [c for c in [*monte_carlo, *metrics] if c in ok.columns]
        axes = pd.plotting.scatter_matrix(ok[cols].astype(float), figsize=(2.4 * len(cols), 2.4 * len(cols)),
                                          diagonal="hist", alpha=0.6)
        fig = np.asarray(axes).ravel()[0].get_figure()
        fig.suptitle(f"sweep {title}: Monte Carlo ({len(ok)} runs)".strip())
        fig.savefig(target, dpi=100)
        plt.close(fig)
        written.append(target)
    return written
