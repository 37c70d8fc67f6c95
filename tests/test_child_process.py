"""python -m children (exuchair.child_process): output, the child's one-line error, timeouts."""

from __future__ import annotations

import pytest

from exuchair.child_process import ChildError, run_module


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
