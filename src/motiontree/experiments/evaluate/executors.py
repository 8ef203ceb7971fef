"""Where the runs of an evaluation or a sweep execute: in this process or on Dask workers.

Glossary:
- Executor: a value passed to ``run_evaluation`` and ``run_sweep``, like the planner's budget.
  ``InlineExecutor`` runs each job in this process; ``DaskExecutor`` sends jobs to the workers
  of a ``dask.distributed`` cluster: a ``LocalCluster`` on 127.0.0.1 (``--workers``
  processes) or the scheduler at an address the user gives (``--scheduler``).
- Shared context: a map's scene and grid and the graph (``runs.load_context``), built once in
  this process and sent to every worker once (``Client.scatter(broadcast=True)``), never once
  per run; workers read no file of the user's.
- Ticket: the number ``submit`` returns; ``completed`` yields ``(ticket, result)`` as runs
  finish, in any order, including runs submitted while it iterates.
- Security: a Dask scheduler runs whatever its clients send (pickled functions); its address
  must be trusted. The local cluster listens on 127.0.0.1 only, on random ports.
"""

from __future__ import annotations

import itertools
import logging
import math
import uuid
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from motiontree.errors import InputError
from motiontree.experiments.evaluate.runs import (
    Job,
    Result,
    Setup,
    SharedContext,
    crash_row,
    load_context,
    run_job_guarded,
)


@dataclass(frozen=True)
class ClusterConfig:
    """Every default of the executors."""

    scheduler: str | None = None  # a scheduler address (tcp://host:8786, tls://...); None: local
    workers: int = 1  # local worker processes (1 without a scheduler: this process)
    tls_ca_file: str | None = None  # Dask's Security(tls_ca_file=...)
    tls_cert: str | None = None  # Security(tls_client_cert=...)
    tls_key: str | None = None  # Security(tls_client_key=...)
    connect_timeout_s: float = 10.0  # how long to wait for a scheduler before giving up
    # A run lost with its worker is sent again; Dask reschedules it by itself as well, and
    # gives up (KilledWorker) when the same run was on 3 workers that died.
    resubmits: int = 2


CLUSTER_DEFAULTS = ClusterConfig()


class Executor(Protocol):
    """Runs jobs and yields their results as they finish (see the glossary)."""

    @property
    def warm_cache(self) -> bool:
        """Whether warming numba's cache in this process first saves each worker compiling the
        kernels itself (local worker processes share this machine's cache)."""
        ...

    def share(self, setup: Setup) -> Any:
        """The shared context of ``setup``, built here and sent to the workers once."""
        ...

    def submit(self, setup: Setup, shared: Any, job: Job, priority: int = 0) -> int:
        """Queue ``job`` with the context ``shared`` (from ``share``); returns its ticket.
        A job of higher ``priority`` starts before every queued job of lower priority."""
        ...

    def completed(self) -> Iterator[tuple[int, Result]]:
        """``(ticket, result)`` of every queued job as it finishes, until none is left."""
        ...


class InlineExecutor:
    """Every job in this process, one after another, in the order submitted."""

    warm_cache = False

    def __init__(self) -> None:
        self._queue: deque[tuple[int, Setup, Any, Job]] = deque()
        self._tickets = itertools.count()

    def share(self, setup: Setup) -> Any:
        return SharedContext(load_context(setup))

    def submit(self, setup: Setup, shared: Any, job: Job, priority: int = 0) -> int:
        ticket = next(self._tickets)
        if priority > 0:
            self._queue.appendleft((ticket, setup, shared, job))
        else:
            self._queue.append((ticket, setup, shared, job))
        return ticket

    def completed(self) -> Iterator[tuple[int, Result]]:
        while self._queue:
            ticket, setup, ctx, job = self._queue.popleft()
            yield ticket, run_job_guarded(setup, ctx, job)


@dataclass
class _Shared:
    setup: Setup
    future: Any  # distributed.Future of the scattered context


