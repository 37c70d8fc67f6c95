"""The study grid: configurations (parameters + EMA surface + mesh), gear ratios, conditions.

``spec_grid`` is the SPEC grid (7 x 8 x 4 = 224 cases); ``load_grid`` reads a TOML grid file
and validates it completely before any solve. Everything here is plain, picklable data: the
worker processes rebuild their OCPs from a ``ConfigSpec``.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exuchair.cli import UsageError
from exuchair.ema import EMASurface, shipped_surface
from exuchair.fileio import FileFormatError
from exuchair.params import (
    CONFIGURATIONS,
    MIN_NODES,
    ParameterError,
    Params,
    configuration,
    from_dict,
    ocp_json,
    preset_params,
    to_json,
)
from exuchair.presets import PRESETS
from exuchair.size_limits import OCP_NODES, check
from ocp.continuation import SCALED_START_RATIO, SLOPE_PATHS
from ocp.problem import POLISH_TOL, STEP_MUMPS, WARM_START, lever_range, lever_speed_range
from ocp.study.paper import PAPER_GEARS, PAPER_LEVEL_SPEEDS, PAPER_SLOPES

GRID_KEYS = {"configurations", "gears", "speeds", "slopes", "params", "ema", "nodes", "isometric", "preset"}


@dataclass(frozen=True, eq=False)
class ConfigSpec:
    """Everything a worker needs to build one configuration's OCP (plain, picklable data)."""

    name: str
    params_json: str
    ema_arrays: dict[str, np.ndarray]
    nodes: int | None
    key: str  # fingerprint of params + surface + mesh (+ iteration cap): stored in every case file
    max_iter: int | None = None  # IPOPT iteration cap per solve (None: the OCP's default, 3000)

    def params(self) -> Params:
        """The parameter set."""
        return from_dict(json.loads(self.params_json))

    def surface(self) -> EMASurface:
        """A fresh EMA surface (never carries a cached CasADi function, so it pickles)."""
        return EMASurface.from_arrays(self.ema_arrays)


@dataclass(frozen=True)
class Condition:
    """One locomotion condition: mean speed [m/s] and slope [deg, > 0 uphill]."""

    speed: float
    slope_deg: float

    @property
    def label(self) -> str:
        return f"v = {self.speed:g} m/s, slope {self.slope_deg:g} deg"

    @property
    def tag(self) -> str:
        return f"v{self.speed:g}_slope{self.slope_deg:g}"


@dataclass(frozen=True)
class Case:
    """One cell of the study tables."""

    config: str
    gear: float
    cond: Condition

    @property
    def name(self) -> str:
        return f"gear{self.gear:.3f}_v{self.cond.speed:.3f}_slope{self.cond.slope_deg:.2f}"

    def path(self, out: Path, failed: bool = False) -> Path:
        return out / "cases" / self.config / (self.name + (".failed.json" if failed else ".npz"))


@dataclass
class Grid:
    """A validated study grid."""

    specs: dict[str, ConfigSpec]
    gears: tuple[float, ...]
    conditions: tuple[Condition, ...]
    isometric: bool = False
    slope_path: str = "paper"  # ocp.continuation.SLOPE_PATHS: how a slope case is reached

    def cases(self) -> list[Case]:
        return [Case(c, g, cond) for c in self.specs for g in self.gears for cond in self.conditions]


def _surface_key(params_json: str, ema: EMASurface, nodes: int | None, max_iter: int | None = None,
                 slope_path: str = "paper") -> str:
    h = hashlib.sha256(params_json.encode())
    for k in ("gamma", "gamma_dot", "tau_ago", "tau_ant"):
        h.update(np.ascontiguousarray(getattr(ema, k), dtype="<f8").tobytes())
    h.update(f"nodes={nodes}|scheme=hermite-simpson|polish_tol={POLISH_TOL:g}".encode())
    h.update(f"|warm={json.dumps(WARM_START, sort_keys=True)}".encode())  # another path: never mixed
    h.update(f"|scaled_start={SCALED_START_RATIO:g}".encode())
    h.update(f"|step_mumps={json.dumps(STEP_MUMPS, sort_keys=True)}".encode())
    if max_iter is not None:  # a capped study may fail where the default converges: never mixed
        h.update(f"|max_iter={max_iter}".encode())
    if slope_path != "paper":  # another path may reach another local optimum: never mixed
        h.update(f"|slope_path={slope_path}".encode())
    return h.hexdigest()[:20]


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UsageError(f"grid: {what} must be a finite number, got {value!r}")
    return float(value)


