"""`fwguide sweep`: thousands of runs of one scenario family, chunked, resumable, local or on Dask.

Runs are cut into chunks of consecutive run ids (fixed for a sweep folder by its manifest); a
chunk is computed by a worker and committed by the caller as one Parquet file, written atomically
(temp + rename), so a chunk is either wholly present or absent. Restarting the same command skips
the committed chunks; when all are in, they are merged into DIR/results.parquet (atomically,
sorted by run_id). A killed sweep therefore loses at most the chunks in flight and never
duplicates a run.

Inside a chunk, runs on the kinematic plant that differ only in per-UAV values are flown in one
engine call (`build.build_batch`, N = the group's size): path following that differs in start
pose, airspeed, bank limit, wind and numeric law parameters; tracking of a constant-velocity
target without a camera that differs in start pose, wind, the target's start, speed and course,
the standoff and numeric law parameters. Everything else (JSBSim, turbulence, navigation noise,
a camera, other target motions, different paths) is flown one run per call. A run that fails — an invalid
scenario, a trim failure, an exception — is recorded with status "error" and its message; if a
batched call fails, its runs are retried one by one so only the culprit is marked.

Where the chunks run: in this process (`workers=1`), a local process pool (default, one process
per core), a Dask LocalCluster (`dask_workers=N`) or an existing Dask cluster (`scheduler=
"tcp://host:port"`; its workers need fwguide installed, and the chunks' results come back to this
process, which alone writes files).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from dataclasses import dataclass
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fwguide.atomic import write_atomic, write_json_atomic
from fwguide.compiled import worker_context
from fwguide.experiments.batch.sweep_spec import SweepError, SweepSpec, parameter_columns

if TYPE_CHECKING:
    from distributed import Client

    from fwguide.scenario import Scenario


CHUNK_SIZE = 100
CONNECT_DEADLINE_S = 20.0
LOCK = ".sweep.lock"
"""Held with flock while a sweep runs in the folder (released by the kernel on any exit, kill -9 too)."""
MANIFEST = "sweep.json"
RESULTS = "results.parquet"
CHUNKS = "chunks"
PER_UAV_KEYS = {
    "uav": ("north_m", "east_m", "heading_deg", "altitude_m", "airspeed_mps", "bank_limit_deg"),
    "wind": ("north_mps", "east_mps"),
}
"""Keys a batch of path-following runs may differ in (`build.build_batch`), besides the law's numbers."""
TRACKING_PER_UAV_KEYS = {
    "uav": ("north_m", "east_m", "heading_deg", "altitude_m"),
    "wind": ("north_mps", "east_mps"),
    "target": ("north_m", "east_m", "speed_mps", "course_deg"),
    "tracking": ("standoff_m",),
}
"""Keys a batch of tracking runs may differ in (the airspeed and bank limit set the patterns' r)."""


@dataclass(frozen=True)
class SweepOutcome:
    runs: int
    failed: int
    chunks_computed: int
    chunks_reused: int
    results: Path


# ---------------------------------------------------------------- one chunk (runs in a worker)

