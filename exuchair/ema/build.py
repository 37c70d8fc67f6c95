"""EMA builder: agonist and antagonist lever-torque surfaces from a musculoskeletal model (Eqs. 6-9).

For a configuration, the lever grid is 35 angles gamma over the feasible interval of the
four-bar (joint limits, Eq. 23) times 49 speeds gamma_dot over +-5 pi/3 rad/s (paper Sec. 2.2).
The four-bar gives alpha, beta and dalpha/dgamma, dbeta/dgamma at each gamma. The model gives,
per muscle element i, its lever moment arm and its maximal force F_i^max(gamma, gamma_dot) (full
activation, force-length-velocity, passive force included), and

    lambda_i = -dl_i/dgamma = -(dl_i/dalpha dalpha/dgamma + dl_i/dbeta dbeta/dgamma)    (Eq. 7)
    tau_ago  = sides * sum_i max(0, lambda_i) F_i^max                                  (Eq. 8)
    tau_ant  = sides * sum_i min(lambda_i, 0) F_i^max                                  (Eq. 9)

A muscle with lambda_i > 0 shortens, i.e. does positive work, when gamma_dot > 0 (lever pushed
forward): it is an agonist, as the paper defines it. ``sides`` = 2: the model is one arm, the
lumped model both (SPEC, bilateral symmetry).

Models (``model``): ``das3`` (the default; the paper's DAS3, vendored in exuchair/data, scaled
to the user and moved along the sagittal map of exuchair.das3_map; exuchair.das3_grid),
``upper_limb`` (the 15-unit teaching model of exuchair.musculoskeletal, rebuilt for the user when
the parameters change the arm), or an ``.osim`` file: a file with DAS3's arm joints is mapped like
DAS3, any other needs one shoulder and one elbow flexion coordinate (``shoulder``, ``elbow``;
every other coordinate stays at its default with zero speed; exuchair.opensim_worker).

Process layout: OpenSim and CasADi cannot share a process (exuchair.opensim_worker says why).
So this module, which uses the CasADi four-bar, never imports opensim: it runs
``python -m exuchair.opensim_worker`` on a request ``.npz`` (exuchair.child_process.exchange).
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from exuchair import DATA_DIR, SOURCE_ROOT
from exuchair.child_process import ChildError, exchange, run_module
from exuchair.das3_geometry import DAS3_MODEL, DAS3ModelError, read_arm_geometry
from exuchair.das3_grid import DAS3Error, das3_lever_grid
from exuchair.das3_map import GIRDLES
from exuchair.ema import GAMMA_DOT_MAX, GAMMA_DOT_POINTS, GAMMA_POINTS, EMASurface
from exuchair.kinematics import fourbar
from exuchair.musculoskeletal import DEFAULT_MODEL, ELBOW, SHOULDER
from exuchair.params import CONFIGURATIONS, Params, case_params, configuration, save_params

SIDES = 2  # arms the lumped model stands for (SPEC: bilateral symmetry)
MODELS = {"das3": DAS3_MODEL, "upper_limb": DEFAULT_MODEL}  # model names -> shipped files
DEFAULT_MODEL_NAME = "das3"
UNUSED_MOMENT_ARM = 1e-6  # m: an element whose moment arms stay below this is left out


class EMABuildError(RuntimeError):
    """The surfaces cannot be built (OpenSim missing, model or coordinates wrong, worker failed)."""


@dataclass(frozen=True)
class MuscleGrid:
    """Two-coordinate worker answer for n joint states x m speeds and N muscles (exuchair.opensim_worker)."""

    muscles: tuple[str, ...]
    max_force: np.ndarray  # (n, m, N) N
    moment_arm_shoulder: np.ndarray  # (n, N) m, OpenSim sign r = -dl/dalpha
    moment_arm_elbow: np.ndarray  # (n, N) m, r = -dl/dbeta
    length: np.ndarray  # (n, N) m
    lengthening_speed: np.ndarray  # (n, m, N) m/s
    velocity_ignored: np.ndarray  # (N,) bool
    fallback_points: np.ndarray  # (N,) int, points where the equilibrium failed (extrapolated)
    opensim_version: str


@dataclass(frozen=True)
class Elements:
    """What one model gives on the lever grid: element names (N,), lambda (n, N) [m/rad] (Eq. 7),
    F_max (n, m, N) [N], the elements left out {name: reason}, the elements whose force ignored
    the speed, and the model-specific provenance for the surface's ``source``."""

    names: tuple[str, ...]
    lam: np.ndarray
    max_force: np.ndarray
    left_out: dict[str, str] = field(default_factory=dict)
    velocity_ignored: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)


