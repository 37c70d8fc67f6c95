"""The self-contained result file of one optimal cycle (SPEC ``result.npz``).

States and controls are sampled on the collocation nodes of both phases; the node at t1 appears
twice, once as the last propulsion node (phase 1) and once as the first recovery node (phase 2).
Controls are piecewise linear between nodes (``u_at`` interpolates them so), which is how the
OCP transcribes them and how a replay must apply them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from exuchair.ema import EMASurface
from exuchair.fileio import FileFormatError, load_npz, save_npz
from exuchair.params import CONFIGURATIONS, ParameterError, Params, from_complete_dict, to_json
from exuchair.size_limits import OCP_NODES

SCHEMA_VERSION = 1
TRAJECTORY_KEYS = ("t", "phase", "gamma", "gamma_dot", "x", "x_dot", "a_ago", "a_ant", "u_ago", "u_ant")
SCALAR_KEYS = ("t1", "t2", "objective", "speed", "slope_deg", "gear", "iterations", "solve_time_s")
TEXT_KEYS = ("config", "status", "params_json")


class ResultError(FileFormatError):
    """A result file that is missing, truncated, corrupted or of another schema."""


@dataclass(frozen=True, eq=False)
class Result:
    """One optimal cycle: trajectories on the nodes, phase times [s], objective, solver stats."""

    t: np.ndarray
    phase: np.ndarray
    gamma: np.ndarray
    gamma_dot: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    a_ago: np.ndarray
    a_ant: np.ndarray
    u_ago: np.ndarray
    u_ant: np.ndarray
    t1: float
    t2: float
    objective: float
    speed: float
    slope_deg: float
    gear: float
    config: str
    status: str
    iterations: int
    solve_time_s: float
    params: Params
    ema: EMASurface
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def duty_cycle(self) -> float:
        """Propulsion share of the cycle, t1 / t2 [-]."""
        return self.t1 / self.t2

    @property
    def cadence(self) -> float:
        """Cycles per second, 1 / t2 [Hz]."""
        return 1.0 / self.t2

    def u_at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Excitations at times ``t`` [s] (piecewise linear per phase, as transcribed)."""
        t = np.asarray(t, float)
        out = []
        for u in (self.u_ago, self.u_ant):
            vals = np.empty_like(t)
            t_switch = self.t[self.phase == 1][-1]
            for ph in (1, 2):
                sel = self.phase == ph
                mask = (t <= t_switch) if ph == 1 else (t > t_switch)  # constant outside [t0, t2]
                vals[mask] = np.interp(t[mask], self.t[sel], u[sel])
            out.append(vals)
        return out[0], out[1]

    def arrays(self) -> dict[str, object]:
        """Every array of the SPEC ``result.npz``."""
        arrays: dict[str, object] = {k: getattr(self, k) for k in TRAJECTORY_KEYS + SCALAR_KEYS}
        arrays.update(config=self.config, status=self.status, params_json=to_json(self.params),
                      schema_version=SCHEMA_VERSION)
        arrays.update(self.ema.to_arrays("ema_"))
        arrays.update(self.extra)
        return arrays

    def save(self, path: str | Path) -> None:
        """Write the SPEC ``result.npz`` atomically."""
        save_npz(path, self.arrays())

    @staticmethod
    def load(path: str | Path) -> Result:
        """Read and validate a result file field by field; any defect raises ResultError with one
        line naming the key (README, "File formats")."""
        data = load_npz(path, "result file")
        where = f"result file {path}"
        _check_schema(data, where)
        _check_trajectories(data, where)
        _check_scalars(data, where)
        _check_text(data, where)
        try:
            params = from_complete_dict(json.loads(str(data["params_json"])))
        except (ValueError, ParameterError) as exc:
            raise ResultError(f"{where}: bad params_json ({exc})") from None
        if abs(params.transmission.gear - float(data["gear"])) > 1e-9 * float(data["gear"]):
            raise ResultError(f"{where}: gear {float(data['gear']):g} differs from params_json "
                              f"transmission.gear {params.transmission.gear:g}")
        try:
            ema = EMASurface.from_arrays(data, "ema_", what=where)
        except FileFormatError as exc:
            raise ResultError(str(exc)) from None
        scalars = {k: float(data[k]) for k in SCALAR_KEYS}
        iterations = int(scalars.pop("iterations"))
        known = set(TRAJECTORY_KEYS + SCALAR_KEYS + TEXT_KEYS) | {"schema_version"}
        extra = {k: v for k, v in data.items() if k not in known and not k.startswith("ema_")}
        _check_extra(extra, data, where)
        arrays = {k: np.asarray(data[k], int if k == "phase" else float) for k in TRAJECTORY_KEYS}
        return Result(**arrays, **scalars, iterations=iterations, config=str(data["config"]),
                      status=str(data["status"]), params=params, ema=ema, extra=extra)


# ---------------------------------------------------------------- validation of a loaded file

UNIT_INTERVAL_KEYS = ("a_ago", "a_ant", "u_ago", "u_ant")  # activations, excitations in [0, 1] (Eq. 15)
BOUND_TOL = 1e-6  # IPOPT may meet a bound within its tolerance
TIME_TOL = 1e-9  # s, phase ends against the time grid
MAX_SLOPE_DEG = 45.0
MAX_POINTS = 4 * OCP_NODES.hard_cap  # time grid points of a result (both phases, with kinks)