def run_chunk(spec_data: dict, start: int, stop: int, single_thread: bool = False) -> pa.Table:
    """Fly runs start..stop-1 of the sweep; one row per run. `single_thread`: the caller runs one
    chunk per core already, so the engine's compiled loop (sim/loop.py) uses one thread."""
    from fwguide.scenario import ScenarioError, scenario_from_mapping

    if single_thread:
        from fwguide.sim.loop import limit_threads

        limit_threads(1)

    spec = SweepSpec.from_dict(spec_data)
    parameters = spec.parameters(start, stop)
    rows: list[dict | None] = [None] * len(parameters)
    scenarios = {}
    for i, params in enumerate(parameters):
        try:
            scenarios[i] = scenario_from_mapping(spec.scenario_mapping(params), f"run {start + i}")
        except ScenarioError as exc:
            rows[i] = {"status": "error", "error": str(exc)}
    groups: dict[str, list[int]] = {}
    for i, scenario in scenarios.items():
        groups.setdefault(_batch_key(scenario, i), []).append(i)
    for members in groups.values():
        for i, metrics in zip(members, _fly_group([scenarios[i] for i in members])):
            rows[i] = metrics
    table_rows = []
    for i, (params, row) in enumerate(zip(parameters, rows)):
        assert row is not None  # every run either failed to build (above) or was flown
        record: dict[str, Any] = {"run_id": start + i}
        record.update({key: value if key == "seed" else _column_value(value) for key, value in params.items()})
        record.setdefault("status", "ok")
        record.update(row)
        record.setdefault("error", None)
        table_rows.append(record)
    # Columns are the union of the rows' keys (a failed run has no metrics), each typed by all its values.
    names = list(dict.fromkeys(key for record in table_rows for key in record))
    return pa.table({name: pa.array([record.get(name) for record in table_rows]) for name in names})


def _column_value(value: object) -> str | bool | float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value if isinstance(value, (str, bool)) or value is None else json.dumps(value)
    return float(value)


def _flat(metrics: dict) -> dict:
    out = {}
    for key, value in metrics.items():
        if isinstance(value, (list, tuple)):
            value = "; ".join(str(v) for v in value)
        elif isinstance(value, float) and not math.isfinite(value):
            value = None
        elif hasattr(value, "item"):
            value = value.item()
        out[key] = value
    return out


def _batch_key(scenario: Scenario, index: int) -> str:
    from fwguide.build import batchable, is_number

    if not batchable(scenario):
        return f"single-{index}"
    data = scenario.model_dump(mode="json", warnings=False)  # a tracking scenario's path is None
    data["simulation"].pop("seed", None)  # nothing random in a batchable run: the seed changes nothing
    for table, keys in (TRACKING_PER_UAV_KEYS if scenario.is_tracking else PER_UAV_KEYS).items():
        for key in keys:
            data.get(table, {}).pop(key, None)
    guidance = data.get("guidance") or {}  # a tracking scenario may have none
    for key in list(guidance):
        if is_number(guidance[key]):
            guidance.pop(key)
    return json.dumps(data, sort_keys=True)


def _fly_group(scenarios: Sequence[Scenario]) -> list[dict]:
    if len(scenarios) > 1:
        try:
            return _fly_batched(scenarios)
        except Exception:  # noqa: BLE001 - any failure of the batch: isolate the culprit below
            pass
    return [_fly_single(s) for s in scenarios]


def _fly_single(scenario: Scenario) -> dict:
    try:
        if scenario.is_tracking:
            from fwguide.experiments.runs.track import fly_tracking

            return _flat(fly_tracking(scenario).metrics)
        from fwguide.experiments.runs.single import fly

        return _flat(fly(scenario).metrics)
    except Exception as exc:  # noqa: BLE001 - a failed run is a result, and the sweep goes on
        return {"status": "error", "error": " ".join(f"{type(exc).__name__}: {exc}".split())}


def _fly_batched(scenarios: Sequence[Scenario]) -> list[dict]:
    """N runs on the kinematic plant in one engine call (`build.build_batch`)."""
    from fwguide.build import build_batch, feasibility_warnings, fly_setup
    from fwguide.experiments.runs.single import run_metrics

    setup = build_batch(scenarios)
    result = fly_setup(setup, record=False)
    if setup.tracking is not None:
        from fwguide.experiments.runs.track import tracking_metrics

        return [_flat(tracking_metrics(s, setup, result.metrics, result.provider_state, uav=i))
                for i, s in enumerate(scenarios)]
    out = []
    for i, scenario in enumerate(scenarios):
        metrics = run_metrics(scenario, setup, result, uav=i)
        metrics["warnings"] = list(feasibility_warnings(scenario))
        out.append(_flat(metrics))
    return out


# ---------------------------------------------------------------- the sweep (runs in the caller)

