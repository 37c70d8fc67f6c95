"""python -m children (exuchair.child_process): output, the child's one-line error, timeouts."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from conftest import gone_within

from exuchair.child_process import ChildError, run_jobs, run_module


def test_a_child_runs_with_this_project_from_any_directory(tmp_path):
    done = run_module("exuchair.describe", ["--points", "2"], cwd=tmp_path)
    assert "k_g1" in done.stdout


def test_bad_input_of_the_child_is_its_one_line_message():
    with pytest.raises(ChildError) as info:
        run_module("exuchair.describe", ["--config", "Z9"])
    assert info.value.status == 2
    assert info.value.message.startswith("unknown configuration 'Z9'")  # "prog: error: " removed
    assert "\n" not in info.value.message


def test_a_missing_module_and_a_timeout_are_child_errors():
    with pytest.raises(ChildError) as info:
        run_module("exuchair.no_such_module")
    assert info.value.status == 1 and "No module named exuchair.no_such_module" in info.value.message
    with pytest.raises(ChildError, match="timed out after 0.001 s") as info:
        run_module("exuchair.describe", timeout=0.001)
    assert info.value.status is None


def test_a_terminated_pool_ends_its_workers_and_fails_its_tasks_without_a_thread_error(monkeypatch):
    """close_pool(terminate=True), the Ctrl-C path of the study, the loads and the pitch pass:
    when it returns, the workers are gone, no task completed, and the pool's manager thread has
    ended without an exception (cancelling before terminating raced there: CPython gh-107219)."""
    import threading
    import time
    from concurrent.futures import wait
    from concurrent.futures.process import BrokenProcessPool

    from exuchair.child_process import close_pool, worker_pool

    errors = []
    monkeypatch.setattr(threading, "excepthook", lambda a: errors.append(a.exc_type.__name__))
    for _ in range(3):
        before = set(threading.enumerate())
        pool = worker_pool(2)
        pool.submit(time.sleep, 0).result()  # the workers are up
        procs = list(pool._processes.values())
        futures = [pool.submit(time.sleep, 60) for _ in range(6)]
        close_pool(pool, terminate=True)
        assert not any(p.is_alive() for p in procs)
        assert not wait(futures, timeout=0).not_done
        assert all(f.cancelled() or isinstance(f.exception(), BrokenProcessPool) for f in futures)
        assert not [t for t in set(threading.enumerate()) - before if t.is_alive()]
    assert errors == []


def _worker_left_by_a_killed_parent(tmp_path, start_delay: float, task: str, wait: float) -> bool:
    """Start a parent process with a 1-worker ``worker_pool``, submit ``task`` (source of a
    function ``task()`` in a module of its own), SIGKILL the parent ``wait`` s later, and say
    whether the worker still runs ``start_delay`` + 5 s after that. The worker imports the
    parent's script (multiprocessing's spawn does), which first sleeps ``start_delay`` s."""
    import os
    import signal
    import subprocess
    import sys
    import time

    (tmp_path / "the_task.py").write_text(task)
    (tmp_path / "parent.py").write_text(
        f"import time\ntime.sleep({start_delay})  # also in the worker, before its initializer\n"
        "from exuchair.child_process import worker_pool\n"
        "from the_task import task\n"
        "if __name__ == '__main__':\n"
        "    pool = worker_pool(1)\n"
        "    pool.submit(task)\n"
        "    print(*pool._processes, flush=True)\n"
        "    time.sleep(60)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    parent = subprocess.Popen([sys.executable, str(tmp_path / "parent.py")], stdout=subprocess.PIPE,
                              text=True, env=env, start_new_session=True)
    try:
        (worker,) = map(int, parent.stdout.readline().split())
        time.sleep(wait)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        return bool(gone_within({worker}, start_delay + 5.0))
    finally:
        try:
            os.killpg(parent.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_a_worker_whose_parent_is_killed_before_it_has_started_ends(tmp_path):
    """Issue 16's CI: the study's main process killed while its workers were still importing
    left them alive: the initializer then took init (the orphan's new parent) for the parent."""
    assert not _worker_left_by_a_killed_parent(tmp_path, start_delay=1.5, task="def task():\n    pass\n",
                                               wait=0.0)


def test_a_worker_inside_a_long_native_call_ends_with_its_killed_parent(tmp_path):
    """A watching thread cannot run while native code holds the GIL; the kernel's parent-death
    signal can. The worker holds the GIL in libc's sleep(30) when its parent is killed."""
    hold = "import ctypes\n\n\ndef task():\n    ctypes.PyDLL(None).sleep(30)  # keeps the GIL\n"
    assert not _worker_left_by_a_killed_parent(tmp_path, start_delay=0.0, task=hold, wait=1.5)


def _after(delay: float, value):
    time.sleep(delay)
    if isinstance(value, Exception):
        raise value
    return value


def test_run_jobs_keeps_the_jobs_order_and_uses_every_executor():
    """run_jobs: values in the order of the jobs although they finish in another; a free executor
    takes the next job; a job's exception reaches the caller."""
    names: list[str] = []

    def job(delay, value):
        names.append(threading.current_thread().name.split("_")[0])
        return _after(delay, value)

    with ThreadPoolExecutor(1, "a") as a, ThreadPoolExecutor(1, "b") as b:
        jobs = [(job, (0.3, 1)), (job, (0.0, 2)), (job, (0.0, 3)), (job, (0.0, 4))]
        assert run_jobs(jobs, [a, b]) == [1, 2, 3, 4]
        assert sorted(names[:2]) == ["a", "b"] and names[2:] == ["b", "b"]  # a is busy with the first
        with pytest.raises(ValueError, match="bad figure"):
            run_jobs([(job, (0.0, 1)), (job, (0.0, ValueError("bad figure")))], [a, b])


def _entered() -> float:
    return time.time()


def _raise_in_worker(text: str) -> None:
    raise ValueError(text)


def test_a_direct_worker_answers_in_order_and_raises_the_worker_s_exception():
    """DirectWorker: the value of each call; an exception in the worker reaches the caller with
    the worker's traceback as a note; a second call while one runs is refused, not queued; a
    call that cannot be pickled is refused before anything reaches the worker."""
    from exuchair.child_process import DirectWorker

    worker = DirectWorker()
    try:
        assert worker.submit(divmod, 17, 5).result(timeout=60) == (3, 2)
        with pytest.raises(ValueError, match="bad case") as info:
            worker.submit(_raise_in_worker, "bad case").result(timeout=60)
        assert "in the worker process" in "".join(getattr(info.value, "__notes__", []))
        busy = worker.submit(time.sleep, 0.5)
        with pytest.raises(RuntimeError, match="still busy"):
            worker.submit(divmod, 1, 1)
        assert busy.result(timeout=60) is None and worker.submit(divmod, 7, 2).result(timeout=60) == (3, 1)
        with pytest.raises(Exception, match="pickle"):  # refused unsent: the worker stays free
            worker.submit(divmod, lambda: 1, 2)
        assert worker.submit(divmod, 9, 4).result(timeout=60) == (2, 1)
    finally:
        worker.close()
    assert not worker._proc.is_alive()


def test_a_direct_worker_starts_its_call_while_the_submitting_process_holds_the_gil():
    """The study's reason for DirectWorker: the call is in the worker's pipe when submit returns,
    so the worker starts it at once although the caller then keeps the GIL in native code for
    0.4 s (as its case writes keep it busy). A pool's own threads could only send it afterwards."""
    import ctypes

    from exuchair.child_process import DirectWorker

    worker = DirectWorker()
    try:
        worker.submit(_entered).result(timeout=60)  # the worker is up and has imported this module
        fut = worker.submit(_entered)
        sent = time.time()
        ctypes.PyDLL(None).usleep(400_000)  # keeps the GIL: no other thread of this process runs
        assert fut.result(timeout=60) - sent < 0.2
    finally:
        worker.close()


def test_a_killed_or_terminated_direct_worker_fails_its_call_and_leaves_no_thread():
    """A worker that dies in a call (a crash) and one ended by close(terminate=True) (the study's
    Ctrl-C path): the call's Future raises WorkerGone, the process and the reader thread end."""
    import os
    import signal

    from exuchair.child_process import DirectWorker, WorkerGone

    before = set(threading.enumerate())
    for how in ("kill", "terminate"):
        worker = DirectWorker()
        worker.submit(divmod, 1, 1).result(timeout=60)
        fut = worker.submit(time.sleep, 60)
        if how == "kill":
            os.kill(worker.pid, signal.SIGKILL)
            with pytest.raises(WorkerGone, match="ended before it answered"):
                fut.result(timeout=30)
        worker.close(terminate=True)
        with pytest.raises(WorkerGone):
            fut.result(timeout=0)
        with pytest.raises(WorkerGone, match="has ended"):
            worker.submit(divmod, 1, 1)
        assert not worker._proc.is_alive()
    assert not [t for t in set(threading.enumerate()) - before if t.is_alive()]