def write_default_model(path: str | Path = DEFAULT_MODEL, params_file: str | Path | None = None,
                        timeout: float = 120.0) -> Path:
    """Write the teaching model of exuchair.musculoskeletal to ``path`` (in a subprocess), for the
    user of ``params_file`` if given."""
    args = ["-o", str(Path(path).resolve())]
    if params_file:
        args += ["--params", str(Path(params_file).resolve())]
    try:
        with tempfile.TemporaryDirectory(prefix="exuchair-opensim-") as cwd:
            run_module("exuchair.musculoskeletal", args, timeout=timeout, cwd=cwd)
    except ChildError as exc:
        raise EMABuildError(f"writing the OpenSim model: {exc.message}") from None
    return Path(path)


def run_worker(model: str | Path, shoulder: str, elbow: str, alpha, beta, alpha_dot, beta_dot,
               activation: float = 1.0, timeout: float = 600.0) -> MuscleGrid:
    """Evaluate the muscles of a two-coordinate ``model`` at joint angles (n,) [rad] and speeds
    (n, m) [rad/s] in an OpenSim subprocess."""
    alpha, beta = np.atleast_1d(np.asarray(alpha, float)), np.atleast_1d(np.asarray(beta, float))
    alpha_dot, beta_dot = np.asarray(alpha_dot, float), np.asarray(beta_dot, float)
    if alpha_dot.ndim == 1:
        alpha_dot, beta_dot = alpha_dot[:, None], beta_dot[:, None]
    request = {"kind": np.array("joint_grid"), "model": np.array(str(Path(model).resolve())),
               "shoulder": np.array(shoulder), "elbow": np.array(elbow), "alpha": alpha, "beta": beta,
               "alpha_dot": alpha_dot, "beta_dot": beta_dot, "activation": np.array(float(activation))}
    try:
        out = exchange("exuchair.opensim_worker", request, timeout, "OpenSim worker")
    except ChildError as exc:
        raise EMABuildError(exc.message) from None
    return MuscleGrid(tuple(str(s) for s in out["muscles"]), out["max_force"], out["moment_arm_shoulder"],
                      out["moment_arm_elbow"], out["length"], out["lengthening_speed"],
                      out["velocity_ignored"].astype(bool), out["fallback_points"].astype(int),
                      str(out["opensim_version"][()]))


def lever_grid(p: Params, n_gamma: int = GAMMA_POINTS, n_gamma_dot: int = GAMMA_DOT_POINTS,
               gamma_dot_max: float = GAMMA_DOT_MAX) -> tuple[np.ndarray, np.ndarray]:
    """Uniform gamma [rad] over the feasible interval and gamma_dot [rad/s] over +-gamma_dot_max."""
    lo, hi = fourbar(p).feasible_interval()
    return np.linspace(lo, hi, n_gamma), np.linspace(-gamma_dot_max, gamma_dot_max, n_gamma_dot)


def lever_moment_arms(grid: MuscleGrid, dalpha: np.ndarray, dbeta: np.ndarray) -> np.ndarray:
    """lambda_i = dl_i/dgamma in the paper's sign (positive: shortens for gamma_dot > 0) [m/rad], (n, N)."""
    return grid.moment_arm_shoulder * dalpha[:, None] + grid.moment_arm_elbow * dbeta[:, None]  # Eq. 7


def ema_torques(lam: np.ndarray, max_force: np.ndarray,
                sides: float = SIDES) -> tuple[np.ndarray, np.ndarray]:
    """Agonist (>= 0) and antagonist (<= 0) maximal lever torques [N m], (n, m), from
    lambda (n, N) [m/rad] and F_max (n, m, N) [N]."""
    tau_i = lam[:, None, :] * max_force  # Eq. 6, per muscle unit
    tau_ago = sides * np.where(tau_i > 0.0, tau_i, 0.0).sum(axis=2)  # Eq. 8
    tau_ant = sides * np.where(tau_i < 0.0, tau_i, 0.0).sum(axis=2)  # Eq. 9
    return tau_ago, tau_ant