def chunk_bounds(runs: int, chunk_size: int) -> list[tuple[int, int]]:
    return [(start, min(start + chunk_size, runs)) for start in range(0, runs, chunk_size)]


def _chunk_path(out_dir: Path, index: int) -> Path:
    return out_dir / CHUNKS / f"chunk-{index:06d}.parquet"


def prepare(spec: SweepSpec, out_dir: Path, chunk_size: int) -> int:
    """Create or check DIR's manifest; returns the chunk size the folder uses. SweepError if DIR
    holds another sweep."""
    manifest_path = out_dir / MANIFEST
    digest = spec.digest()
    if manifest_path.exists():
        try:
            manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise SweepError(f"{manifest_path}: unreadable manifest ({exc}); delete the folder or use another --out")
        if manifest.get("digest") != digest:
            raise SweepError(f"{out_dir}: holds the results of another sweep (digest {manifest.get('digest')}, this one "
                             f"{digest}); use another --out or delete it")
        return int(manifest["chunk_size"])
    (out_dir / CHUNKS).mkdir(parents=True, exist_ok=True)
    write_json_atomic(manifest_path, {"digest": digest, "runs": spec.runs, "chunk_size": chunk_size,
                                      "parameters": parameter_columns(spec), "sweep": spec.to_dict()})
    return chunk_size


def run_sweep(spec: SweepSpec, out_dir: Path, *, chunk_size: int = CHUNK_SIZE, workers: int | None = None,
              dask_workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int], None] | None = None) -> SweepOutcome:
    """Fly every run not yet committed in `out_dir`, then merge. `progress(n)` is called with the
    number of runs each committed (or reused) chunk holds."""
    out_dir = Path(out_dir)
    with contextlib.ExitStack() as stack:
        # Connect first: an unreachable scheduler must fail before anything is written.
        client = _dask_client(stack, dask_workers, scheduler) if scheduler is not None or dask_workers is not None \
            else None
        out_dir.mkdir(parents=True, exist_ok=True)
        stack.enter_context(_folder_lock(out_dir))
        chunk_size = prepare(spec, out_dir, chunk_size)
        bounds = chunk_bounds(spec.runs, chunk_size)
        for stale in (out_dir / CHUNKS).glob(".*.tmp"):  # a killed writer's temp file; its chunk is redone
            stale.unlink()
        for k, (start, stop) in enumerate(bounds):
            _drop_if_invalid(_chunk_path(out_dir, k), start, stop)
        todo = [(k, b) for k, b in enumerate(bounds) if not _chunk_path(out_dir, k).exists()]
        reused = len(bounds) - len(todo)
        if progress and reused:
            progress(sum(stop - start for k, (start, stop) in enumerate(bounds) if _chunk_path(out_dir, k).exists()))
        spec_data = spec.to_dict()

        def commit(index: int, table: pa.Table) -> None:
            write_atomic(_chunk_path(out_dir, index), lambda tmp: pq.write_table(table, tmp))
            if progress:
                progress(table.num_rows)

        if todo:
            if client is not None:
                _run_dask(client, spec_data, todo, commit)
            else:
                _run_local(spec_data, todo, commit, workers)
    results = merge(out_dir, len(bounds))
    table = pq.read_table(results, columns=["status"])
    failed = int(np.sum(np.asarray(table.column("status").to_pylist()) != "ok"))
    return SweepOutcome(spec.runs, failed, len(todo), reused, results)


@contextlib.contextmanager
def _folder_lock(out_dir: Path) -> Iterator[None]:
    """An exclusive flock on DIR/.sweep.lock for the sweep's lifetime; SweepError if another
    sweep holds it."""
    import fcntl

    handle = open(out_dir / LOCK, "a+")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"{out_dir}: another sweep is running in this folder (it holds {LOCK}); wait for it "
                             "or use another --out") from None
        yield
    finally:
        handle.close()


