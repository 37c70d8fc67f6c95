"""Shared fixtures: parameter sets, conservative variants, analytic EMA surfaces.

The analytic surfaces are built from closed-form torque functions, so tests can compare the
spline against the exact function off the grid (the shipped OpenSim surfaces have no such
reference).
"""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from exuchair.ema import GAMMA_DOT_MAX, GAMMA_DOT_POINTS, GAMMA_POINTS, EMASurface
from exuchair.params import CONFIGURATIONS, Params, configuration

ROOT = Path(__file__).resolve().parents[1]
ALL_CONFIGS: tuple[str, ...] = tuple(CONFIGURATIONS)
# OpenSim runs only in subprocesses (exuchair/opensim_worker.py says why); tests that need it are
# skipped, without importing it, where the extra is not installed.
needs_opensim = pytest.mark.skipif(importlib.util.find_spec("opensim") is None,
                                   reason="the opensim extra is not installed")
# IPOPT options that undo ocp.problem.WARM_START's affine corrector: the warm steps as the study
# solved them before it (tests of the corrector and of the cycle it ended).
WITHOUT_CORRECTOR = {"ipopt.corrector_type": "none", "ipopt.skip_corr_if_neg_curv": "yes"}
# MUMPS's own defaults (IPOPT's), which ocp.problem.STEP_MUMPS replaces in the continuation steps
MUMPS_DEFAULTS = {"ipopt.mumps_pivot_order": 7, "ipopt.mumps_permuting_scaling": 7, "ipopt.mumps_scaling": 77}
# ... and its heuristics for infeasible problems, its monotone barrier update in the restoration
# phase and STEP_MUMPS too: every step as the study solved it when C3's i_r 0.5 chain cycled
# (tests/test_iteration_callback.py)
BEFORE_THE_CORRECTOR = {**WITHOUT_CORRECTOR, "ipopt.expect_infeasible_problem": "no",
                        "ipopt.resto.mu_strategy": "adaptive", **MUMPS_DEFAULTS}


def loaded_by(modules: str, among: tuple[str, ...]) -> set[str]:
    """Which of the modules ``among`` a fresh interpreter has loaded after ``import MODULES``
    (comma-separated), run from the repository root."""
    code = f"import sys, {modules}; print(' '.join(n for n in {among!r} if n in sys.modules))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert run.returncode == 0, run.stderr
    return set(run.stdout.split())


