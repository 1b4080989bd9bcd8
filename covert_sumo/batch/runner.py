"""Run a scenario's grid: skip finished runs, run the others in parallel, write each as it arrives.

Schedulers:

- ``None`` (default): a pool of worker processes on this machine (``jobs`` of them, default
  the number of CPUs; capped at :func:`available_workers`, with a warning when a given ``jobs``
  is lowered), started with the *spawn* method so no state (libsumo, open files, the
  batch lock) is inherited; libsumo runs one simulation per process and a process runs one run
  at a time. Workers ignore SIGINT: Ctrl-C stops the batch process, which terminates them.
  (A script that calls :func:`run_batch` needs the usual ``if __name__ == "__main__":`` guard.)
- ``"local"``: a Dask ``LocalCluster`` of ``jobs`` worker processes, one thread each.
- ``"tcp://HOST:PORT"`` (or ``tls://``): an existing Dask distributed scheduler, connected
  before anything is written (:data:`DASK_CONNECT_TIMEOUT_S`; any other address is refused at
  once, :func:`check_scheduler`). Its workers need
  ``covert_sumo`` installed (and, for sumo runs with ``osm``/``net`` files, the same paths);
  give them one thread each (``dask worker --nthreads 1``) because of libsumo.

SIGTERM is handled like Ctrl-C (the command line raises :class:`~covert_sumo.errors.Terminated`):
the workers are stopped and the session is logged as interrupted. A map that netconvert refuses
fails only its own runs (each records the error), the others go on.

Only the batch process writes to the batch folder (workers return the files, see
:mod:`covert_sumo.batch.execute`), through :class:`~covert_sumo.batch.store.RunStore`, so
an interrupted batch loses at most the runs in flight and a restart runs exactly those that are
not done. Runs are submitted in key order (a stable, well-mixed order), which also makes the
ETA representative early on.

Progress: one line on stderr, rewritten in place on a terminal and printed every
``progress_every_s`` seconds otherwise: finished/total, failures, elapsed time, and an ETA
from the mean wall time of the runs finished so far per (planner, slots) class.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import signal
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from ..atomic import write_text_atomic
from ..config import check_output_dir
from ..errors import ConfigError, CovertSumoError
from .aggregate import write_aggregate
from .execute import execute, failed_outcome
from .progress import Progress
from .scenario import RunSpec, Scenario
from .store import DONE, FAILED, MISSING, PARTIAL, RunStore

DEFAULT_OUT = Path("results") / "batch"
DASK_SCHEMES = ("tcp", "tls")  # addresses of a remote Dask scheduler
DASK_CONNECT_TIMEOUT_S = 5.0  # a remote scheduler that does not answer by then is refused, before anything is written
# A spawned worker with numpy, scipy and libsumo loaded takes about 190 MB (30 workers: +5.7 GB);
# --jobs is capped at the cores and at the available memory over this.
WORKER_MEMORY_MB = 250


@dataclass
class BatchResult:
    """What a batch session did."""

    name: str
    folder: Path
    total: int
    skipped: int  # already done before this session
    ran: int  # finished in this session (ok or failed)
    failed: int  # runs whose latest outcome is failed (this session or earlier)
    wall_s: float
    interrupted: bool = False
    aggregate_paths: list[Path] = field(default_factory=list)


def _worker_init() -> None:
    """Local pool worker: ignore Ctrl-C (the batch process stops the pool) and exit if the batch process dies.

    A SIGKILLed batch cannot terminate its workers, and they would wait for work forever (each holds
    both ends of the pool's queue); a daemon thread notices that the parent is gone and exits.
    """
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, name="covert-sumo-parent-watch", daemon=True).start()


@contextlib.contextmanager
def _child_threads(jobs: int) -> Iterator[None]:
    """Worker processes started meanwhile share the cores (unless the environment sets their threads).

    Each gets the usable cores over ``jobs`` numba threads (the DP stages) and one BLAS/OpenMP thread.
    """
    threads = {"NUMBA_NUM_THREADS": str(max(_usable_cores() // jobs, 1)), "OMP_NUM_THREADS": "1",
               "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    saved = {n: os.environ.get(n) for n in threads}
    for n, v in threads.items():
        os.environ.setdefault(n, v)
    try:
        yield
    finally:
        for n, old in saved.items():
            if old is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = old


def _usable_cores() -> int:
    """The CPUs this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


Sink = Callable[[dict[str, Any]], None]


CRASHED = ("the worker process died running this run (killed, or crashed in native code), and again when the run "
           "was retried alone")


@contextlib.contextmanager
def held_signals() -> Iterator[None]:
    """SIGINT and SIGTERM that arrive in the block act when it ends (a run stored is a run counted).

    Their handlers only note the signal meanwhile; once every handler is back, each signal noted is
    raised again, in the order they came, for its own handler (a signal may reach any thread of the
    process, but its Python handler runs in the main thread). Outside the main thread the block
    runs as it is.
    """
    noted: list[int] = []
    try:
        with contextlib.ExitStack() as restore:  # every handler comes back, even if a restored one raises
            for s in (signal.SIGINT, signal.SIGTERM):
                try:
                    before = signal.signal(s, lambda signum, _frame: noted.append(signum))
                except ValueError:  # not the main thread: handlers cannot change
                    break
                restore.callback(signal.signal, s, before if before is not None else signal.SIG_DFL)
            yield
    finally:
        for signum in dict.fromkeys(noted):  # an ignored SIGINT does not swallow a SIGTERM after it
            signal.raise_signal(signum)


def _run_local(payloads: list[dict[str, Any]], jobs: int, sink: Sink,
               worker: Callable[[dict[str, Any]], dict[str, Any]]) -> None:
    """Run ``payloads`` in a pool of ``jobs`` processes, passing each outcome to ``sink``.

    A worker process that dies (a native crash in SUMO, an out-of-memory kill) breaks the pool.
    The runs in flight then are each retried alone in a fresh one-process pool: a run that kills
    its worker again is recorded as failed (:data:`CRASHED`), the others' results are kept, and the
    remaining runs go on in a fresh pool. When the first max(4, 2·jobs) runs all kill their
    workers and none has finished, the workers cannot run at all: RuntimeError.
    """
    with _child_threads(jobs):  # the pools start their workers as runs are submitted
        _run_passes(payloads, jobs, sink, worker)


def _run_passes(payloads: list[dict[str, Any]], jobs: int, sink: Sink,
                worker: Callable[[dict[str, Any]], dict[str, Any]]) -> None:
    """:func:`_run_local`'s pools, one after the other."""
    queue = list(payloads)
    finished = crashed = 0
    while queue:
        broken = _pool_pass(queue, jobs, sink, worker)
        if broken is None:
            return
        in_flight, queue, done = broken
        finished += done
        for payload in in_flight:
            if _pool_pass([payload], 1, sink, worker) is None:
                finished += 1
            else:
                sink(failed_outcome(payload, CRASHED))
                crashed += 1
        if finished == 0 and crashed >= max(4, 2 * jobs):
            raise RuntimeError("batch worker processes keep dying before finishing any run (killed, or crashed in "
                               "native code); the runs finished so far are saved; run the batch again to resume")


def _pool_pass(payloads: list[dict[str, Any]], jobs: int, sink: Sink,
               worker: Callable[[dict[str, Any]], dict[str, Any]]
               ) -> tuple[list[dict[str, Any]], list[dict[str, Any]], int] | None:
    """One pool over ``payloads`` with at most ``jobs`` runs in flight; None when all finished.

    When a worker dies: (the runs in flight, the runs not started, the number finished in this pool).
    """
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init)
    procs: list[Any] = []
    clean = False
    upcoming = iter(payloads)
    pending: dict[Future[dict[str, Any]], dict[str, Any]] = {}
    finished = 0
    lost: list[dict[str, Any]] = []

    def fill() -> list[dict[str, Any]]:
        """Submit until ``jobs`` runs are in flight; the run refused by a pool broken meanwhile, if any."""
        for payload in upcoming:
            try:
                pending[pool.submit(worker, payload)] = payload
            except BrokenProcessPool:  # a worker died since the last wait: the pool takes nothing more
                return [payload]
            if len(pending) == jobs:
                break
        return []

    try:
        refused = fill()
        while pending or refused:
            procs = list(getattr(pool, "_processes", {}).values()) or procs
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                payload = pending.pop(fut)
                try:
                    outcome = fut.result()
                except BrokenProcessPool:
                    lost.append(payload)
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result: record and go on
                    outcome = failed_outcome(payload, exc)
                sink(outcome)
                finished += 1
            if lost or refused:
                lost += pending.values()  # the pool is broken: every run in it is lost
                return lost, refused + list(upcoming), finished
            refused = fill()  # keep the pool full
        clean = True
        return None
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:  # interrupted or broken: stop now; the runs in flight are retried (broken) or rerun on the next start
            procs = list(getattr(pool, "_processes", {}).values()) or procs
            pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                if p.is_alive():
                    p.terminate()
            for p in procs:
                p.join(timeout=5)


