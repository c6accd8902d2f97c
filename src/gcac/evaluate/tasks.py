"""Independent evaluation tasks, run in-process or on Ray: :func:`run_tasks`.

A :class:`Task` is a module-level function with keyword arguments and the parameters that
name it in a report (scene, controller, seed, ...). :func:`run_tasks` runs a list of them

- **in-process** with ``workers=1`` and no ``address`` (Ray is not imported), one after the
  other in list order;
- **on Ray** otherwise (``pip install 'gcac[ray]'``): a local Ray started here with
  ``workers`` CPUs, or the cluster at ``address`` (``"auto"``, ``"ray://head:10001"``, ...),
  at most ``workers`` tasks in flight. A Ray instance already initialised by the caller is
  used as is and left running; one started here is shut down at the end.

Each task holds one CPU (Ray's ``num_cpus=1``; OpenCV inside a Ray task is told to use one
thread, as Ray already does for OpenMP), and so does the in-process run: ``workers=N`` uses
N cores, whichever engine runs it. On Ray the tasks of largest ``cost`` start first. (OpenCV's own threads gave the in-process run about 20 %
of the second core on the bench's 320x240 tasks: bench/results/parallel.md. That is the
price of ``workers=1`` meaning one core; ``workers=2`` uses both.) Results stream back as tasks finish (progress bar,
``on_result``) and are returned in task order, so a run on Ray returns the numbers of the
serial run: every task builds its own camera and controller from its arguments and shares
no state with the others. A task that raises (or whose worker dies) becomes a
:class:`TaskResult` with ``error`` set; the others still run.

We use Ray rather than a home-made process pool: it is the same code on a laptop and on a
cluster, schedules by CPU, and reports a dead worker as an error instead of hanging.
"""
from __future__ import annotations

import numbers
import os
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable

__all__ = ["Task", "TaskResult", "run_tasks", "RayMissing"]

_INSTALL = "pip install 'gcac[ray]'"


class RayMissing(ImportError):
    """Ray is needed (``workers > 1`` or an ``address``) but not installed."""


@dataclass(frozen=True)
class Task:
    """One unit of work.

    Attributes
    ----------
    fn : callable
        A module-level function (importable on the workers), called as ``fn(**kwargs)``.
    kwargs : dict
        Its keyword arguments (picklable).
    params : dict
        JSON-ready parameters naming the task in reports and error messages.
    cost : float
        Expected work relative to the other tasks (> 0; e.g. frames x pixels). On Ray the
        costliest tasks start first, so that no long task is left running alone at the
        end (longest-processing-time-first); results still come back in task order.
    """

    fn: Callable
    kwargs: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    cost: float = 1.0

    def describe(self) -> str:
        """``"scene=corridor controller=GT seed=3"``."""
        return " ".join(f"{k}={v}" for k, v in self.params.items()) or self.fn.__name__


@dataclass
class TaskResult:
    """What one task returned.

    Attributes
    ----------
    task : Task
    index : int
        Position in the task list.
    value : object
        The function's return value (None when it failed).
    error : str
        ``""`` on success, else the exception (type, message and the last traceback lines).
    seconds : float
        Wall time of the call inside its worker, s.
    """

    task: Task
    index: int
    value: object = None
    error: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.error

    def failure(self) -> dict:
        """JSON-ready ``{**params, "error": ...}`` of a failed task."""
        return {**self.task.params, "error": self.error}


def _call(fn, kwargs, *, one_thread: bool = False):
    """Run one task, never raising: ``(value, error, seconds)``."""
    if one_thread:
        import cv2
        cv2.setNumThreads(1)
    t0 = time.perf_counter()
    try:
        return fn(**kwargs), "", time.perf_counter() - t0
    except Exception as exc:                      # reported with the task's parameters
        tail = "".join(traceback.format_exception(exc)[-3:]).strip()
        return None, f"{type(exc).__name__}: {exc}\n{tail}", time.perf_counter() - t0