@dataclass(frozen=True)
class Build:
    """Everything one build produced: the grid, the surfaces and the per-element data."""

    config: str
    gamma: np.ndarray  # (n,) rad
    gamma_dot: np.ndarray  # (m,) rad/s
    tau_ago: np.ndarray  # (n, m) N m
    tau_ant: np.ndarray  # (n, m) N m
    elements: Elements  # names, lambda (n, N) m/rad (Eq. 7), F_max (n, m, N) N, left out
    source: str

    @property
    def lam(self) -> np.ndarray:
        """Lever moment arms lambda_i [m/rad], (n, N), Eq. 7."""
        return self.elements.lam

    def surface(self, isometric: bool = False) -> EMASurface:
        """The SPEC surface (optionally its isometric variant, tau(gamma, gd) := tau(gamma, 0))."""
        s = EMASurface(self.gamma, self.gamma_dot, self.tau_ago, self.tau_ant, config=self.config,
                       source=self.source)
        return s.isometric() if isometric else s


def _label(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(SOURCE_ROOT))
    except ValueError:
        return str(path.resolve())


def resolve_model(model: str | Path | None) -> tuple[str, Path, bool]:
    """(name, file, mapped like DAS3) of a model name (MODELS) or ``.osim`` file; default das3."""
    name = DEFAULT_MODEL_NAME if model is None else str(model)
    path = MODELS.get(name, Path(name))
    if not path.is_file():
        raise EMABuildError(f"model {name!r}: neither one of {', '.join(MODELS)} nor an existing .osim file")
    try:
        read_arm_geometry(path)
        das3 = True
    except DAS3ModelError:
        das3 = False
    return (name if name in MODELS else "file"), path, das3


def _das3_elements(p: Params, path: Path, ang: dict, gamma_dot: np.ndarray, girdle: str) -> Elements:
    try:
        names, lam, force, left_out, meta = das3_lever_grid(p, ang["alpha"], ang["beta"], ang["dalpha"],
                                                            ang["dbeta"], gamma_dot, path, girdle=girdle)
    except DAS3Error as exc:
        raise EMABuildError(str(exc)) from None
    return Elements(names, lam, force, left_out, (), meta)


def _joint_grid_elements(p: Params, name: str, path: Path, coords: tuple[str, str], ang: dict,
                         gamma_dot: np.ndarray) -> Elements:
    alpha_dot = ang["dalpha"][:, None] * gamma_dot[None, :]  # chain rule: alpha_dot = dalpha/dgamma gamma_dot
    beta_dot = ang["dbeta"][:, None] * gamma_dot[None, :]
    rebuilt = name == "upper_limb" and p.user != Params().user  # the teaching model of this user's arm
    with tempfile.TemporaryDirectory(prefix="exuchair-model-") as tmp:
        if rebuilt:
            save_params(p, Path(tmp) / "params.toml")
            path = write_default_model(Path(tmp) / "upper_limb.osim", Path(tmp) / "params.toml")
        grid = run_worker(path, *coords, ang["alpha"], ang["beta"], alpha_dot, beta_dot)
    lam = lever_moment_arms(grid, ang["dalpha"], ang["dbeta"])  # Eq. 7
    moves = (np.abs(grid.moment_arm_shoulder).max(axis=0) > UNUSED_MOMENT_ARM) | (
        np.abs(grid.moment_arm_elbow).max(axis=0) > UNUSED_MOMENT_ARM)
    reason = f"moment arms about both coordinates <= {UNUSED_MOMENT_ARM:g} m at every pose"
    ignored = tuple(m for m, v in zip(grid.muscles, grid.velocity_ignored, strict=True) if v)
    meta = {"shoulder": coords[0], "elbow": coords[1], "opensim": grid.opensim_version,
            "model_rebuilt_for_user": rebuilt,
            "force": "tendon force after Model.equilibrateMuscles at full activation",
            "velocity_ignored": list(ignored),
            "equilibrium_fallback_points": {m: int(c) for m, c in zip(grid.muscles, grid.fallback_points,
                                                                      strict=True) if c}}
    return Elements(tuple(n for n, u in zip(grid.muscles, moves, strict=True) if u), lam[:, moves],
                    grid.max_force[:, :, moves], {n: reason for n, u in zip(grid.muscles, moves, strict=True)
                                                  if not u}, ignored, meta)


