"""The two-phase OCP written as one NLP: state sizes, the decision vector and named constraints.

States and controls (SI units):

    propulsion, phase 1 (NX1 = 4): gamma [rad], gamma_dot [rad/s], a_ago, a_ant [-]
    recovery,   phase 2 (NX2 = 6): gamma, gamma_dot, x [m], x_dot [m/s], a_ago, a_ant
    controls,   both    (NU = 2):  u_ago, u_ant [-], piecewise linear between nodes

x is a recovery state only: while the clutch is engaged x = i_r R_w (gamma - gamma(0)), so every
cycle starts at x = 0 and Eq. 17 gives x at t1.

Decision vector w of N points per phase, blocks in this order, each matrix column by column
(node by node):

    X1 (NX1, N)   U1 (NU, N)   X2 (NX2, N)   U2 (NU, N)   T1   T2   gear
    Xm1 (NX1, N-1)   Xm2 (NX2, N-1)       midpoint states, Hermite-Simpson only

T1 = t1 and T2 = t2 - t1 are the phase durations [s]; the gear ratio i_r is a variable whose
bounds pin it or free it. NLP parameters p = [mean speed v m/s, slope phi rad].

Constraints g, blocks in this order (= 0, except ``lever_behind_wheel`` <= 0):

    defects_propulsion   collocation defects of phase 1 (Eqs. 4, 12-13)
    defects_recovery     collocation defects of phase 2 (Eqs. 5, 12-13)
    lever_behind_wheel   (N,)  i_r R_w gamma_dot - x_dot in recovery (Eq. 16)
    chair_travel_t1      x(t1) - i_r R_w (gamma(t1) - gamma(0)) (Eq. 17)
    chair_speed_t1       x_dot(t1) - i_r R_w gamma_dot(t1) (Eq. 18)
    lever_t1             gamma, gamma_dot continuous at t1 (Eqs. 19-20)
    activation_t1        a_ago, a_ant continuous at t1
    lever_periodic       gamma, gamma_dot at t2 equal their values at 0 (Eqs. 21-22)
    activation_periodic  a_ago, a_ant periodic
    engagement           x_dot(t2) - i_r R_w gamma_dot(0): the clutch engages without impact
    mean_speed           x(t2) - v t2 (Eq. 24)

Both are read and written by name (``Layout``, ``Constraints``); an unknown name raises.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ocp.collocation import defects, effort, midpoints

NX1, NX2, NU = 4, 6, 2
GEAR_FREE_BOUNDS = (0.5, 3.0)  # gear ratio i_r when it is optimized (``gear="free"``)
DEFECT_BLOCKS = ("defects_propulsion", "defects_recovery")


def _unknown(kind: str, name: str, known: Sequence[str]) -> ValueError:
    return ValueError(f"unknown {kind} {name!r}; known: {', '.join(known)}")


class Layout:
    """Named blocks of one flat decision vector: SX symbols, and numpy fill/extract by name."""

    def __init__(self) -> None:
        self.blocks: dict[str, tuple[int, tuple[int, int]]] = {}  # name -> (start, (rows, cols))
        self._symbols: dict[str, ca.SX] = {}
        self.size = 0

    def add(self, name: str, rows: int = 1, cols: int = 1) -> ca.SX:
        """Append a block of rows x cols variables; returns its SX matrix."""
        if name in self.blocks:
            raise ValueError(f"decision-vector block {name!r} added twice")
        sym = ca.SX.sym(name, rows, cols)
        self.blocks[name] = (self.size, (rows, cols))
        self._symbols[name] = sym
        self.size += rows * cols
        return sym

    def __contains__(self, name: str) -> bool:
        return name in self.blocks

    def _block(self, name: str) -> tuple[int, tuple[int, int]]:
        if name not in self.blocks:
            raise _unknown("decision-vector block", name, list(self.blocks))
        return self.blocks[name]

    def start(self, name: str) -> int:
        """Index of a block's first variable in w."""
        return self._block(name)[0]

    def symbol(self, name: str) -> ca.SX:
        """A block's SX matrix (rows, cols)."""
        self._block(name)
        return self._symbols[name]

    def vector(self) -> ca.SX:
        """The whole decision vector w (SX column)."""
        return ca.vertcat(*[ca.vec(s) for s in self._symbols.values()])

    def get(self, w: np.ndarray, name: str) -> np.ndarray:
        """Block ``name`` of a numeric w, as a (rows, cols) array."""
        start, (rows, cols) = self._block(name)
        if len(w) != self.size:
            raise ValueError(f"decision vector of length {len(w)}, expected {self.size}")
        return np.asarray(w[start:start + rows * cols]).reshape((rows, cols), order="F")

    def put(self, w: np.ndarray, name: str, value) -> None:
        """Write ``value`` (broadcast to the block's shape) into block ``name`` of w, in place."""
        start, (rows, cols) = self._block(name)
        block = np.broadcast_to(np.asarray(value, float), (rows, cols))
        w[start:start + rows * cols] = block.ravel(order="F")