class DaskExecutor:
    """Jobs on the workers of a ``distributed.Client``; contexts scattered to every worker."""

    def __init__(self, client: Any, local: bool, config: ClusterConfig = CLUSTER_DEFAULTS) -> None:
        from distributed import as_completed

        self.client = client
        self.warm_cache = local
        self._config = config
        self._running = as_completed()
        self._jobs: dict[Any, tuple[int, Setup, _Shared, Job, int, int]] = {}
        self._tickets = itertools.count()
        # Keys are global on a scheduler: another client's runs must never share ours.
        self._prefix = f"motiontree-run-{uuid.uuid4().hex}"

    def share(self, setup: Setup) -> Any:
        return _Shared(setup, self._scatter(setup))

    def _scatter(self, setup: Setup) -> Any:
        return self.client.scatter(SharedContext(load_context(setup)), broadcast=True,
                                   hash=False)

    def _send(self, ticket: int, setup: Setup, shared: _Shared, job: Job, tries: int,
              priority: int) -> None:
        future = self.client.submit(run_job_guarded, setup, shared.future, job, pure=False,
                                    key=f"{self._prefix}-{ticket}-{tries}", priority=priority)
        self._jobs[future] = (ticket, setup, shared, job, tries, priority)
        self._running.add(future)

    def submit(self, setup: Setup, shared: Any, job: Job, priority: int = 0) -> int:
        ticket = next(self._tickets)
        self._send(ticket, setup, shared, job, 0, priority)
        return ticket

    def completed(self) -> Iterator[tuple[int, Result]]:
        for future in self._running:
            ticket, setup, shared, job, tries, priority = self._jobs.pop(future)
            if future.status == "finished":
                result = future.result()
                future.release()
                yield ticket, result
                continue
            why = _failure(future)
            future.release()
            if self.client.status not in ("running", "connecting"):
                # A sweep keeps the rows written so far; the same command resumes.
                where = getattr(self.client.scheduler, "address", "")
                raise InputError(f"lost the Dask scheduler {where}: {why}")
            if tries < self._config.resubmits:
                # The context dies with the last worker holding it: send it again if so.
                if shared.future.status != "finished":
                    shared.future = self._scatter(shared.setup)
                self._send(ticket, setup, shared, job, tries + 1, priority)
                continue
            yield ticket, crash_row(setup, job, why)


def _failure(future: Any) -> str:
    """What ended a future that did not finish: its exception, or its status."""
    try:
        exc = future.exception(timeout=5)
    except Exception as err:  # cancelled, or the client lost the scheduler
        exc = err
    if exc is None:
        return f"the run ended as {future.status}"
    return f"{type(exc).__name__}: {exc}"


def check_cluster_config(config: ClusterConfig) -> None:
    """``InputError`` for settings no executor can use (checked before anything runs)."""
    if config.workers < 1:
        raise InputError(f"--workers must be at least 1, got {config.workers}")
    if not (math.isfinite(config.connect_timeout_s) and config.connect_timeout_s > 0):
        raise InputError("the connect timeout must be a positive number of seconds, got "
                         f"{config.connect_timeout_s}")
    tls = (config.tls_ca_file, config.tls_cert, config.tls_key)
    if config.scheduler is not None and config.scheduler.startswith("tls://") and \
            config.tls_ca_file is None:
        raise InputError("a tls:// scheduler needs --tls-ca-file and --tls-cert (and --tls-key "
                         "unless the certificate file holds the key)")
    if any(t is not None for t in tls):
        if config.scheduler is None:
            raise InputError("the TLS options need --scheduler tls://HOST:PORT (the local "
                             "cluster listens on 127.0.0.1 only)")
        if not config.scheduler.startswith("tls://"):
            raise InputError(f"the TLS options need a tls:// scheduler address, got "
                             f"{config.scheduler!r}")
        if config.tls_ca_file is None or config.tls_cert is None:
            raise InputError("TLS needs --tls-ca-file and --tls-cert (and --tls-key unless "
                             "the certificate file holds the key)")
        for t in tls:
            if t is not None and not Path(t).is_file():
                raise InputError("no such certificate or key file", t)


def _security(config: ClusterConfig) -> Any:
    if config.tls_ca_file is None:
        return None
    from distributed.security import Security

    return Security(tls_ca_file=config.tls_ca_file, tls_client_cert=config.tls_cert,
                    tls_client_key=config.tls_key, require_encryption=True)


@contextmanager
def open_executor(config: ClusterConfig = CLUSTER_DEFAULTS) -> Iterator[Executor]:
    """The executor ``config`` names: ``InlineExecutor`` with no scheduler and one worker, a
    ``LocalCluster`` of ``config.workers`` processes on 127.0.0.1, or a client of the
    scheduler at ``config.scheduler``. Closed (the local cluster stopped) on leaving.

    ``InputError`` for bad settings or a scheduler that cannot be reached in
    ``config.connect_timeout_s``.
    """
    check_cluster_config(config)
    if config.scheduler is None and config.workers <= 1:
        yield InlineExecutor()
        return
    from distributed import Client, LocalCluster

    if config.scheduler is None:
        cluster = LocalCluster(
            n_workers=config.workers, threads_per_worker=1, processes=True,
            # Loopback only, random ports; the scheduler's HTTP server (its dashboard when
            # bokeh is installed) too, so that two sweeps never compete for port 8787.
            host="127.0.0.1", scheduler_port=0, dashboard_address="127.0.0.1:0",
            silence_logs=logging.CRITICAL,
        )
        try:
            with Client(cluster) as client:
                yield DaskExecutor(client, local=True, config=config)
        finally:
            cluster.close()
        return
    try:
        client = Client(config.scheduler, security=_security(config),
                        timeout=config.connect_timeout_s)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        text = " ".join(str(exc).split())[:200]
        raise InputError(f"cannot reach the Dask scheduler {config.scheduler!r}: "
                         f"{text or type(exc).__name__}") from None
    with client:
        yield DaskExecutor(client, local=False, config=config)
