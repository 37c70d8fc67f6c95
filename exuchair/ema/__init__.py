"""Equivalent Muscle Actuator (EMA) torque surfaces and activation dynamics (Eqs. 8-13).

The package: this module holds the surface type; ``exuchair.ema.build`` builds surfaces from an
OpenSim model, ``exuchair.ema.plots`` draws and compares them, ``python -m exuchair.ema`` is the
command line (``exuchair/ema/__main__.py``).

A surface holds the maximal agonist torque tau_ago >= 0 and antagonist torque tau_ant <= 0 on
the lever [N m] over a grid of lever angle gamma [rad] and lever speed gamma_dot [rad/s]
(SPEC file format). It is evaluated through a cubic B-spline CasADi interpolant, smooth for the
optimizer; the numpy interface calls the same interpolant, so both give the same numbers.
Outside the grid the inputs are clamped to its edges: the surface says nothing there, and the
OCP keeps the lever inside the grid by bounds. CasADi is imported where the interpolant is
first built: a replay reads surfaces and evaluates them without it (0.03 s of its start-up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from exuchair import DATA_DIR
from exuchair.ema.cells import EMACells
from exuchair.fileio import FileFormatError, load_npz, save_npz
from exuchair.pointwise import at_points
from exuchair.size_limits import EMA_AXIS_POINTS

if TYPE_CHECKING:
    import casadi as ca

EMA_KEYS = ("gamma", "gamma_dot", "tau_ago", "tau_ant")
# The paper's grid (Sec. 2.2): lever angles over the feasible interval x lever speeds.
GAMMA_POINTS = 35
GAMMA_DOT_POINTS = 49
GAMMA_DOT_MAX = 5.0 * math.pi / 3.0  # rad/s


class EMAError(FileFormatError):
    """A surface whose arrays do not follow the SPEC format."""


@dataclass(frozen=True, eq=False)
class EMASurface:
    """Maximal EMA torques [N m] on a (gamma [rad], gamma_dot [rad/s]) grid."""

    gamma: np.ndarray
    gamma_dot: np.ndarray
    tau_ago: np.ndarray
    tau_ant: np.ndarray
    config: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        for key in EMA_KEYS:
            try:
                value = np.array(getattr(self, key), dtype=float)
            except (TypeError, ValueError) as exc:
                raise EMAError(f"{key} must hold numbers ({exc})") from None
            object.__setattr__(self, key, value)
        _validate(self)

    # ---- files
    @staticmethod
    def from_arrays(data: dict[str, np.ndarray], prefix: str = "", what: str = "EMA surface") -> EMASurface:
        """Surface from a dict of arrays with SPEC keys (optionally prefixed, e.g. ``ema_``)."""
        missing = [prefix + k for k in EMA_KEYS if prefix + k not in data]
        if missing:
            raise EMAError(f"{what}: missing key(s) {', '.join(missing)}")
        meta = {}
        for k in ("config", "source"):
            v = data.get(prefix + k)
            meta[k] = str(v[()]) if v is not None and np.ndim(v) == 0 else ""
        try:
            return EMASurface(*(data[prefix + k] for k in EMA_KEYS), **meta)
        except EMAError as exc:
            raise EMAError(f"{what}: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise EMAError(f"{what}: {exc}") from None

    @staticmethod
    def load(path: str | Path) -> EMASurface:
        """Read a SPEC-format ``.npz`` (never unpickles)."""
        return EMASurface.from_arrays(load_npz(path, "EMA file"), what=f"EMA file {path}")

    def to_arrays(self, prefix: str = "") -> dict[str, np.ndarray]:
        """SPEC arrays, keys optionally prefixed."""
        out = {prefix + k: getattr(self, k) for k in EMA_KEYS}
        out[prefix + "config"] = np.array(self.config)
        out[prefix + "source"] = np.array(self.source)
        return out

    def save(self, path: str | Path) -> None:
        """Write as SPEC-format ``.npz``, atomically."""
        save_npz(path, self.to_arrays())

    def isometric(self) -> EMASurface:
        """The same surface without force-velocity dependence: tau(gamma, gd) := tau(gamma, 0)."""
        ago, ant = self.evaluate(self.gamma, np.zeros_like(self.gamma))
        m = self.gamma_dot.size
        return replace(self, tau_ago=np.repeat(ago[:, None], m, axis=1),
                       tau_ant=np.repeat(ant[:, None], m, axis=1),
                       source=f"isometric variant of: {self.source}")

    # ---- evaluation
    @cached_property
    def spline(self) -> ca.Function:
        """The cubic B-spline interpolant [gamma, gamma_dot] -> [tau_ago_max, tau_ant_max], unclamped."""
        import casadi as ca  # here, not at the top: module doc

        grid = [self.gamma.tolist(), self.gamma_dot.tolist()]
        # One interpolant with two outputs (one call node instead of two in the NLP); CasADi
        # wants the output index fastest, then the first grid index.
        values = np.stack([self.tau_ago, self.tau_ant]).ravel(order="F")
        return ca.interpolant("tau_max", "bspline", grid, values.tolist())

    @cached_property
    def casadi(self) -> ca.Function:
        """CasADi function (gamma, gamma_dot) -> (tau_ago_max, tau_ant_max), built once."""
        import casadi as ca

        g, gd = ca.SX.sym("gamma"), ca.SX.sym("gamma_dot")
        x = ca.vertcat(ca.fmin(ca.fmax(g, self.gamma[0]), self.gamma[-1]),
                       ca.fmin(ca.fmax(gd, self.gamma_dot[0]), self.gamma_dot[-1]))
        out = self.spline(x)
        return ca.Function("ema_tau_max", [g, gd], [out[0], out[1]],
                           ["gamma", "gamma_dot"], ["tau_ago_max", "tau_ant_max"])

    @cached_property
    def cells(self) -> EMACells:
        """The same spline as one bicubic polynomial per grid cell (``exuchair.ema.cells``)."""
        return EMACells.of_spline(self.spline, self.gamma, self.gamma_dot)

    def evaluate(self, gamma, gamma_dot) -> tuple[np.ndarray, np.ndarray]:
        """Maximal agonist and antagonist torques [N m] at arbitrary points (numpy)."""
        g, gd = np.broadcast_arrays(np.asarray(gamma, float), np.asarray(gamma_dot, float))
        shape = g.shape
        if g.size == 0:  # CasADi would read an empty input as 0
            return np.empty(shape), np.empty(shape)
        ago, ant = at_points(self.casadi, g.ravel(), gd.ravel())
        return ago.reshape(shape), ant.reshape(shape)

    def torque(self, a_ago, a_ant, gamma, gamma_dot):
        """Net EMA torque on the lever [N m], Eqs. 10-11 (numpy or CasADi inputs)."""
        import casadi as ca

        if any(isinstance(v, (ca.SX, ca.MX)) for v in (a_ago, a_ant, gamma, gamma_dot)):
            ago, ant = self.casadi(gamma, gamma_dot)
        else:
            ago, ant = self.evaluate(gamma, gamma_dot)
        return a_ago * ago + a_ant * ant  # Eq. 10 + Eq. 11

    @property
    def gamma_dot_range(self) -> tuple[float, float]:
        """Lever-speed domain [rad/s] of the surface."""
        return float(self.gamma_dot[0]), float(self.gamma_dot[-1])

    @property
    def gamma_range(self) -> tuple[float, float]:
        """Lever-angle domain [rad] of the surface."""
        return float(self.gamma[0]), float(self.gamma[-1])


def _validate(s: EMASurface) -> None:
    for key in ("gamma", "gamma_dot"):
        v = getattr(s, key)
        if v.ndim != 1 or not 4 <= v.size <= EMA_AXIS_POINTS:
            raise EMAError(f"{key} must be a 1-D grid of 4 .. {EMA_AXIS_POINTS} points, "
                           f"got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise EMAError(f"{key} contains NaN or inf")
        if not np.all(np.diff(v) > 0):
            raise EMAError(f"{key} must be strictly ascending")
    if np.abs(s.gamma).max() > math.pi:
        raise EMAError("gamma must be lever angles in [-pi, pi] rad")
    shape = (s.gamma.size, s.gamma_dot.size)
    for key, sign in (("tau_ago", 1.0), ("tau_ant", -1.0)):
        v = getattr(s, key)
        if v.shape != shape:
            raise EMAError(f"{key} must have shape {shape} (gamma x gamma_dot), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise EMAError(f"{key} contains NaN or inf")
        if np.any(sign * v < 0):
            raise EMAError(f"{key} must be {'>= 0' if sign > 0 else '<= 0'} everywhere")


def shipped_path(config: str, preset: str | None = None) -> Path:
    """Path of the OpenSim-derived surface shipped for a configuration (package data), built
    for the default parameters or, in ``data/<preset>/``, for a built-in parameter preset's."""
    return (DATA_DIR / preset if preset else DATA_DIR) / f"ema_{config}.npz"


def shipped_surface(config: str, preset: str | None = None) -> EMASurface:
    """The shipped surface of a configuration (for ``preset``'s geometry); EMAError if none is."""
    path = shipped_path(config, preset)
    if not path.is_file():
        under = f" for preset {preset!r}" if preset else ""
        raise EMAError(f"no shipped EMA surface for configuration {config!r}{under}; pass --ema FILE")
    return EMASurface.load(path)


def activation_rate(u, a, t_act: float, t_deact: float):
    """da/dt [1/s] of Eqs. 12-13 for excitation u and activation a (numpy or CasADi)."""
    return (u - a) * (u / t_act + (1.0 - u) / t_deact)