def make_spec(name: str, overrides: dict | None, ema_file: str | Path | None, nodes: int | None,
              isometric: bool, max_iter: int | None = None, preset: str | None = None,
              slope_path: str = "paper") -> ConfigSpec:
    """Validated configuration: parameters (a built-in preset's, if named, else the defaults'),
    EMA surface (the preset's shipped one), and the lever range they leave (Eq. 23)."""
    # an unknown name raises ParameterError, reported as one line
    p = preset_params(preset, name) if preset else configuration(name)
    if overrides:
        try:
            p = from_dict(overrides, base=p)
        except ParameterError as exc:
            raise UsageError(f"grid: {name}: {exc}") from None
    try:
        ema = EMASurface.load(ema_file) if ema_file else shipped_surface(name, preset)
    except FileFormatError as exc:
        raise UsageError(f"grid: {name}: {exc}") from None
    if isometric:
        ema = EMASurface.from_arrays(ema.isometric().to_arrays())  # drop the cached CasADi function
    try:
        lever_range(p, ema)  # Eq. 23: the checks the OCP build makes, before any solve
        lever_speed_range(p, ema)
    except ValueError as exc:  # KinematicsError included
        raise UsageError(f"grid: {name}: {exc}") from None
    key = _surface_key(ocp_json(p), ema, nodes, max_iter, slope_path)  # the pitch values change no case
    return ConfigSpec(name, to_json(p), ema.to_arrays(), nodes, key, max_iter)


def spec_grid(isometric: bool = False, configs: Sequence[str] | None = None,
              max_iter: int | None = None, preset: str | None = None, slope_path: str = "paper") -> Grid:
    """The SPEC grid, the paper's (Sec. 2.4): 7 configurations x 8 gears x 4 conditions = 224 cases,
    with a built-in parameter preset (and its shipped EMA surfaces) when ``preset`` names one."""
    _check_slope_path(slope_path)
    names = list(configs or CONFIGURATIONS)
    conds = tuple(Condition(v, 0.0) for v in PAPER_LEVEL_SPEEDS)
    conds += tuple(Condition(v, s) for v, s in PAPER_SLOPES)
    specs = {n: make_spec(n, None, None, None, isometric, max_iter, preset, slope_path) for n in names}
    return Grid(specs, PAPER_GEARS, conds, isometric, slope_path)


def _check_slope_path(slope_path: str) -> None:
    if slope_path not in SLOPE_PATHS:
        raise UsageError(f"slope path must be one of {', '.join(SLOPE_PATHS)}, got {slope_path!r}")