def _dask_client(scheduler: str, jobs: int) -> tuple[Any, Any]:
    """(client, cluster or None) of ``--scheduler`` (checked with :func:`check_scheduler`), connected up front.

    A remote scheduler that does not answer within :data:`DASK_CONNECT_TIMEOUT_S` is a
    :class:`ConfigError`, raised before the batch folder is touched.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(f"--scheduler {scheduler}: Dask is not installed; install the batch extra "
                          "(pip install 'covert_sumo[batch]')") from None
    import logging

    with _child_threads(jobs):
        if scheduler == "local":
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            return Client(cluster), cluster
        try:
            return Client(scheduler, timeout=f"{DASK_CONNECT_TIMEOUT_S:g}s"), None
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler within "
                              f"{DASK_CONNECT_TIMEOUT_S:g} s ({_one_line(exc)}); expected tcp://HOST:PORT of a running "
                              "scheduler, or 'local'") from None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def check_scheduler(scheduler: str | None) -> None:
    """Refuse (ConfigError) a ``--scheduler`` that is not ``local``, ``tcp://HOST:PORT`` or ``tls://HOST:PORT``."""
    if scheduler is None or scheduler == "local":
        return
    accepted = "accepted are 'local' or a scheduler address tcp://HOST:PORT (or tls://HOST:PORT)"
    scheme, sep, rest = scheduler.partition("://")
    host, colon, port = rest.rpartition(":")
    if not (sep and scheme in DASK_SCHEMES and colon and host and port.isdigit() and 0 < int(port) < 65536):
        raise ConfigError(f"--scheduler {scheduler!r}: {accepted}")