def _drop_if_invalid(path: Path, start: int, stop: int) -> None:
    """Delete a committed chunk that is unreadable or does not hold exactly runs start..stop-1
    (a corrupt file, or one from another chunking): it is recomputed."""
    if not path.exists():
        return
    try:
        ids = pq.read_table(path, columns=["run_id"]).column("run_id").to_pylist()
        valid = ids == list(range(start, stop))
    except (OSError, pa.ArrowException, KeyError):
        valid = False
    if not valid:
        path.unlink()


def _die_with_parent() -> None:
    """Pool initializer: on Linux, the worker gets SIGKILL when the sweep's process dies (a kill
    -9 of the sweep would otherwise leave its workers running)."""
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(1)


def _run_local(spec_data: dict, todo: Sequence[tuple[int, tuple[int, int]]], commit: Callable[[int, pa.Table], None],
               workers: int | None) -> None:
    count = workers if workers is not None else (os.cpu_count() or 1)
    if count <= 1 or len(todo) == 1:
        for index, (start, stop) in todo:
            commit(index, run_chunk(spec_data, start, stop))
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # Not forked (`compiled.worker_context`): the caller may have run parallel kernels already.
    with ProcessPoolExecutor(max_workers=min(count, len(todo)), initializer=_die_with_parent,
                             mp_context=worker_context()) as pool:
        futures = {pool.submit(run_chunk, spec_data, start, stop, True): index for index, (start, stop) in todo}
        for future in as_completed(futures):
            commit(futures[future], future.result())


def _dask_client(stack: contextlib.ExitStack, dask_workers: int | None, scheduler: str | None) -> Client:
    """A Dask client on a new LocalCluster of `dask_workers`, or on the cluster at `scheduler`
    (SweepError if it cannot be reached within 10 s)."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        cluster = stack.enter_context(LocalCluster(n_workers=dask_workers, threads_per_worker=1, processes=True,
                                                   dashboard_address=None))
        return stack.enter_context(Client(cluster))
    # Client(timeout=10) bounds the TCP connect, not the handshake: a service that accepts and
    # never answers (an HTTP server) hangs it, and one that answers garbage can make it read a
    # frame length of exabytes. So connect in a daemon thread with a deadline, and report any failure.
    import threading

    outcome: dict = {}

    def connect() -> None:
        try:
            outcome["client"] = Client(scheduler, timeout=10)
        except BaseException as exc:  # noqa: BLE001 - MemoryError included: reported, not raised
            outcome["error"] = exc

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_DEADLINE_S)
    if "client" in outcome:
        return stack.enter_context(outcome["client"])
    if thread.is_alive():
        raise SweepError(f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_DEADLINE_S:g} s")
    exc = outcome.get("error")
    detail = " ".join(str(exc).split())[:200]
    raise SweepError(f"--scheduler {scheduler}: cannot connect ({type(exc).__name__}: {detail})") from None


def _run_dask(client: Client, spec_data: dict, todo: Sequence[tuple[int, tuple[int, int]]],
              commit: Callable[[int, pa.Table], None]) -> None:
    from distributed import as_completed

    futures = {client.submit(run_chunk, spec_data, start, stop, True, pure=False): index
               for index, (start, stop) in todo}
    for future in as_completed(list(futures)):
        commit(futures[future], future.result())


def merge(out_dir: Path, chunks: int) -> Path:
    """All committed chunks as one table, sorted by run_id, written atomically to results.parquet."""
    try:
        tables = [pq.read_table(_chunk_path(out_dir, k)) for k in range(chunks)]
        table = pa.concat_tables(tables, promote_options="permissive").sort_by("run_id")
    except pa.ArrowException as exc:
        raise SweepError(f"{out_dir}: the committed chunks cannot be merged ({' '.join(str(exc).split())[:200]}); "
                         f"delete {out_dir / CHUNKS} to fly them again") from None
    return write_atomic(out_dir / RESULTS, lambda tmp: pq.write_table(table, tmp))