def _read(path: Path) -> dict:
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise UsageError(f"cannot read grid file {path}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"grid file {path}: not valid TOML ({exc})") from None
    unknown = set(data) - GRID_KEYS
    if unknown:
        raise UsageError(f"grid file {path}: unknown key(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(sorted(GRID_KEYS))}")
    return data


def _names_and_gears(data: dict) -> tuple[list[str], list[float]]:
    names = data.get("configurations", list(CONFIGURATIONS))
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise UsageError("grid: configurations must be a non-empty list of names")
    if len(set(names)) != len(names):
        raise UsageError("grid: configurations listed twice")
    gears = data.get("gears", list(PAPER_GEARS))
    if not isinstance(gears, list) or not gears:
        raise UsageError("grid: gears must be a non-empty list")
    gears = [_number(g, "gear") for g in gears]
    if any(g <= 0 for g in gears):
        raise UsageError(f"grid: gear ratios must be > 0, got {min(gears):g}")
    return names, gears


def _conditions(data: dict) -> list[Condition]:
    speeds = data.get("speeds", list(PAPER_LEVEL_SPEEDS) if "slopes" not in data else [])
    if not isinstance(speeds, list):
        raise UsageError("grid: speeds must be a list of mean speeds [m/s]")
    conds = []
    for v in speeds:
        v = _number(v, "speed")
        if v <= 0:
            raise UsageError(f"grid: speeds must be > 0 m/s, got {v:g}")
        conds.append(Condition(v, 0.0))
    default_slopes = [{"speed": v, "slope": s} for v, s in PAPER_SLOPES] if "speeds" not in data else []
    slopes = data.get("slopes", default_slopes)
    if not isinstance(slopes, list):
        raise UsageError("grid: slopes must be a list of tables {speed = m/s, slope = deg}")
    for s in slopes:
        if not isinstance(s, dict) or set(s) != {"speed", "slope"}:
            raise UsageError(f"grid: each slope needs exactly the keys speed and slope, got {s!r}")
        v, phi = _number(s["speed"], "slope speed"), _number(s["slope"], "slope")
        if v <= 0:
            raise UsageError(f"grid: speeds must be > 0 m/s, got {v:g}")
        if not 0 < phi < 45:
            raise UsageError(f"grid: slope must lie in (0, 45) deg, got {phi:g} (level ground: use speeds)")
        conds.append(Condition(v, phi))
    if not conds:
        raise UsageError("grid: no conditions (give speeds and/or slopes)")
    if len(set(conds)) != len(conds):
        raise UsageError("grid: a condition is listed twice")
    return conds


def _preset(data: dict, preset: str | None) -> str | None:
    """The grid's built-in parameter preset (file key ``preset`` or the command line's)."""
    named = data.get("preset", preset)
    if named is not None and (not isinstance(named, str) or named not in PRESETS):
        raise UsageError(f"grid: preset must be one of {', '.join(PRESETS)}, got {named!r}")
    if preset is not None and named != preset:
        raise UsageError(f"grid: the file names preset {named!r}, the command line {preset!r}")
    return named


def _model_options(data: dict, names: list[str]) -> tuple[int | None, dict, dict[str, str], bool]:
    """nodes, parameter overrides, EMA files per configuration, isometric flag."""
    nodes = data.get("nodes")
    if nodes is not None and (isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < MIN_NODES):
        raise UsageError(f"grid: nodes must be an integer >= {MIN_NODES}, got {nodes!r}")
    if nodes is not None:
        check(OCP_NODES, nodes, "grid: nodes =")  # bounded by this machine's memory
    overrides = data.get("params", {})
    if not isinstance(overrides, dict):
        raise UsageError("grid: params must be a table of parameter overrides")
    ema_files = data.get("ema", {})
    if not isinstance(ema_files, dict) or not all(isinstance(v, str) for v in ema_files.values()):
        raise UsageError("grid: ema must be a table configuration = \"file.npz\"")
    for n in ema_files:
        if n not in names:
            raise UsageError(f"grid: ema given for {n!r}, which is not among the configurations")
    iso = data.get("isometric", False)
    if not isinstance(iso, bool):
        raise UsageError("grid: isometric must be true or false")
    return nodes, overrides, ema_files, iso


def load_grid(path: str | Path, isometric: bool = False, max_iter: int | None = None,
              preset: str | None = None, slope_path: str = "paper") -> Grid:
    """Read and validate a TOML grid file completely (before any solve). Keys:

    configurations = ["A0", "B2"]            # names of paper Fig. 2
    gears  = [0.5, 1.0]                      # gear ratios i_r (Eq. 1), > 0
    speeds = [0.5, 1.0]                      # level-ground mean speeds [m/s], > 0
    slopes = [{speed = 0.5, slope = 4.0}]    # uphill conditions [m/s, deg]
    nodes  = 51                              # collocation points per phase (optional)
    isometric = false                        # EMA surfaces without force-velocity dependence
    preset = "paper"                         # built-in parameter preset (exuchair.presets) and
                                             # its shipped EMA surfaces (optional)
    [params]                                 # overrides for every configuration (params-file keys)
    user = {mass = 80.0}
    [ema]                                    # configuration -> EMA file; others: shipped surface
    B2 = "my_b2.npz"                         # relative to the grid file
    """
    _check_slope_path(slope_path)
    path = Path(path)
    data = _read(path)
    names, gears = _names_and_gears(data)
    conds = _conditions(data)
    nodes, overrides, ema_files, iso = _model_options(data, names)
    iso = iso or isometric
    named = _preset(data, preset)
    specs = {}
    for n in names:
        f = ema_files.get(n)
        specs[n] = make_spec(n, overrides, (path.parent / f) if f else None, nodes, iso, max_iter, named,
                             slope_path)
    return Grid(specs, tuple(gears), tuple(conds), iso, slope_path)