def _run_dask(payloads: list[dict[str, Any]], client: Any, sink: Sink,
              worker: Callable[[dict[str, Any]], dict[str, Any]]) -> None:
    from distributed import as_completed

    session = uuid.uuid4().hex[:8]
    by_key = {f"covert-run-{p['key']}-{session}": p for p in payloads}
    futures = client.map(worker, list(by_key.values()), key=list(by_key), pure=False, retries=0)
    for fut in as_completed(futures):
        payload = by_key[fut.key]
        try:
            outcome = fut.result()
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: record as failed
            outcome = failed_outcome(payload, exc)
        sink(outcome)
        fut.release()


def _close_dask(client: Any, cluster: Any) -> None:
    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)


def _prepare_networks(todo: list[RunSpec]) -> None:
    """Build (cache) each OSM network once here, not concurrently in every worker."""
    sources = set()
    for spec in todo:
        if spec.kind == "sumo":
            from ..model import Simulation
            from ..sim.cosim import network_source

            sim = spec.config["sim"]
            route = sim.get("route")
            osm, net = network_source(Simulation(osm=sim.get("osm"), net=sim.get("net"),
                                                 route=tuple(route) if isinstance(route, list) else route))
            if osm is not None and net is None:
                sources.add(osm)
    if sources:
        from ..sim.network import build_network

        for osm in sorted(sources):
            with contextlib.suppress(CovertSumoError):  # a bad map: its runs fail with this error in their workers
                build_network(osm)


def code_version() -> dict[str, Any]:
    """Where ``covert_sumo`` was imported from, the packages it computes with and, in a git checkout, its commit.

    ``versions``: :func:`~covert_sumo.versions.software_versions` (the same code on other packages or
    another processor flies other runs); ``git_commit`` and ``git_modified`` (the files changed since).
    """
    import subprocess

    import covert_sumo
    from covert_sumo.versions import software_versions

    package = Path(covert_sumo.__file__).resolve().parent
    info: dict[str, Any] = {"covert_sumo": covert_sumo.__version__, "path": str(package),
                            "versions": software_versions()}
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=package, capture_output=True, text=True, timeout=10,
                              check=False)
        if head.returncode == 0:
            info["git_commit"] = head.stdout.strip()
            status = subprocess.run(["git", "status", "--porcelain", "--", "."], cwd=package, capture_output=True,
                                    text=True, timeout=10, check=False)
            info["git_modified"] = [line[3:] for line in status.stdout.splitlines() if line.strip()]
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def manifest(scenario: Scenario) -> dict[str, Any]:
    """JSON-ready manifest of a batch: the scenario's name, kind, axes, groups and runs.

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.

    Returns
    -------
    dict
        The manifest (``manifest.json`` of the batch folder).
    """
    return {"name": scenario.name, "kind": scenario.kind, "description": scenario.description,
            "scenario_file": str(scenario.path), "axes": list(scenario.axes), "group_by": list(scenario.group_by),
            "runs": [{"key": r.key, "labels": r.labels} for r in scenario.runs]}