def _check(tasks, workers, address):
    tasks = list(tasks)
    for t in tasks:
        if not isinstance(t, Task):
            raise ValueError(f"tasks must be gcac.evaluate.tasks.Task objects, got "
                             f"{type(t).__name__}")
        if isinstance(t.cost, bool) or not (isinstance(t.cost, numbers.Real)
                                            and 0 < t.cost < float("inf")):
            raise ValueError(f"task cost must be a finite number > 0, got {t.cost!r} "
                             f"({t.describe()})")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be an integer >= 1 (or None: every CPU), got "
                         f"{workers!r}")
    if address is not None and (not isinstance(address, str) or not address):
        raise ValueError(f"address must be a Ray address such as 'auto' or "
                         f"'ray://host:10001', got {address!r}")
    return tasks


def run_tasks(tasks, *, workers: int | None = 1, address: str | None = None,
              progress: bool | None = None,
              label: str = "tasks", on_result=None) -> list[TaskResult]:
    """Run independent tasks, in-process (``workers=1``) or on Ray; results in task order.

    Parameters
    ----------
    tasks : sequence of Task
    workers : int or None
        Tasks run at once (>= 1), each on one core (OpenCV on one thread). ``1`` without
        ``address``: in-process, Ray not imported.
        Otherwise the CPUs of the local Ray started here, or the cap on tasks in flight on
        an existing Ray / cluster; None: every CPU (this machine's, or the cluster's).
    address : str, optional
        Address of a running Ray cluster (``"auto"``, ``"ray://head:10001"``).
    progress : bool or None
        Progress bar on stderr, one step per finished task: None when stderr is a
        terminal, True always (logs), False never.
    label : str
        Progress bar label.
    on_result : callable(TaskResult), optional
        Called as each task finishes (completion order).

    Returns
    -------
    list of TaskResult
        One per task, in the order of ``tasks``; failed tasks have ``error`` set.

    Raises
    ------
    RayMissing
        Ray is needed but not installed.
    ValueError
        Bad ``tasks``, ``workers`` or ``address``.
    """
    from .._progress import Progress
    tasks = _check(tasks, workers, address)
    if not tasks:
        return []
    bar = Progress(len(tasks), label, enabled=progress)
    failed = 0

    def done(res: TaskResult) -> None:
        nonlocal failed
        failed += not res.ok
        bar.update(1, status=res.task.describe() + (f" ({failed} failed)" if failed else ""))
        if on_result is not None:
            on_result(res)

    try:
        if workers == 1 and address is None:
            return _run_here(tasks, done)
        return _run_ray(tasks, workers, address, done)
    finally:
        bar.close()


def _run_here(tasks, done) -> list[TaskResult]:
    """The in-process run: one worker, so OpenCV on one thread, as in a Ray worker (the
    caller's thread count is restored after)."""
    import cv2
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        out = []
        for i, t in enumerate(tasks):
            value, error, seconds = _call(t.fn, t.kwargs)
            out.append(TaskResult(t, i, value, error, seconds))
            done(out[-1])
        return out
    finally:
        cv2.setNumThreads(threads)


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise RayMissing(f"running tasks in parallel (workers > 1 or an address) needs Ray, "
                         f"which is not installed: {_INSTALL}, or use workers=1") from exc
    return ray


def _run_ray(tasks, workers, address, done) -> list[TaskResult]:
    ray = _import_ray()
    started = not ray.is_initialized()
    if started:
        # address="local": a new local Ray even when RAY_ADDRESS or a `ray start` is around
        kw = ({"address": "local", "num_cpus": workers or os.cpu_count()} if address is None
              else {"address": address})
        ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kw)
    try:
        if workers is None:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        out: list[TaskResult | None] = [None] * len(tasks)
        # costliest first (stable: equal costs keep the list order); pop() takes the last
        queue = sorted(enumerate(tasks), key=lambda it: (-it[1].cost, it[0]))[::-1]
        flight = {}
        while queue or flight:
            while queue and len(flight) < workers:
                i, t = queue.pop()
                flight[remote.remote(t.fn, t.kwargs, one_thread=True)] = i
            ready, _ = ray.wait(list(flight), num_returns=1)
            for ref in ready:
                i = flight.pop(ref)
                try:
                    value, error, seconds = ray.get(ref)
                except Exception as exc:          # the worker died, or Ray lost the task
                    value, error, seconds = None, f"{type(exc).__name__}: {exc}", float("nan")
                out[i] = TaskResult(tasks[i], i, value, error, seconds)
                done(out[i])
        return out
    finally:
        if started:
            ray.shutdown()
