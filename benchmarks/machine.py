"""What the benchmarks say about the machine and its load, and how they time one command.

Shared by ``study_benchmark.py`` and ``startup_benchmark.py`` (run as scripts from any
directory; the command under test runs in the source tree it is given, so two trees, e.g. this
one and a checkout of an older commit, can be timed in turns under the same conditions).
"""

from __future__ import annotations

import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ocp.study.paper import markdown_table

REPO = Path(__file__).resolve().parents[1]


def describe() -> str:
    """One line: CPU model, cores, OS, Python and CasADi versions."""
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        from importlib.metadata import version

        casadi = version("casadi")
    except Exception:  # noqa: BLE001 - a description, never a failure
        casadi = "?"
    return (f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, CasADi {casadi}")


@dataclass
class Timing:
    """One run of a command: wall time [s], CPU time of it and its children [s], load averages."""

    wall: float
    cpu: float
    load_before: float
    load_after: float
    returncode: int
    stdout: str


def run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None, timeout: float = 3600) -> Timing:
    """Run ``cmd`` (``python`` is this interpreter) in ``cwd`` and time it."""
    argv = [sys.executable if c == "python" else c for c in cmd]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, env={**os.environ, **(env or {})}, capture_output=True, text=True,
                          timeout=timeout)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-2000:])
    return Timing(wall, cpu, load0, os.getloadavg()[0], proc.returncode, proc.stdout)


def median(values: list[float]) -> float:
    """Median of the values (NaN for none)."""
    return statistics.median(values) if values else float("nan")


def table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table (the layout of the study's tables, numbers right-aligned)."""
    return "\n".join(markdown_table(header, rows))