def batch_folder(scenario: Scenario, out: str | os.PathLike[str] | None = None) -> Path:
    """Folder of a scenario's batch: ``<out>/<scenario name>``.

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.
    out : str or os.PathLike, optional
        The parent folder (default ``DEFAULT_OUT``).

    Returns
    -------
    Path
        The batch folder (not created).
    """
    return Path(out if out is not None else DEFAULT_OUT) / scenario.name


def run_batch(scenario: Scenario, out: str | os.PathLike[str] | None = None, *, jobs: int | None = None,
              scheduler: str | None = None, progress: bool = True, stream: TextIO | None = None,
              worker: Callable[[dict[str, Any]], dict[str, Any]] = execute) -> BatchResult:
    """Run every run of ``scenario`` that is not done into ``<out>/<name>/`` and aggregate (see module docstring)."""
    requested = jobs
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ConfigError(f"--jobs {jobs}: accepted is an integer >= 1")
    check_scheduler(scheduler)
    folder = batch_folder(scenario, out)
    check_output_dir(folder, "--out" if out is not None else "batch folder")  # before anything is written
    if scheduler in (None, "local"):
        jobs = _capped_jobs(scenario.name, jobs, requested is not None)
    client, cluster = _dask_client(scheduler, jobs) if scheduler is not None else (None, None)
    try:
        return _run_batch(scenario, folder, jobs, scheduler, client, progress, stream, worker)
    finally:
        if client is not None:
            _close_dask(client, cluster)


def available_workers() -> tuple[int, int, int]:
    """(workers this machine can run, its usable cores, its available memory [MB]; -1 where unknown).

    Returns
    -------
    tuple of int
        At least 1 worker: the usable cores, and no more than the available memory over
        :data:`WORKER_MEMORY_MB`.
    """
    cores = _usable_cores()
    memory_mb = -1
    with contextlib.suppress(OSError, ValueError), open("/proc/meminfo", encoding="ascii") as stream:
        for line in stream:
            if line.startswith("MemAvailable:"):
                memory_mb = int(line.split()[1]) // 1024
    by_memory = memory_mb // WORKER_MEMORY_MB if memory_mb >= 0 else cores
    return max(1, min(cores, by_memory)), cores, memory_mb


def _capped_jobs(name: str, jobs: int, given: bool) -> int:
    """``jobs`` capped at :func:`available_workers`, with a warning on stderr when a given ``--jobs`` is lowered."""
    cap, cores, memory_mb = available_workers()
    if jobs <= cap:
        return jobs
    if given:
        memory = f", {memory_mb} MB available at about {WORKER_MEMORY_MB} MB per worker" if memory_mb >= 0 else ""
        print(f"batch {name}: warning: --jobs {jobs} capped at {cap} worker(s) ({cores} usable core(s){memory}); "
              "more workers than cores only slow the runs down", file=sys.stderr)
    return cap


