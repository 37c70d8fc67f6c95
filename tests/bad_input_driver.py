"""Run one command's bad-input cases in this process, one after another (tests/test_bad_input.py).

    python tests/bad_input_driver.py TARGET CASES.json RESULTS.json

TARGET is a module (run as ``python -m TARGET`` would run it) or a ``.py`` script. Each case of
CASES.json is {"id", "cwd", "args"}; RESULTS.json gets {"id", "status", "stdout", "stderr"}. The
file descriptors 1 and 2 are redirected per case, so native libraries' output is captured too.
One process serves all cases of a command: the Python start-up is paid once.
"""

from __future__ import annotations

import json
import os
import runpy
import sys
import tempfile
import traceback


def run_case(target: str, args: list[str]) -> int:
    """Exit status of one run of the command with ``args``; an escaped exception is a traceback."""
    sys.argv = [target, *args]
    try:
        if target.endswith(".py"):
            sys.path.insert(0, os.path.dirname(os.path.abspath(target)))  # as `python script.py` does
            try:
                runpy.run_path(target, run_name="__main__")
            finally:
                sys.path.pop(0)
        else:
            runpy.run_module(target, run_name="__main__", alter_sys=True)
        return 0
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # what a user would see as a traceback
        traceback.print_exc()
        return 99


def captured(target: str, args: list[str]) -> tuple[int, str, str]:
    """Exit status and everything written to fd 1 and fd 2 by one case."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        try:
            status = run_case(target, args)
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        out.seek(0)
        err.seek(0)
        return status, out.read().decode(errors="replace"), err.read().decode(errors="replace")


def main() -> None:
    target, cases_file, results_file = sys.argv[1:4]
    with open(cases_file) as f:
        cases = json.load(f)
    results = []
    for case in cases:
        os.chdir(case["cwd"])
        status, stdout, stderr = captured(target, case["args"])
        results.append({"id": case["id"], "status": status, "stdout": stdout, "stderr": stderr})
    with open(results_file, "w") as f:
        json.dump(results, f)


if __name__ == "__main__":
    main()