def sigint_as_in_a_terminal() -> None:
    """preexec_fn of a child that a test sends Ctrl-C: SIGINT at its default, as a shell's
    foreground job has it (a runner started in the background passes SIGINT ignored, and an
    ignored SIGINT is inherited through exec, so Python would never see the signal)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class SignalsInsideCasADi:
    """Converted by CasADi (``__SX__``), it sends this process SIGINT from inside the call, the
    way a Ctrl-C lands while CasADi converts its arguments (building dynamics, an NLP, a bound)."""

    def __SX__(self):
        import casadi as ca

        os.kill(os.getpid(), signal.SIGINT)
        return ca.SX(2.0)


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (from /proc; a zombie has ended, only its entry waits to be
    collected)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def gone_within(pids: set[int], seconds: float) -> set[int]:
    """The processes of ``pids`` still running after waiting up to ``seconds`` for them to end."""
    deadline = time.monotonic() + seconds
    while (left := {p for p in pids if alive(p)}) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


@pytest.fixture
def python_sigint():
    """Python's own SIGINT handler in this process for the test, whatever the runner inherited."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def ema_cli(*args: str) -> subprocess.CompletedProcess:
    """``python -m exuchair.ema ARGS`` run from the repository root."""
    return subprocess.run([sys.executable, "-m", "exuchair.ema", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


def random_states(model, n: int, seed: int) -> Iterator:
    """n random MinimalStates of an exudyn_model.ChairModel inside its feasible lever range."""
    from exuchair.exudyn_model import MinimalState

    lo, hi = model.fourbar.feasible_interval()
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield MinimalState(
            rng.uniform(lo, hi), rng.uniform(-4.0, 4.0), rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 2.0)
        )


def free_run(model, t_end: float, step: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Simulate an exudyn_model.ChairModel (or its pitch variant) built with sensors for t_end [s]
    with the undamped trapezoidal rule (spectral radius 1); its coordinates and velocities at
    every step, shape (n, 15)."""
    import exudyn as exu

    from exuchair.exudyn_model import BODIES

    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps, ss.timeIntegration.endTime = int(round(t_end / step)), t_end
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.5 * step
    model.mbs.SolveDynamic(ss)
    q = np.hstack([model.mbs.GetSensorStoredData(model.sensors[f"q_{n}"])[:, 1:4] for n in BODIES])
    qd = np.hstack([model.mbs.GetSensorStoredData(model.sensors[f"qd_{n}"])[:, 1:4] for n in BODIES])
    return q, qd


def conservative(p: Params) -> Params:
    """``p`` without rolling resistance: only gravity and inertia remain (a conservative model)."""
    return replace(p, chair=replace(p.chair, rolling_resistance=0.0))


def analytic_ago(gamma: np.ndarray, gamma_dot: np.ndarray) -> np.ndarray:
    """A smooth, strictly positive agonist capacity [N m]: angle dependence times a
    force-velocity-like factor falling with lever speed [rad] [rad/s]."""
    fv = 1.0 - 0.45 * np.tanh(gamma_dot / 2.0)
    return 60.0 * (1.0 + 0.3 * np.sin(2.0 * gamma)) * fv


def analytic_ant(gamma: np.ndarray, gamma_dot: np.ndarray) -> np.ndarray:
    """A smooth, strictly negative antagonist capacity [N m] (stronger when the lever moves
    forward, i.e. when the antagonist lengthens) [rad] [rad/s]."""
    fv = 1.0 + 0.45 * np.tanh(gamma_dot / 2.0)
    return -40.0 * (1.0 + 0.2 * np.cos(gamma) ** 2) * fv


def make_surface(gamma_lo: float = -0.6, gamma_hi: float = 1.2, n: int = GAMMA_POINTS,
                 m: int = GAMMA_DOT_POINTS, config: str = "test", source: str = "analytic") -> EMASurface:
    """Analytic surface on an n x m uniform grid over [gamma_lo, gamma_hi] [rad] x +-5pi/3 rad/s."""
    gamma = np.linspace(gamma_lo, gamma_hi, n)
    gamma_dot = np.linspace(-GAMMA_DOT_MAX, GAMMA_DOT_MAX, m)
    G, GD = np.meshgrid(gamma, gamma_dot, indexing="ij")
    return EMASurface(gamma, gamma_dot, analytic_ago(G, GD), analytic_ant(G, GD),
                      config=config, source=source)


@pytest.fixture
def surface() -> EMASurface:
    """The paper-sized (35 x 49) analytic surface."""
    return make_surface()


@pytest.fixture
def surface_factory() -> Callable[..., EMASurface]:
    """Builder of analytic surfaces of any grid size."""
    return make_surface


@pytest.fixture(params=ALL_CONFIGS)
def config_params(request: pytest.FixtureRequest) -> Params:
    """Parameter set of each of the seven configurations A0, B1-B3, C1-C3."""
    return configuration(request.param)


@pytest.fixture
def b2() -> Params:
    """The paper's best-performing configuration B2 with SPEC defaults."""
    return configuration("B2")


# ---- shoulder loads (issue 14): the shipped B2 result, whose surface comes from DAS3 (issue 11)
DAS3_RESULT = ROOT / "exuchair" / "data" / "demo" / "result_B2_1.75_1.0.npz"


@pytest.fixture(scope="session")
def das3_cache(tmp_path_factory) -> Path:
    """A DAS3 evaluation cache of this test session (exuchair.das3_arm)."""
    return tmp_path_factory.mktemp("das3_cache")


@pytest.fixture(scope="session")
def b2_loads(das3_cache):
    """(result, replay, DAS3 arm, ShoulderLoads) of the shipped B2 result (i_r 1.75, 1.0 m/s)."""
    from exuchair.das3_arm import das3_arm
    from exuchair.replay import replay
    from exuchair.result import Result
    from exuchair.shoulder_loads import shoulder_loads

    r = Result.load(DAS3_RESULT)
    rp = replay(r)
    arm = das3_arm(r.params, r.ema, cache=das3_cache)
    return r, rp, arm, shoulder_loads(r, rp, arm)