def build(config: str, model: str | Path | None = None, shoulder: str | None = None, elbow: str | None = None,
          gamma: np.ndarray | None = None, gamma_dot: np.ndarray | None = None,
          n_gamma: int = GAMMA_POINTS, n_gamma_dot: int = GAMMA_DOT_POINTS,
          gamma_dot_max: float = GAMMA_DOT_MAX, sides: float = SIDES, params: Params | None = None,
          girdle: str = GIRDLES[0]) -> Build:
    """Build the EMA surfaces of configuration ``config`` from ``model`` (a name of MODELS or an
    ``.osim`` file; default DAS3) for ``params`` (default: the configuration's). ``gamma`` [rad]
    and ``gamma_dot`` [rad/s] override the SPEC grid (e.g. coarse checks); ``shoulder``/``elbow``
    name the coordinates of a two-coordinate model; ``girdle`` (GIRDLES) applies to DAS3."""
    p = configuration(config) if params is None else params
    if p.lever.ema_hand is not None:  # the lever arm this surface is built for (grid and four-bar)
        p = replace(p, lever=replace(p.lever, hand=p.lever.ema_hand))
    name, path, das3 = resolve_model(model)
    if das3 and (shoulder or elbow):
        raise EMABuildError("--shoulder/--elbow name the coordinates of a two-coordinate model; "
                            f"{name} is mapped by the shoulder rhythm (exuchair.das3_map)")
    if not das3 and girdle != GIRDLES[0]:
        raise EMABuildError(f"--girdle applies to DAS3 models only, not to {name}")
    g_grid, gd_grid = lever_grid(p, n_gamma, n_gamma_dot, gamma_dot_max)
    gamma = g_grid if gamma is None else np.asarray(gamma, float)
    gamma_dot = gd_grid if gamma_dot is None else np.asarray(gamma_dot, float)
    ang = fourbar(p).angles(gamma)
    if das3:
        el = _das3_elements(p, path, ang, gamma_dot, girdle)
    else:
        el = _joint_grid_elements(p, name, path, (shoulder or SHOULDER, elbow or ELBOW), ang, gamma_dot)
    tau_ago, tau_ant = ema_torques(el.lam, el.max_force, sides)  # Eqs. 8-9
    source = json.dumps({
        "builder": "exuchair.ema.build (python -m exuchair.ema build)", "model": name,
        "model_file": _label(path), "model_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "config": config, "activation": 1.0, "sides": sides,
        "grid": {"n_gamma": int(gamma.size), "n_gamma_dot": int(gamma_dot.size),
                 "gamma_range_rad": [float(gamma[0]), float(gamma[-1])],
                 "gamma_dot_max_rad_s": float(gamma_dot[-1])},
        "user": {"height_m": p.user.height, "mass_kg": p.user.mass, "upper_arm_m": p.user.upper_arm.length,
                 "forearm_m": p.user.forearm.length}, "lever_hand_m": p.lever.hand,
        "elements_used": list(el.names), "elements_left_out": el.left_out, **el.meta,
    }, sort_keys=True)
    return Build(config, gamma, gamma_dot, tau_ago, tau_ant, el, source)


def build_all(out_dir: str | Path = DATA_DIR, model: str | Path | None = None, shoulder: str | None = None,
              elbow: str | None = None, isometric: bool = False, params_file: str | Path | None = None,
              girdle: str = GIRDLES[0], **grid_options) -> list[Path]:
    """Build and write the surfaces ``ema_<config>[_isometric].npz`` of all seven configurations
    (default: DAS3 into the shipped exuchair/data); ``params_file`` applies over each configuration."""
    paths = []
    for name in CONFIGURATIONS:
        b = build(name, model, shoulder, elbow, params=case_params(name, params_file), girdle=girdle,
                  **grid_options)
        path = Path(out_dir) / f"ema_{name}{'_isometric' if isometric else ''}.npz"
        b.surface(isometric).save(path)
        paths.append(path)
    return paths
