"""Where the commands run their independent jobs (leaderboard episodes, training seeds, tuning
trials): ``process`` (this machine: in-process or a pool of spawned processes) or ``ray`` (a
local Ray instance, or a running Ray cluster with ``address``).

A backend maps a picklable module-level function over a list of items and yields each
outcome as it completes: ``(index, value, None)``, or ``(index, None, reason)`` when the job
raised or its worker died (``reason`` is one line). A job is never retried, so what fails is
reported, and the rest run on. Closing the iterator early (Ctrl-C, an exception of the
caller) cancels the jobs not yet started and stops the running ones: at once, or, with
``graceful=True`` (trainings), by a signal that a training answers with a checkpoint
(SIGTERM to a worker process; Ray's KeyboardInterrupt in a task), waiting for them to end.

The results do not depend on the backend: a job is a pure function of its item (the
leaderboard's episodes seed everything from their spec), so the two backends give the same
numbers bit for bit (tests/test_backends_ray.py).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

__all__ = ["BACKENDS", "RAY_INSTALL", "Backend", "ProcessBackend", "RayBackend", "make_backend",
           "add_backend_arguments", "backend_from_args", "Outcome"]

BACKENDS = ("process", "ray")
RAY_INSTALL = "pip install 'octarm-gym[ray]'"
GRACE_SECONDS = 120.0  # graceful stop: how long to wait for the running jobs to end

log = logging.getLogger(__name__)

# (index of the item, the function's value or None, None or the one-line reason it failed)
Outcome = tuple[int, Any, "str | None"]


def _one_line(text: str, limit: int = 500) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _reason(exc: BaseException) -> str:
    return _one_line(f"{type(exc).__name__}: {exc}")


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the parent handles it, workers ignore it
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Backend:
    """The interface: :meth:`start` (connect; ValueError for what the user got wrong),
    :meth:`map` and :meth:`close`. Also a context manager (start, then close)."""

    name = "?"

    def start(self) -> Backend:
        return self

    def close(self) -> None:
        pass

    def describe(self) -> str:
        return self.name

    @property
    def slots(self) -> int:
        """How many jobs run at the same time."""
        return 1

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            on_start: Callable[[int], None] | None = None) -> Iterator[Outcome]:
        raise NotImplementedError

    def __enter__(self) -> Backend:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()


class ProcessBackend(Backend):
    """``workers == 1`` (or a single item): in this process, in order (``on_start(i)`` before
    each); else a pool of ``workers`` spawned processes. A worker process that dies breaks the
    pool: its job and those not yet finished fail with the reason (``concurrent.futures``
    cannot replace a dead worker)."""

    name = "process"

    def __init__(self, workers: int = 1, graceful: bool = False) -> None:
        if workers < 1:
            raise ValueError(f"--workers must be >= 1, got {workers}")
        self.workers = int(workers)
        self.graceful = graceful

    @property
    def slots(self) -> int:
        return self.workers

    def describe(self) -> str:
        return f"{self.workers} worker process(es)" if self.workers > 1 else "in-process"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            on_start: Callable[[int], None] | None = None) -> Iterator[Outcome]:
        if self.workers == 1 or len(items) <= 1:
            return self._serial(fn, items, on_start)
        return self._pool(fn, items, min(self.workers, len(items)), self.graceful)

    @staticmethod
    def _serial(fn: Callable[[Any], Any], items: Sequence[Any],
                on_start: Callable[[int], None] | None) -> Iterator[Outcome]:
        for i, item in enumerate(items):
            if on_start is not None:
                on_start(i)
            try:
                value = fn(item)
            except (KeyboardInterrupt, GeneratorExit):
                raise
            except BaseException as exc:  # the job's failure (even a SystemExit), not the run's
                yield i, None, _reason(exc)
                continue
            yield i, value, None

    @staticmethod
    def _pool(fn: Callable[[Any], Any], items: Sequence[Any], workers: int,
              graceful: bool) -> Iterator[Outcome]:
        from octarm_gym.model.kernel_cache import announce_if_cold

        announce_if_cold()  # the workers compile: say so here, once
        ctx = multiprocessing.get_context("spawn")  # no fork of a process with threads
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
        finished_all = False
        try:
            futures: dict[Future, int] = {pool.submit(fn, item): i for i, item in enumerate(items)}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=futures.__getitem__):
                    try:
                        value = fut.result()
                    except BrokenProcessPool as exc:
                        yield futures[fut], None, _one_line(f"worker process died: {exc}")
                    except KeyboardInterrupt:
                        raise
                    except BaseException as exc:  # the job raised, or its result cannot be pickled
                        yield futures[fut], None, _reason(exc)
                    else:
                        yield futures[fut], value, None
            finished_all = True
        finally:
            if finished_all:
                pool.shutdown(wait=True)
            else:  # Ctrl-C, or the caller stopped early
                procs = list((getattr(pool, "_processes", None) or {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                for proc in procs:
                    proc.terminate()  # SIGTERM to the pool's own workers, started above
                if graceful:  # a training answers SIGTERM with a checkpoint, then ends
                    for proc in procs:
                        proc.join(GRACE_SECONDS)
                        if proc.is_alive():
                            proc.kill()


def _require_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ValueError(f"--backend ray needs Ray, which is not installed: {RAY_INSTALL}") from None
    return ray


class RayBackend(Backend):
    """Each job a Ray task (1 CPU, never retried). ``address``: ``auto`` (the cluster this
    machine belongs to, after ``ray start``), ``HOST:PORT`` or ``ray://HOST:PORT``; None
    starts a local Ray instance with this machine's CPUs (and stops it in :meth:`close`).
    A Ray session already open in this process (``ray.init`` by the caller) is used as is.
    ``max_in_flight``: at most this many tasks submitted at once (None: all; Ray queues them);
    ``cpus_per_job``: the CPUs Ray reserves for each task.
    """

    name = "ray"

    def __init__(self, address: str | None = None, max_in_flight: int | None = None,
                 cpus_per_job: float = 1, graceful: bool = False) -> None:
        self._ray = _require_ray()
        if max_in_flight is not None and max_in_flight < 1:
            raise ValueError(f"--workers must be >= 1, got {max_in_flight}")
        self.address = address
        self.max_in_flight = max_in_flight
        self.cpus_per_job = cpus_per_job
        self.graceful = graceful
        self._owned = False

    def start(self) -> RayBackend:
        ray = self._ray
        if ray.is_initialized():
            return self
        kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING}
        if self.address is None:
            kwargs["num_cpus"] = os.cpu_count() or 1
        try:
            ray.init(address=self.address, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = f"--address {self.address}" if self.address else "a local Ray instance"
            raise ValueError(f"{where}: cannot start Ray ({_one_line(str(exc), 300)}); start a "
                             "cluster with 'ray start --head' first, or omit --address for a "
                             "local instance") from None
        self._owned = True
        return self

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()
        self._owned = False

    @property
    def cpus(self) -> int:
        ray = self._ray
        if not ray.is_initialized():
            return 0
        return int(ray.cluster_resources().get("CPU", 0))

    @property
    def slots(self) -> int:
        cpus = max(1, self.cpus)
        return cpus if self.max_in_flight is None else min(cpus, self.max_in_flight)

    def describe(self) -> str:
        where = self.address or "local instance"
        return f"Ray ({where}, {self.cpus} CPU(s))"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any],
            on_start: Callable[[int], None] | None = None) -> Iterator[Outcome]:
        self.start()
        return self._map(fn, items)

    def _map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Outcome]:
        ray = self._ray
        from ray import exceptions as rex

        remote = ray.remote(num_cpus=self.cpus_per_job, max_retries=0, retry_exceptions=False)(fn)
        limit = len(items) if self.max_in_flight is None else self.max_in_flight
        todo = iter(enumerate(items))
        refs: dict[Any, int] = {}

        def submit() -> None:
            while len(refs) < limit:
                nxt = next(todo, None)
                if nxt is None:
                    return
                refs[remote.remote(nxt[1])] = nxt[0]

        try:
            submit()
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    i = refs.pop(ref)
                    try:
                        value = ray.get(ref)
                    except rex.RayTaskError as exc:  # the job raised: the original exception
                        cause = getattr(exc, "cause", None)
                        why = _reason(cause) if isinstance(cause, BaseException) else \
                            _one_line(str(exc).splitlines()[-1] if str(exc) else repr(exc))
                        yield i, None, why
                    except (rex.WorkerCrashedError, rex.NodeDiedError) as exc:
                        yield i, None, _one_line(f"Ray worker died: {exc}")
                    except rex.RayError as exc:  # out of memory, object lost, ...
                        yield i, None, _reason(exc)
                    else:
                        yield i, value, None
                submit()
        finally:
            for ref in refs:  # interrupted: stop what is queued or running
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=not self.graceful)
            if refs and self.graceful:
                with contextlib.suppress(Exception):
                    ray.wait(list(refs), num_returns=len(refs), timeout=GRACE_SECONDS)


def make_backend(name: str, workers: int | None = None, address: str | None = None,
                 graceful: bool = False, cpus_per_job: float = 1) -> Backend:
    """A backend by name; ValueError for an unknown name, ``address`` without ``ray``, or
    ``ray`` when Ray is not installed (the message says how to install it). ``workers``:
    the process pool's size (None: 1), or the most Ray tasks at once (None: no limit)."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid ones are {list(BACKENDS)}")
    if name == "process":
        if address is not None:
            raise ValueError("--address needs --backend ray")
        return ProcessBackend(workers or 1, graceful=graceful)
    return RayBackend(address, workers, cpus_per_job=cpus_per_job, graceful=graceful)


def add_backend_arguments(parser: Any, what: str, workers: bool = False) -> None:
    """``--backend {process,ray}`` and ``--address ADDR``; ``what``: the jobs, e.g. 'episodes';
    ``workers``: also ``--workers K`` (how many jobs at the same time)."""
    if workers:
        parser.add_argument("--workers", type=int, default=None, metavar="K",
                            help=f"{what} at the same time (default: the process backend "
                                 f"min(their number, CPUs); Ray as many as the cluster's CPUs)")
    parser.add_argument("--backend", choices=BACKENDS, default="process",
                        help=f"where the {what} run: 'process' (this machine's worker processes, "
                             f"default) or 'ray' (Ray tasks; needs {RAY_INSTALL})")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --backend ray: the Ray cluster to join ('auto' after 'ray "
                             "start', or HOST:PORT); none starts a local Ray instance")


def backend_from_args(args: Any, workers: int | None, **kwargs: Any) -> Backend:
    """The backend of ``--backend``/``--address`` (not started yet); ``kwargs`` of
    :func:`make_backend`."""
    return make_backend(getattr(args, "backend", "process") or "process", workers,
                        getattr(args, "address", None), **kwargs)
