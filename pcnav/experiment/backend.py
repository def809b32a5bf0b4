"""Where a sweep's trials run: in this process, a local process pool, or a Dask cluster.

What runs is a :class:`Job`: by default a sweep's trials, each worker with its own
Session; a study's units that are not trials (compare-rl's PPO runs) are another job
on the same backend. Local workers die with the process that started them, however it
ends (SIGKILL, SIGHUP, SIGQUIT included): each asks the kernel for a signal when its
parent dies (Linux's parent-death signal) and, beside it, polls its parent's process id.
"""

from __future__ import annotations

import ctypes
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any

from pcnav.config import Config, from_dict
from pcnav.errors import PcnavError, critical_section
from pcnav.experiment.trial import Session, TrialResult


@dataclass(frozen=True, order=True)
class TrialSpec:
    """One trial to run: the world's file and name, the replay budget, the trial index."""

    world: str
    budget: int
    trial: int
    world_path: str = field(compare=False)

    @property
    def key(self) -> tuple[str, int, int]:
        return (self.world, self.budget, self.trial)


START_METHOD = "spawn"
"""Worker processes start fresh: forking a parent that holds PyBullet clients or numba
threads is unsafe."""

PARENT_POLL_SECONDS = 1.0
"""How often a worker checks that its parent is alive (s), where no parent-death
signal exists."""

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Make this process (a worker of ``parent``) end when its parent does: SIGKILL on
    the parent's death (Linux, prctl PR_SET_PDEATHSIG), and a thread polling the parent
    every PARENT_POLL_SECONDS (other systems; a worker whose kernel holds the GIL is
    seen between kernels). A parent already gone ends the worker at once."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the signal was asked for
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_SECONDS)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="pcnav-parent-watch", daemon=True).start()


def no_named_semaphores() -> None:
    """Keep this worker from holding named semaphores that outlive it.

    A worker is stopped by SIGTERM (or SIGKILL) in the middle of a trial, so it never
    runs its exit finalizers. A multiprocessing lock it made (a named POSIX semaphore,
    recorded by the parent's resource tracker) is then never unlinked: the tracker
    unlinks it when the parent exits and prints "resource_tracker: There appear to be N
    leaked semaphore objects" on the user's terminal, after pcnav's last line. tqdm
    makes one such lock for its first bar (the planner's, in a trial). It only guards
    bars shared with forked children, and a spawned worker forks none, so a thread lock
    does the same job."""
    from tqdm import tqdm

    tqdm.set_lock(threading.RLock())


@dataclass(frozen=True)
class Job:
    """What a backend's workers run. ``setup(payload)`` builds a worker's state once per
    worker process (on Dask: per worker thread and payload); ``run(state, spec)``
    returns one spec's result. Both are module-level functions (they reach a worker by
    name); ``payload`` is JSON-able, and so is every spec's part that matters."""

    setup: Callable[[Any], Any]
    run: Callable[[Any, Any], Any]
    payload: Any


def _trial_session(config: dict[str, Any]) -> Session:
    """A worker's state for trials: one Session (one set of PyBullet clients)."""
    return Session(from_dict(config, "<worker>"))


def _run_trial(session: Session, spec: TrialSpec) -> TrialResult:
    return session.run_trial(spec.world_path, spec.budget, spec.trial)


def trial_job(cfg: Config) -> Job:
    """The trials of ``cfg`` (TrialSpec -> TrialResult)."""
    return Job(_trial_session, _run_trial, cfg.to_dict())


_worker_state: Any = None


def _init_worker(setup: Callable[[Any], Any], payload: Any, parent: int) -> None:
    """Process-pool initialiser: the job's state, once per process, ending with its
    ``parent`` and leaving no named semaphore behind when stopped."""
    global _worker_state
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops its workers (Ctrl-C)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # (a closed terminal): the parent does
    no_named_semaphores()
    _worker_state = setup(payload)


def _run_in_worker(run: Callable[[Any, Any], Any], spec: Any) -> Any:
    return run(_worker_state, spec)


_dask_states = threading.local()


def _run_on_dask(setup: Callable[[Any], Any], run: Callable[[Any, Any], Any],
                 payload_json: str, spec: Any) -> Any:
    """A Dask task: one state per worker thread, job and payload, kept between tasks."""
    states = getattr(_dask_states, "by_job", None)
    if states is None:
        states = _dask_states.by_job = {}
    key = (setup.__module__, setup.__qualname__, payload_json)
    if key not in states:
        states[key] = setup(json.loads(payload_json))
    return run(states[key], spec)


class Backend:
    """Where a job's specs run: in this process, a local process pool, or a Dask cluster.

    ``job``: what runs (default: the trials of ``cfg``, :func:`trial_job`); ``local``:
    the state specs run on in this process (one worker): the sweep's Session, or the
    job's own (None: built from the job's payload when first needed).
    """

    def __init__(self, cfg: Config | None, local: Any = None, workers: int | None = None,
                 scheduler: str | None = None, *, job: Job | None = None):
        self.job = trial_job(cfg) if job is None else job
        self.local, self.scheduler = local, scheduler
        self.workers = (os.cpu_count() or 1) if workers is None else workers
        if self.workers < 1:
            raise PcnavError(f"--workers {self.workers}: must be >= 1")
        self._client = None
        if scheduler is not None:
            try:
                from distributed import Client
                self._client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as err:
                raise PcnavError(f"--scheduler {scheduler}: cannot connect ({err})") from None

    def describe(self) -> str:
        if self._client is not None:
            return f"Dask scheduler {self.scheduler}"
        return f"{self.workers} worker{'s' if self.workers > 1 else ''}"

    def run(self, specs: Sequence[Any]) -> Iterator[Any]:
        """Run ``specs``; yield each result as soon as it is done (any order)."""
        if not specs:
            return
        if self._client is not None:
            yield from self._run_dask(specs)
        elif self.workers == 1:
            if self.local is None:
                self.local = self.job.setup(self.job.payload)
            for spec in specs:
                yield self.job.run(self.local, spec)
        else:
            yield from self._run_pool(specs)

    def _run_pool(self, specs: Sequence[Any]) -> Iterator[Any]:
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(specs)),
                                   mp_context=multiprocessing.get_context(START_METHOD),
                                   initializer=_init_worker,
                                   initargs=(self.job.setup, self.job.payload, os.getpid()))
        try:
            with critical_section():
                pending = {pool.submit(_run_in_worker, self.job.run, s) for s in specs}
            while pending:
                with critical_section():  # a signal is raised after the wait, not inside
                    done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        except BaseException:
            # Stopped (a signal, an error storing a result): end the specs in flight now
            # instead of waiting for them; they rerun on resume.
            with critical_section():
                for process in list((pool._processes or {}).values()):
                    process.terminate()
            raise
        finally:
            with critical_section():
                pool.shutdown(wait=True, cancel_futures=True)

    def _run_dask(self, specs: Sequence[Any]) -> Iterator[Any]:
        from distributed import as_completed as dask_completed

        payload_json = json.dumps(self.job.payload, sort_keys=True)
        futures = [self._client.submit(_run_on_dask, self.job.setup, self.job.run,
                                       payload_json, s, pure=False) for s in specs]
        try:
            for future in dask_completed(futures):
                yield future.result()
        finally:
            self._client.cancel(futures)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
