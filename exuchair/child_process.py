"""Run a ``python -m`` command of this project in a child process.

``exit_with_parent`` is the other side: a worker process (e.g. of the study's process pool)
that ends as soon as its parent is gone, so a killed command leaves no process behind;
``worker_pool`` / ``close_pool`` make and end such pools, ``DirectWorker`` is one such process fed
without a pool's threads, ``run_jobs`` spreads calls over them.

Three places need a process of their own: the EMA builder runs OpenSim in
``python -m exuchair.opensim_worker`` (that module says why), and the demo and the validation
report solve OCP cases with ``python -m ocp.solve`` (exuchair never imports ocp). The child runs
with this interpreter and finds this project's packages first, also from a checkout that is not
installed; a failure becomes one ChildError carrying the child's own one-line message.
:func:`exchange` runs a child that answers one request ``.npz`` with one result ``.npz``.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from exuchair import SOURCE_ROOT
from exuchair.fileio import FileFormatError, load_npz, save_npz

if TYPE_CHECKING:
    from concurrent.futures import Executor, ProcessPoolExecutor

_ERROR_PREFIX = re.compile(r"^(?:[^:]*: )?error: ")  # "error: " or "python -m x: error: "


class ChildError(RuntimeError):
    """A child command that failed: its exit ``status`` (None on a timeout) and ``message``,
    the last line it wrote (stderr first), without its ``error:`` prefix."""

    def __init__(self, status: int | None, message: str):
        super().__init__(message)
        self.status, self.message = status, message


def _last_line(proc: subprocess.CompletedProcess) -> str:
    for stream in (proc.stderr, proc.stdout):
        lines = [ln for ln in (stream or "").splitlines() if ln.strip()]
        if lines:
            return _ERROR_PREFIX.sub("", lines[-1].strip())
    return f"exit status {proc.returncode}"


def run_module(module: str, args: Sequence[str] = (), timeout: float | None = None,
               cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m module args`` to completion (timeout [s]) and return it with its text
    output; raise ChildError if it fails or times out."""
    env = dict(os.environ)
    paths = [str(SOURCE_ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    env["PYTHONPATH"] = os.pathsep.join(paths)
    try:
        proc = subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                              timeout=timeout, env=env, cwd=cwd)
    except subprocess.TimeoutExpired:
        raise ChildError(None, f"python -m {module} timed out after {timeout:g} s") from None
    if proc.returncode != 0:
        raise ChildError(proc.returncode, _last_line(proc))
    return proc


def exchange(module: str, request: dict[str, np.ndarray], timeout: float | None = None,
             what: str = "") -> dict[str, np.ndarray]:
    """Run ``python -m module REQUEST.npz RESULT.npz`` in a scratch directory (a child such as
    OpenSim may drop log files in its working directory) and return the result's arrays, read
    with ``allow_pickle=False``; ChildError (prefixed by ``what``) if the child fails or its
    result cannot be read."""
    prefix = f"{what}: " if what else ""
    with tempfile.TemporaryDirectory(prefix="exuchair-child-") as tmp:
        save_npz(Path(tmp) / "request.npz", request)
        try:
            run_module(module, ["request.npz", "result.npz"], timeout=timeout, cwd=tmp)
            return load_npz(Path(tmp) / "result.npz", f"result of python -m {module}")
        except ChildError as exc:
            raise ChildError(exc.status, prefix + exc.message) from None
        except FileFormatError as exc:
            raise ChildError(0, prefix + str(exc)) from None


PARENT_POLL_S = 0.2  # how often a worker without a parent-death signal looks for its parent [s]
_PR_SET_PDEATHSIG = 1  # Linux prctl(2) option: the signal this process gets when its parent ends


def _kill_on_parent_death() -> bool:
    """Have the Linux kernel SIGKILL this process when its parent ends; False where prctl(2) is
    not there. Unlike a watching thread, this also ends a worker inside a native call that keeps
    the GIL."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def exit_with_parent() -> None:
    """Make this (worker) process end at once when its parent process ends, even by SIGKILL, and
    leave Ctrl-C to the parent (SIGINT ignored here). Meant as a process-pool initializer.

    On Linux the kernel's signal is bound to the parent's thread that started this process: a
    pool's workers start in the thread that submits to it, which must live as long as the pool
    (every pool here is fed by its command's main thread)."""
    import multiprocessing as mp

    known = mp.parent_process()  # the parent that started us; os.getppid() is init if it has gone
    parent = known.pid if known is not None else os.getppid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if _kill_on_parent_death():
        if os.getppid() != parent:  # the parent ended before the signal was set
            os._exit(1)
        return

    def watch() -> None:
        while os.getppid() == parent:  # an orphan is re-parented (to init or a subreaper)
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _one_core_each() -> None:
    """BLAS and OpenMP threads 1 in the workers started from now on (unless the user set them)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes ('spawn': CasADi and fork do not mix), one core
    each (BLAS threads 1 unless set), that end with this process and leave Ctrl-C to it."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    _one_core_each()
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                               initializer=exit_with_parent)


EXIT_STATUS_WAIT_S = 0.2  # how long a DirectWorker's reader waits for a gone worker's exit status [s]


class WorkerGone(RuntimeError):
    """A DirectWorker's process ended (killed, crashed or terminated) before it answered."""


def _serve(conn) -> None:
    """A DirectWorker's process: answer each ``(fn, args)`` from ``conn`` with ``(True, value)``
    or ``(False, exception)``, in order, until None or the end of the pipe."""
    import traceback

    exit_with_parent()
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        fn, args = job
        try:
            answer = (True, fn(*args))
        except Exception as exc:  # the caller's Future raises it, with this traceback as a note
            exc.add_note("in the worker process:\n" + traceback.format_exc())
            answer = (False, exc)
        try:
            conn.send(answer)
        except Exception as exc:  # the value or the exception cannot be pickled
            name = getattr(fn, "__name__", repr(fn))
            conn.send((False, RuntimeError(f"{name}: its answer cannot be sent back ({exc})")))


class DirectWorker:
    """One spawned worker process (as ``worker_pool(1)``: one core, ends with this process, leaves
    Ctrl-C to it) that the submitting thread feeds itself: ``submit`` has written the call into
    the worker's pipe when it returns. A pool hands each call to two threads of its own, which
    on a machine whose cores are all busy wait for one (4-5 ms per study task on 2 cores, while
    this process writes the last task's cases). One call at a time: submit to an idle worker."""

    def __init__(self) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        self._conn, theirs = ctx.Pipe()
        _one_core_each()
        self._proc = ctx.Process(target=_serve, args=(theirs,), daemon=True, name="exuchair-worker")
        self._proc.start()  # from this thread, which the worker's parent-death signal is bound to
        theirs.close()  # the pipe ends (EOF) when the worker does
        self._waiting: deque = deque()  # the Future of the call in the worker, if any
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, name="exuchair-worker-reader", daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    def submit(self, fn: Callable[..., Any], *args: Any):
        """Send ``fn(*args)`` (picklable by reference) to the worker; a Future of its value."""
        from concurrent.futures import Future

        fut: Future = Future()
        with self._lock:
            if self._waiting:
                raise RuntimeError("DirectWorker.submit: the worker is still busy with a call")
            if not self._proc.is_alive():
                raise WorkerGone(f"worker process {self._proc.pid} has ended")
            self._conn.send((fn, args))  # an argument that cannot be pickled raises here, unsent
            self._waiting.append(fut)
        return fut

    def _read(self) -> None:
        while True:
            try:
                ok, value = self._conn.recv()
            except (EOFError, OSError):
                break
            with self._lock:
                fut = self._waiting.popleft()
            fut.set_result(value) if ok else fut.set_exception(value)
        self._proc.join(EXIT_STATUS_WAIT_S)  # its exit status, for the message (the pipe has ended)
        with self._lock:
            waiting, self._waiting = list(self._waiting), deque()
        for fut in waiting:
            fut.set_exception(WorkerGone(f"worker process {self._proc.pid} ended before it answered "
                                         f"(exit status {self._proc.exitcode})"))

    def stop(self, terminate: bool = False) -> None:
        """Tell the worker to end after its current call, or end it at once (``terminate``, after
        Ctrl-C or an error; the call's Future then raises WorkerGone); ``join`` waits for it."""
        if terminate:
            self._proc.terminate()
            return
        try:
            with self._lock:
                self._conn.send(None)
        except OSError:  # the worker is gone already
            pass

    def join(self) -> None:
        """Wait until the worker process has ended (after ``stop``)."""
        self._proc.join()
        self._reader.join()
        self._conn.close()

    def close(self, terminate: bool = False) -> None:
        """``stop`` and ``join``: returns when the process has ended."""
        self.stop(terminate)
        self.join()


def run_jobs(jobs: Sequence[tuple[Callable[..., Any], tuple]], executors: Sequence[Executor]) -> list:
    """The value of every ``fn(*args)`` of ``jobs``, in their order, each run by whichever of the
    ``executors`` is free next, in the order of ``jobs`` (a job's exception propagates)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    values: list = [None] * len(jobs)
    pending, free, running = list(enumerate(jobs)), list(executors), {}
    while pending or running:
        while free and pending:
            k, (fn, args) = pending.pop(0)
            ex = free.pop(0)
            running[ex.submit(fn, *args)] = (k, ex)
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for fut in done:
            k, ex = running.pop(fut)
            values[k] = fut.result()
            free.append(ex)
    return values


def close_pool(pool: ProcessPoolExecutor, terminate: bool = False) -> None:
    """Shut ``pool`` down and wait for its processes to end (a pool left to end by itself can
    raise at interpreter exit, CPython gh-83279); ``terminate`` (after Ctrl-C or an error) ends
    running tasks instead of waiting for them."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
    for proc in procs if terminate else []:
        proc.terminate()
    # After a terminate the pool fails its pending tasks itself; a pending task cancelled before
    # (by shutdown's cancel_futures or by Executor.map on Ctrl-C) makes that raise in its
    # manager thread on CPython 3.11 (gh-107219): so no cancelling here, and callers submit.
    pool.shutdown(wait=True, cancel_futures=not terminate)