class Constraints:
    """Named blocks of the constraint vector g with their bounds, rows in the order added."""

    def __init__(self) -> None:
        self.exprs: dict[str, ca.SX] = {}
        self._rows: dict[str, slice] = {}
        self._lower: list[np.ndarray] = []
        self.size = 0

    def eq(self, name: str, expr: ca.SX) -> None:
        """expr = 0."""
        self._add(name, expr, 0.0)

    def le(self, name: str, expr: ca.SX) -> None:
        """expr <= 0."""
        self._add(name, expr, -np.inf)

    def _add(self, name: str, expr: ca.SX, lower: float) -> None:
        if name in self.exprs:
            raise ValueError(f"constraint block {name!r} added twice")
        e = ca.vec(expr)
        self.exprs[name] = e
        self._rows[name] = slice(self.size, self.size + e.numel())
        self._lower.append(np.full(e.numel(), lower))
        self.size += e.numel()

    def rows(self, name: str) -> slice:
        """The rows of block ``name`` in g."""
        if name not in self._rows:
            raise _unknown("constraint block", name, list(self._rows))
        return self._rows[name]

    def get(self, g: np.ndarray, name: str) -> np.ndarray:
        """Block ``name`` of a numeric g (or of its multipliers)."""
        if len(g) != self.size:
            raise ValueError(f"constraint vector of length {len(g)}, expected {self.size}")
        return np.asarray(g[self.rows(name)])

    def vector(self, replace: dict[str, ca.SX] | None = None) -> ca.SX:
        """g as one SX column; blocks named in ``replace`` take the given expressions instead."""
        replace = replace or {}
        for name, e in replace.items():
            if e.numel() != self.rows(name).stop - self.rows(name).start:
                raise ValueError(f"replacement for constraint block {name!r} has the wrong size")
        return ca.vertcat(*[ca.vec(replace.get(name, e)) for name, e in self.exprs.items()])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of g (equalities 0 / 0, inequalities -inf / 0)."""
        lower = np.concatenate(self._lower)
        return lower, np.zeros(self.size)


@dataclass(frozen=True)
class Limits:
    """Simple bounds of a configuration: lever angle [rad] (Eq. 23 within the EMA grid), lever
    speed [rad/s] (the EMA grid), the propulsion duration T1 [s] (``phase``) and the recovery
    duration T2 [s] (``recovery``; None: the same as ``phase``)."""

    gamma: tuple[float, float]
    gamma_dot: tuple[float, float]
    phase: tuple[float, float]
    recovery: tuple[float, float] | None = None

    def duration(self, name: str) -> tuple[float, float]:
        """Bounds [s] of the duration block ``T1`` or ``T2``."""
        return self.phase if name == "T1" or self.recovery is None else self.recovery


PhaseDynamics = Callable[..., ca.SX]  # f(x, u, gear, phi) -> xdot, a CasADi Function or a stand-in


class Transcription:
    """The NLP of the two-phase OCP on ``nodes`` points per phase (layout and order: module doc).

    ``phases``: makes the phase dynamics (f1, f2), xdot = f(x, u, gear, phi) of propulsion and
    recovery, called on first use; ``wheel_radius``: R_w [m], which with the gear couples the
    lever to the chair (Eq. 1).
    """

    def __init__(self, phases: Callable[[], tuple[ca.Function, ca.Function]], nodes: int, scheme: str,
                 wheel_radius: float):
        self._make_phases, self.nodes, self.scheme = phases, nodes, scheme
        self.wheel_radius = wheel_radius
        n = nodes
        L = self.layout = Layout()
        for name, rows in (("X1", NX1), ("U1", NU), ("X2", NX2), ("U2", NU)):
            L.add(name, rows, n)
        for name in ("T1", "T2", "gear"):
            L.add(name)
        if midpoints(scheme):
            L.add("Xm1", NX1, n - 1)
            L.add("Xm2", NX2, n - 1)
        self.p = ca.SX.sym("P", 2)  # [mean speed v, slope phi]

    # The symbolic NLP is built on first use: a cached build (ocp.nlp_cache) never needs it.
    @cached_property
    def _phases(self) -> tuple[ca.Function, ca.Function]:
        return self._make_phases()

    @property
    def f1(self) -> ca.Function:
        """Propulsion dynamics."""
        return self._phases[0]

    @property
    def f2(self) -> ca.Function:
        """Recovery dynamics."""
        return self._phases[1]

    @cached_property
    def constraints(self) -> Constraints:
        """The constraint blocks (module doc)."""
        return self._constraints()

    @cached_property
    def _g_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.constraints.bounds()

    @property
    def lbg(self) -> np.ndarray:
        """Lower bounds of g."""
        return self._g_bounds[0]

    @property
    def ubg(self) -> np.ndarray:
        """Upper bounds of g."""
        return self._g_bounds[1]

    @cached_property
    def nlp(self) -> dict[str, ca.SX]:
        """The NLP as CasADi's dict: x, p, f (Eq. 14), g."""
        L = self.layout
        U1, U2, T1, T2 = (L.symbol(k) for k in ("U1", "U2", "T1", "T2"))
        J = (effort(U1, T1) + effort(U2, T2)) / ((T1 + T2) * self.p[0])  # Eq. 14
        return {"x": L.vector(), "p": self.p, "f": J, "g": self.constraints.vector()}

    def _midpoint_states(self) -> tuple[ca.SX | None, ca.SX | None]:
        if "Xm1" not in self.layout:
            return None, None
        return self.layout.symbol("Xm1"), self.layout.symbol("Xm2")

    def phase_defects(self, f1: PhaseDynamics, f2: PhaseDynamics) -> dict[str, ca.SX]:
        """The two defect blocks with the dynamics evaluated by ``f1``, ``f2``."""
        L = self.layout
        X1, U1, X2, U2, T1, T2, gear = (L.symbol(k) for k in ("X1", "U1", "X2", "U2", "T1", "T2", "gear"))
        Xm1, Xm2 = self._midpoint_states()
        args = [gear, self.p[1]]
        return {DEFECT_BLOCKS[0]: defects(f1, X1, U1, T1, args, self.scheme, Xm1),  # Eqs. 4, 12-13
                DEFECT_BLOCKS[1]: defects(f2, X2, U2, T2, args, self.scheme, Xm2)}  # Eqs. 5, 12-13

    def _constraints(self) -> Constraints:
        """Every constraint block, in the order of the module docstring."""
        L = self.layout
        X1, X2, T1, T2, gear = (L.symbol(k) for k in ("X1", "X2", "T1", "T2", "gear"))
        ir_rw = gear * self.wheel_radius  # x_dot = i_r R_w gamma_dot while coupled (Eq. 1)
        c = Constraints()
        for name, expr in self.phase_defects(self.f1, self.f2).items():
            c.eq(name, expr)
        c.le("lever_behind_wheel", ir_rw * X2[1, :] - X2[3, :])  # Eq. 16 (as i_r R_w gamma_dot <= x_dot)
        c.eq("chair_travel_t1", X2[2, 0] - (X1[0, -1] - X1[0, 0]) * ir_rw)  # Eq. 17
        c.eq("chair_speed_t1", X2[3, 0] - X1[1, -1] * ir_rw)  # Eq. 18
        c.eq("lever_t1", X2[0:2, 0] - X1[0:2, -1])  # Eqs. 19-20
        c.eq("activation_t1", X2[4:6, 0] - X1[2:4, -1])
        c.eq("lever_periodic", X2[0:2, -1] - X1[0:2, 0])  # Eqs. 21-22
        c.eq("activation_periodic", X2[4:6, -1] - X1[2:4, 0])
        c.eq("engagement", X2[3, -1] - X1[1, 0] * ir_rw)  # impact-free: chair speed periodic
        c.eq("mean_speed", X2[2, -1] - self.p[0] * (T1 + T2))  # Eq. 24
        return c

    def g_with(self, f1: PhaseDynamics, f2: PhaseDynamics) -> ca.SX:
        """g with the dynamics evaluated by ``f1``, ``f2`` (e.g. placeholders): same rows, same order."""
        return self.constraints.vector(self.phase_defects(f1, f2))

    def bounds(self, limits: Limits, gear: float | str) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds for a pinned gear ratio or ``"free"`` (Eqs. 15, 23, phase durations)."""
        L, n = self.layout, self.nodes
        lo, hi = np.full(L.size, -np.inf), np.full(L.size, np.inf)
        glo, ghi = limits.gamma
        gdlo, gdhi = limits.gamma_dot
        lo1 = np.array([glo, 0.0, 0.0, 0.0])  # gamma_dot > 0 in propulsion
        hi1 = np.array([ghi, gdhi, 1.0, 1.0])
        lo2 = np.array([glo, gdlo, -np.inf, 0.0, 0.0, 0.0])  # x_dot >= 0: rolling resistance opposes
        hi2 = np.array([ghi, gdhi, np.inf, np.inf, 1.0, 1.0])  # forward travel only
        blocks = [("X1", lo1, hi1, n), ("X2", lo2, hi2, n)]
        if "Xm1" in L:
            blocks += [("Xm1", lo1, hi1, n - 1), ("Xm2", lo2, hi2, n - 1)]
        for name, bl, bh, cols in blocks:
            L.put(lo, name, np.repeat(bl[:, None], cols, 1))
            L.put(hi, name, np.repeat(bh[:, None], cols, 1))
        for name in ("U1", "U2"):  # Eq. 15
            L.put(lo, name, 0.0)
            L.put(hi, name, 1.0)
        for name in ("T1", "T2"):
            L.put(lo, name, limits.duration(name)[0])
            L.put(hi, name, limits.duration(name)[1])
        gl, gh = GEAR_FREE_BOUNDS if gear == "free" else (float(gear), float(gear))
        L.put(lo, "gear", gl)
        L.put(hi, "gear", gh)
        return lo, hi
