"""Local worker processes that never outlive the command that started them: a bounded
``--jobs``, a process pool whose workers exit when their parent dies (Linux
``prctl(PR_SET_PDEATHSIG)``, else a watchdog thread) and leave Ctrl-C to it, and a stop that
cancels queued work and ends running workers at once (Ctrl-C, an error). Used by
``uamqp sweep``, ``reproduce`` and ``spatial``."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from uamqp.errors import ParameterError

__all__ = ["MAX_JOBS", "bounded_jobs", "die_with_parent", "stop_pool", "worker_pool"]

MAX_JOBS = 256
"""Most worker processes a command starts (``--jobs``); fewer are started when there are
fewer cases or cores."""


def bounded_jobs(jobs: int, n_tasks: int, flag: str = "--jobs") -> int:
    """The worker processes to start for ``n_tasks`` tasks: ``jobs``, at most the tasks and
    the cores.

    Raises:
        ParameterError(flag): ``jobs`` is not an integer in 1 .. :data:`MAX_JOBS`.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise ParameterError(flag, jobs, f"an integer in 1 .. {MAX_JOBS} (worker processes; "
                             "at most the cases and the cores are started)")
    return max(1, min(jobs, n_tasks, os.cpu_count() or 1))


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Initializer of a worker process: it exits when the process ``parent_pid`` that
    started the pool dies, and leaves Ctrl-C to it (SIGINT ignored). On Linux the kernel
    sends SIGTERM when the worker's parent dies (``prctl(PR_SET_PDEATHSIG)``); where that is
    not available, or the worker's parent is not ``parent_pid`` (a fork server), a watchdog
    thread checks ``parent_pid`` every second."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    armed = False
    if sys.platform.startswith("linux"):
        try:
            armed = ctypes.CDLL(None, use_errno=True).prctl(
                _PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) == 0
        except (AttributeError, OSError):
            armed = False
    if not _alive(parent_pid):  # it died before the signal was armed
        os._exit(1)
    if not armed or os.getppid() != parent_pid:
        def watch() -> None:
            while _alive(parent_pid):
                time.sleep(1.0)
            os._exit(1)
        threading.Thread(target=watch, name="uamqp-parent-watchdog", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def worker_pool(jobs: int) -> Any:
    """A ``ProcessPoolExecutor`` of ``jobs`` workers that die with this process."""
    return ProcessPoolExecutor(max_workers=jobs, initializer=die_with_parent,
                               initargs=(os.getpid(),))


def stop_pool(pool: Any, finished: bool) -> None:
    """Shut ``pool`` down: wait for it if ``finished``, else cancel what is queued and end
    the running workers now (Ctrl-C, an error)."""
    if finished:
        pool.shutdown(wait=True)
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()