def _check_schema(data: dict, where: str) -> None:
    if "schema_version" not in data:
        raise ResultError(f"{where}: no schema_version (not an exuchair result)")
    version = data["schema_version"]
    if version.shape != () or not np.issubdtype(version.dtype, np.integer):
        raise ResultError(f"{where}: schema_version must be an integer, got {version!r}")
    if int(version) != SCHEMA_VERSION:
        raise ResultError(f"{where}: schema_version {int(version)}, this exuchair reads {SCHEMA_VERSION}")
    missing = [k for k in TRAJECTORY_KEYS + SCALAR_KEYS + TEXT_KEYS if k not in data]
    if missing:
        raise ResultError(f"{where}: missing key(s) {', '.join(missing)}")


def _check_trajectories(data: dict, where: str) -> None:
    """Shapes, finiteness, ranges of the node arrays; phases 1 then 2, time rising in each."""
    n = data["t"].size
    if not 4 <= n <= MAX_POINTS:
        raise ResultError(f"{where}: t has {n} points, expected 4 .. {MAX_POINTS}")
    for k in TRAJECTORY_KEYS:
        if data[k].shape != (n,):
            raise ResultError(f"{where}: {k} has shape {data[k].shape}, expected ({n},) like t")
        if not np.issubdtype(data[k].dtype, np.number) or not np.all(np.isfinite(data[k])):
            raise ResultError(f"{where}: {k} must hold finite numbers")
    for k in UNIT_INTERVAL_KEYS:
        v = data[k]
        if v.min() < -BOUND_TOL or v.max() > 1 + BOUND_TOL:
            raise ResultError(f"{where}: {k} must lie in [0, 1], got {v.min():g} .. {v.max():g}")
    if np.abs(data["gamma"]).max() > np.pi:
        raise ResultError(f"{where}: gamma must be an angle in [-pi, pi] rad")
    phase, t = data["phase"], data["t"]
    if set(phase.tolist()) != {1, 2} or np.any(np.diff(phase) < 0) or np.any(np.diff(t) < 0):
        raise ResultError(f"{where}: phase must run 1 then 2 and t must not decrease")
    for ph in (1, 2):
        tp = t[phase == ph]
        if tp.size < 2 or np.any(np.diff(tp) <= 0):
            raise ResultError(f"{where}: t must rise strictly within phase {ph} (at least 2 nodes)")
    if abs(t[0]) > TIME_TOL:
        raise ResultError(f"{where}: t must start at 0, got {t[0]:g} s")


def _check_scalars(data: dict, where: str) -> None:
    """Finite numbers in range; t1 and t2 where the time grid puts the phase ends."""
    for k in SCALAR_KEYS:  # the objective may be NaN (a case that did not converge)
        v = data[k]
        numeric = v.shape == () and np.issubdtype(v.dtype, np.number) and not np.issubdtype(v.dtype, np.bool_)
        if not numeric or not (k == "objective" or np.isfinite(v)):
            raise ResultError(f"{where}: {k} must be a finite number, got {v!r}")
    v = {k: float(data[k]) for k in SCALAR_KEYS}
    rules = (("t1", v["t1"] > 0, "must be > 0 s"), ("t2", v["t2"] > v["t1"], "must exceed t1"),
             ("gear", v["gear"] > 0, "must be > 0"), ("speed", v["speed"] > 0, "must be > 0 m/s"),
             ("slope_deg", abs(v["slope_deg"]) < MAX_SLOPE_DEG, f"must lie within +-{MAX_SLOPE_DEG:g} deg"),
             ("objective", math.isnan(v["objective"]) or v["objective"] >= 0, "must be >= 0"),
             ("iterations", v["iterations"] >= 0 and v["iterations"].is_integer(), "must be an integer >= 0"),
             ("solve_time_s", v["solve_time_s"] >= 0, "must be >= 0 s"))
    for key, ok, what in rules:
        if not ok:
            raise ResultError(f"{where}: {key} {what}, got {v[key]:g}")
    t, phase = data["t"], data["phase"]
    for key, at in (("t1", t[phase == 1][-1]), ("t2", t[-1])):
        if abs(v[key] - at) > TIME_TOL * max(1.0, v["t2"]):
            raise ResultError(f"{where}: {key} = {v[key]:g} s, but the time grid puts it at {at:g} s")


def _check_text(data: dict, where: str) -> None:
    """config a known configuration (paper Fig. 2), status and params_json one string each."""
    for k in TEXT_KEYS:
        if data[k].shape != () or data[k].dtype.kind != "U" or not str(data[k]).strip():
            raise ResultError(f"{where}: {k} must be a non-empty text")
    if str(data["config"]) not in CONFIGURATIONS:
        raise ResultError(f"{where}: config {str(data['config'])!r} is not a known configuration "
                          f"({', '.join(CONFIGURATIONS)})")
    if "\n" in str(data["status"]):
        raise ResultError(f"{where}: status must be one line")


def _check_extra(extra: dict, data: dict, where: str) -> None:
    """The optional keys written by ocp.solve and the study: nodes, scheme, study_key, ipopt_tol."""
    if "nodes" in extra:
        v = extra["nodes"]
        per_phase = int(np.sum(data["phase"] == 1))
        if v.shape != () or not np.issubdtype(v.dtype, np.integer) or int(v) != per_phase:
            raise ResultError(f"{where}: nodes must be the integer {per_phase} (nodes of phase 1), got {v!r}")
    for k in ("scheme", "study_key"):
        if k in extra and (extra[k].shape != () or extra[k].dtype.kind != "U"):
            raise ResultError(f"{where}: {k} must be a text")
    if "ipopt_tol" in extra:
        v = extra["ipopt_tol"]
        if v.shape != () or v.dtype.kind != "f" or not 0.0 < float(v) < 1.0:
            raise ResultError(f"{where}: ipopt_tol must be a number in (0, 1), got {v!r}")