def _run_batch(scenario: Scenario, folder: Path, jobs: int, scheduler: str | None, client: Any, progress: bool,
               stream: TextIO | None, worker: Callable[[dict[str, Any]], dict[str, Any]]) -> BatchResult:
    """:func:`run_batch` once the arguments are checked and a Dask ``client`` (if any) is connected."""
    store = RunStore(folder)
    t0 = time.monotonic()
    started = datetime.now(UTC).isoformat(timespec="seconds")
    code = code_version()
    with store.lock():
        store.clean()
        write_text_atomic(folder / "batch.json", json.dumps(manifest(scenario), indent=1) + "\n")
        write_text_atomic(folder / "scenario.toml", scenario.text)
        states = {spec.key: store.state(spec.key) for spec in scenario.runs}
        todo = [spec for spec in sorted(scenario.runs, key=lambda s: s.key) if states[spec.key] != DONE]
        skipped = len(scenario.runs) - len(todo)
        bar = Progress(scenario.name, todo, skipped, len(scenario.runs), jobs, stream, progress)
        if progress and stream is None:
            counts = {s: sum(v == s for v in states.values()) for s in (DONE, FAILED, PARTIAL, MISSING)}
            where = "this machine" if scheduler is None else f"Dask {scheduler}"
            print(f"batch {scenario.name}: {len(scenario.runs)} runs ({counts[DONE]} done, {counts[FAILED]} failed "
                  f"before, {counts[PARTIAL]} partial, {counts[MISSING]} new); {len(todo)} to run on {where} with "
                  f"{jobs} worker(s); output {folder}", file=sys.stderr)
        warning = stale_code_warning(scenario.name, folder, code, skipped)
        if warning:
            print(warning, file=stream or sys.stderr)
        bar.show(force=True)
        ran = 0

        def sink(outcome: dict[str, Any]) -> None:
            nonlocal ran
            with held_signals():  # an interrupt between storing and counting would leave a run out of 'ran'
                store.write(outcome["key"], outcome["files"])
                ran += 1
            bar.update(outcome["key"], outcome["status"], float(outcome.get("wall_s") or 0.0))

        interrupted = False
        try:
            if todo:
                _prepare_networks(todo)
                payloads = [spec.payload(scenario.name) for spec in todo]
                if client is None:
                    _run_local(payloads, jobs, sink, worker)
                else:
                    _run_dask(payloads, client, sink, worker)
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            bar.close()
            wall = time.monotonic() - t0
            failed = sum(store.state(spec.key) == FAILED for spec in scenario.runs)
            session = {"started_utc": started, "wall_s": round(wall, 3), "total": len(scenario.runs),
                       "skipped": skipped, "ran": ran, "failed": failed, "interrupted": interrupted,
                       "scheduler": scheduler or "processes", "jobs": jobs, "host": os.uname().nodename,
                       "code": code}
            with open(folder / "sessions.jsonl", "a", encoding="utf-8") as log:
                log.write(json.dumps(session) + "\n")
        result = write_aggregate(folder)
    return BatchResult(scenario.name, folder, len(scenario.runs), skipped, ran, failed, wall, False, result["paths"])


def stale_code_warning(name: str, folder: Path, code: dict[str, Any], kept: int) -> str:
    """A warning line when runs kept from earlier sessions were made by other code or packages ("" if none or unknown).

    Run keys hash the configuration, not the code, so a resumed batch keeps results of older code;
    packages count where both sessions recorded them (``code["versions"]``, :func:`code_version`).
    """
    if kept == 0 or "git_commit" not in code:
        return ""
    now = (code["git_commit"], tuple(code.get("git_modified", ())))
    ran = [s["code"] for s in sessions(folder) if s.get("ran") and "git_commit" in (s.get("code") or {})]
    other = [c for c in ran if (c["git_commit"], tuple(c.get("git_modified", ()))) != now]
    changed = package_changes([c.get("versions") or {} for c in ran], code.get("versions") or {})
    if not other and not changed:
        return ""
    commits = sorted({c["git_commit"][:7] + ("+modified" if c.get("git_modified") else "") for c in other})
    made = (f"by other code (commit {', '.join(commits)}; now {now[0][:7]}{'+modified' if now[1] else ''})"
            if other else "")
    packages = f"with other packages: {', '.join(changed)}" if changed else ""
    return (f"batch {name}: warning: {kept} finished run(s) are kept from earlier sessions, some made "
            f"{' and '.join(p for p in (made, packages) if p)}; delete {folder} to rerun them with this code")


def package_changes(earlier: Sequence[dict[str, str]], now: dict[str, str]) -> list[str]:
    """Each package (and the processor) of ``now`` differing in a recorded ``earlier`` set: 'numpy 2.3.1 (now 2.4.6)'.

    ``covert_sumo``'s own version is left out (the commit tells the code); an empty ``earlier`` entry was not
    recorded; a key an entry lacks ('numpy_paths not recorded (now X86_V3)': a package not installed then, or
    numpy's paths before they were recorded) counts as a change, as the runs may have flown otherwise.
    """
    out = set()
    for then in earlier:
        for key, value in now.items():
            if then and key != "covert_sumo" and then.get(key) != value:
                out.add(f"{key} {(then[key] or repr(then[key])) if key in then else 'not recorded'} (now {value})")
    return sorted(out)


def sessions(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The session log of a batch folder (oldest first)."""
    path = Path(folder) / "sessions.jsonl"
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue  # a line cut short by a kill
    return out
