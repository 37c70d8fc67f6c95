"""The self-contained result file of one optimal cycle (SPEC ``result.npz``).

States and controls are sampled on the collocation nodes of both phases; the node at t1 appears
twice, once as the last propulsion node (phase 1) and once as the first recovery node (phase 2).
Controls are piecewise linear between nodes (``u_at`` interpolates them so), which is how the
OCP transcribes them and how a replay must apply them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from exuchair.ema import EMASurface
from exuchair.fileio import FileFormatError, load_npz, save_npz
from exuchair.params import ParameterError, Params, from_dict, to_json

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

    def save(self, path: str | Path) -> None:
        """Write the SPEC ``result.npz`` atomically."""
        arrays: dict[str, object] = {k: getattr(self, k) for k in TRAJECTORY_KEYS + SCALAR_KEYS}
        arrays.update(config=self.config, status=self.status, params_json=to_json(self.params),
                      schema_version=SCHEMA_VERSION)
        arrays.update(self.ema.to_arrays("ema_"))
        arrays.update(self.extra)
        save_npz(path, arrays)

    @staticmethod
    def load(path: str | Path) -> Result:
        """Read and validate a result file; any defect raises ResultError with one line."""
        data = load_npz(path, "result file")
        where = f"result file {path}"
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
        n = data["t"].size
        for k in TRAJECTORY_KEYS:
            if data[k].shape != (n,):
                raise ResultError(f"{where}: {k} has shape {data[k].shape}, expected ({n},) like t")
            if not np.issubdtype(data[k].dtype, np.number) or not np.all(np.isfinite(data[k])):
                raise ResultError(f"{where}: {k} must hold finite numbers")
        phase = data["phase"]
        if set(np.unique(phase)) != {1, 2} or np.any(np.diff(phase) < 0) or np.any(np.diff(data["t"]) < 0):
            raise ResultError(f"{where}: phase must run 1 then 2 and t must not decrease")
        for k in SCALAR_KEYS:  # the objective may be NaN (a case that did not converge)
            v = data[k]
            numeric = v.shape == () and np.issubdtype(v.dtype, np.number)
            if not numeric or not (k == "objective" or np.isfinite(v)):
                raise ResultError(f"{where}: {k} must be a finite number, got {v!r}")
        try:
            params = from_dict(json.loads(str(data["params_json"])))
        except (ValueError, ParameterError) as exc:
            raise ResultError(f"{where}: bad params_json ({exc})") from None
        try:
            ema = EMASurface.from_arrays(data, "ema_", what=where)
        except FileFormatError as exc:
            raise ResultError(str(exc)) from None
        scalars = {k: float(data[k]) for k in SCALAR_KEYS}
        iterations = int(scalars.pop("iterations"))
        known = set(TRAJECTORY_KEYS + SCALAR_KEYS + TEXT_KEYS) | {"schema_version"}
        extra = {k: v for k, v in data.items() if k not in known and not k.startswith("ema_")}
        arrays = {k: np.asarray(data[k], int if k == "phase" else float) for k in TRAJECTORY_KEYS}
        return Result(**arrays, **scalars, iterations=iterations, config=str(data["config"]),
                      status=str(data["status"]), params=params, ema=ema, extra=extra)
