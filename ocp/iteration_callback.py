"""The IPOPT iteration callback: stops a solve on Ctrl-C (exuchair.interrupt) or when its iterates cycle.

CasADi calls it once per IPOPT iteration with the iterate x and the objective f (nothing else is
copied into Python); returning 1 makes IPOPT stop with User_Requested_Stop. After Ctrl-C,
``interrupt.deferred()`` raises KeyboardInterrupt; after a cycle the solve reports CYCLE_STATUS.

A cycle: CYCLE_REPEATS iterates in a row, each within CYCLE_TOL of one of the CYCLE_WINDOW before
it (f and every variable to within CYCLE_TOL, f relative where |f| > 1): the iteration has moved
by less than that in all those iterations. Measured: C3 at i_r 0.5, 1.0 m/s (default study) falls
into a period-3 cycle in its restoration phase after about 340 iterations (steps of 5e-7 that
return to within 2e-13 every third iteration, f within 1e-15) and stays in it to IPOPT's
3000-iteration limit (13 s of CPU); no solve of the three committed studies that ends otherwise
meets the rule. x is copied only while f repeats (copying it costs about 50 us an iteration).
"""

from __future__ import annotations

from collections import deque

import casadi as ca
import numpy as np

from exuchair import interrupt

CYCLE_STATUS = "Iterates_Cycle"  # NA status of a solve stopped because its iterates cycle
CYCLE_WINDOW = 10  # earlier iterates an iterate is compared with
CYCLE_REPEATS = 30  # repeating iterates in a row that make a cycle (10 periods of a 3-cycle)
CYCLE_TOL = 1e-10  # largest change of f (relative) and of any variable between an iterate and its repeat


class IterationWatch(ca.Callback):
    """Iteration callback of NLPs with ``n`` variables: 1 (stop) after Ctrl-C or on a cycle."""

    def __init__(self, n: int):
        ca.Callback.__init__(self)
        self.n = n
        self.recent_f: deque[float] = deque(maxlen=CYCLE_WINDOW)
        self.recent_x: deque[np.ndarray] = deque(maxlen=CYCLE_WINDOW)  # kept only while f repeats
        self.repeats = 0
        self.cycled = False
        self.construct("iteration_watch", {})

    def reset(self) -> None:
        """Forget the iterates of the previous solve (call before each solve)."""
        self.recent_f.clear()
        self.recent_x.clear()
        self.repeats, self.cycled = 0, False

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name in ("x", "f"):
            return ca.Sparsity.dense(self.n if name == "x" else 1, 1)
        return ca.Sparsity(0, 0)  # constraints and multipliers are not copied into Python

    def eval(self, arg):
        if interrupt.requested():
            return [1]
        f = float(arg[1])
        near = any(abs(f - r) <= CYCLE_TOL * max(1.0, abs(f)) for r in self.recent_f)
        self.recent_f.append(f)
        if not near:
            self.recent_x.clear()
            self.repeats = 0
            return [0]
        x = np.asarray(arg[0]).ravel()
        near = any(np.max(np.abs(x - r)) <= CYCLE_TOL for r in self.recent_x)
        self.repeats = self.repeats + 1 if near else 0
        self.recent_x.append(x)
        self.cycled = self.repeats >= CYCLE_REPEATS
        return [1 if self.cycled else 0]
