"""The two-phase predictive-simulation OCP of lever propulsion (paper Eqs. 14-24).

Phase 1, propulsion (lever coupled to the wheel), and phase 2, recovery (lever free): their
dynamics (Eqs. 4-5 with the EMA torques, Eqs. 10-11, and activation dynamics, Eqs. 12-13) are
built here; ``ocp.transcription`` turns them into the NLP (states, decision vector, constraint
blocks). Phase durations T1 = t1 and T2 = t2 - t1 are free.

The NLP is built once per configuration (parameters + EMA surface + mesh); mean speed and slope
are NLP parameters and the gear ratio a decision variable whose bounds either pin it
(``gear=1.75``) or free it (``gear="free"``), so one build serves every case of a
configuration and each solve can warm-start from the previous one.

Choices beyond the paper (README, "OCP"):
- x_dot(t2) = i_r R_w gamma_dot(0): the clutch engages without impact when the lever catches up
  with the wheel, which makes the chair speed periodic too (the paper lists only Eqs. 21-22).
- Eq. 16 is applied as i_r R_w gamma_dot <= x_dot (the printed form is dimensionally wrong).
- x_dot >= 0 in recovery: rolling resistance is modelled as a constant force opposing forward
  travel, valid only while the chair rolls forward.
- |gamma_dot| stays inside the EMA surface's speed grid, and gamma inside the widest interval in
  which the chain closes within the joint limits (Eq. 23), intersected with the surface's grid.
  Optional bounds of the parameter set (Bounds: lever inset, lever-speed bound, per-phase
  durations; all off by default) narrow these, as the published computation did.
- A reported case is polished (``LeverOCP.polish``): its converged continuation step solved again
  to IPOPT tol 1e-11, since at the steps' 1e-6 the objective still depends on the path (up to
  1e-3 relative) and no longer does once polished (1.5e-7, measured).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from exuchair import interrupt
from exuchair.dynamics import Mechanics, dynamics, parametric_dynamics
from exuchair.ema import EMASurface, activation_rate
from exuchair.ema.cells import CELL_SIZE, EMACells
from exuchair.kinematics import fourbar
from exuchair.params import MIN_NODES, Params
from ocp.buffered_call import BufferedCall
from ocp.collocation import SCHEMES
from ocp.derivatives import PointDynamics
from ocp.guess import initial_guess
from ocp.iteration_callback import CYCLE_STATUS, IterationWatch
from ocp.nlp_cache import BuiltNLP, cached_nlp
from ocp.transcription import NU, NX1, NX2, Limits, Transcription

TOL = 1e-6  # IPOPT tol and constr_viol_tol of every continuation step
# IPOPT tol of the polish of a reported case (LeverOCP.polish). Measured on the 203 converged cases
# of the study, each reached by two paths (MUMPS's default ordering and METIS): at TOL the paths'
# J differ by up to 9.6e-4 (median 1.3e-5); polished to 1e-10 by up to 2.9e-6, to 1e-11 by up to
# 1.5e-7 (t1, t2 by 3.4e-7), in a median of 6 and at most 11 iterations.
POLISH_TOL = 1e-11
CONVERGED = "Solve_Succeeded"  # IPOPT's status of a solve that met its tol
# IPOPT options of a warm-started step and of the polish (LeverOCP.solver). The start sits 1e-9
# inside its bounds with mu_init 1e-6: with the adaptive barrier update a 0.1 m/s step takes a
# median of 5 iterations, against 8 with the monotone one (benchmarks/ocp_benchmark.py). The
# affine (Mehrotra-type) corrector, also taken where the step meets negative curvature, cut the
# study's IPOPT iterations 20046 -> 16870 and its CPU time 144 -> 118 s (AMD EPYC, medians of 3)
# with the same NA cases and cells (three flat cells of the isometric and paper-preset studies
# moved to other local optima; README, "Performance"). For cold starts it costs iterations, so
# they keep IPOPT's default. IPOPT's heuristics for a problem expected infeasible (the restoration
# phase entered sooner and left later, until the constraint violation falls below 1e-3) shortened
# the chains that end infeasible: with ocp.continuation's time-scaled starts the study took 15948
# instead of 17401 iterations, its failing chains 1906 instead of 2689, with the same NA cases and
# cells (README, "Performance"). In the restoration phase the monotone barrier update: the
# adaptive one chose a barrier parameter near 2.5e-8 right after entering it (from 4.5e-2) and
# then crept with steps near 1e-6 for about 50 iterations (B2 i_r 0.5 at 1.0 m/s: 171 -> 86
# iterations to IPOPT's infeasibility verdict). The three studies' iterations 15614 -> 15177,
# 18378 -> 15352 (isometric: B1 i_r 0.5 no longer runs into the 3000-iteration cap) and 12637 ->
# 12653, with the same NA cases and every converged cell within 8.1e-8.
WARM_START = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
              "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9,
              "ipopt.warm_start_slack_bound_push": 1e-9,
              "ipopt.corrector_type": "affine", "ipopt.skip_corr_if_neg_curv": "no",
              "ipopt.expect_infeasible_problem": "yes", "ipopt.resto.mu_strategy": "monotone"}

# MUMPS options of the continuation steps (cold and warm solves), not of the polish: the
# approximate minimum degree ordering and no scaling of the KKT matrix. Measured on the as-built
# study (AMD EPYC): IPOPT iterations 15948 -> 15789, the same NA cases and every cell within
# 6.5e-8; a few percent less time at most (median of 5 runs in turn with the tree before 77.5 ->
# 70.7 s; in one process 2-3 % less CPU per iteration; README, "Performance"). The polish keeps
# MUMPS's defaults: without its scaling 9 of the 203 polishes stop short of POLISH_TOL, with the
# AMD ordering 3.
STEP_MUMPS = {"ipopt.mumps_pivot_order": 0, "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0}


@dataclass
class Solution:
    """Raw NLP solution of one solve, with everything needed to warm-start the next."""

    X1: np.ndarray  # (4, N) propulsion states
    U1: np.ndarray  # (2, N)
    X2: np.ndarray  # (6, N) recovery states
    U2: np.ndarray
    T1: float
    T2: float
    gear: float
    objective: float
    speed: float
    slope_deg: float
    success: bool
    status: str
    iterations: int
    solve_time_s: float
    w: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    tol: float = TOL  # IPOPT tolerance the solution met: TOL, or POLISH_TOL once polished


def lever_range(params: Params, ema: EMASurface) -> tuple[float, float]:
    """Lever-angle bounds [rad] of the OCP: the feasible interval of Eq. 23 within the surface's
    grid, the grid narrowed by ``bounds.lever_inset_deg`` at each end.

    Raises ValueError when the surface does not cover the feasible range.
    """
    lo, hi = fourbar(params).feasible_interval()  # Eq. 23
    glo, ghi = ema.gamma_range
    inset = math.radians(params.bounds.lever_inset_deg)
    lo, hi = max(lo, glo + inset), min(hi, ghi - inset)
    if hi - lo < 1e-3:
        raise ValueError("the EMA surface grid does not cover the feasible lever range of this configuration")
    return lo, hi


def lever_speed_range(params: Params, ema: EMASurface) -> tuple[float, float]:
    """Lever-speed bounds [rad/s] of the OCP: the surface's speed grid, within
    +-``bounds.lever_speed_max_deg`` when that is set."""
    lo, hi = ema.gamma_dot_range
    bound = params.bounds.lever_speed_max_deg
    if bound is not None:
        lo, hi = max(lo, -math.radians(bound)), min(hi, math.radians(bound))
    if hi <= 0.0:
        raise ValueError("the lever-speed bounds leave no forward speed (propulsion needs gamma_dot > 0)")
    return lo, hi


class LeverOCP:
    """The two-phase OCP of one configuration, built once, solved many times."""

    def __init__(self, params: Params, ema: EMASurface, nodes: int | None = None,
                 scheme: str = "hermite-simpson", ipopt_options: dict | None = None):
        if scheme not in SCHEMES:
            raise ValueError(f"unknown collocation scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
        t0 = time.perf_counter()
        self.params, self.ema, self.scheme = params, ema, scheme
        self.nodes = n = int(nodes or params.bounds.nodes)
        if n < MIN_NODES:
            raise ValueError(f"need at least {MIN_NODES} collocation points per phase, got {n}")
        b = params.bounds
        self.limits = Limits(lever_range(params, ema), lever_speed_range(params, ema), b.durations(1),
                             b.durations(2))
        # the phase dynamics are built on first use: a cached NLP build (ocp.nlp_cache) needs none
        self.transcription = Transcription(self._phase_functions, n, scheme, params.chair.wheel_radius)
        self._calls: dict[str, BufferedCall] = {}  # each solver variant, called on numpy arrays
        self._compiled: BuiltNLP | None = None  # NLP + compiled derivatives, with the first solver
        self._bounds: dict[float | str, tuple[np.ndarray, np.ndarray]] = {}  # per gear, read-only
        self._ipopt_options = ipopt_options or {}
        self._watch = IterationWatch(self.transcription.layout.size)  # Ctrl-C and cycles (one per OCP)
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ construction
    @property
    def f1(self) -> ca.Function:
        """Propulsion dynamics xdot = f1(x1, u, gear, phi) (Eq. 4 with Eqs. 10-13)."""
        return self.transcription.f1

    @property
    def f2(self) -> ca.Function:
        """Recovery dynamics xdot = f2(x2, u, gear, phi) (Eq. 5 with Eqs. 10-13)."""
        return self.transcription.f2

    def _phase_functions(self, cells: bool = False) -> tuple[ca.Function, ca.Function]:
        """xdot = f(x, u, gear, phi) of propulsion (Eq. 4) and recovery (Eq. 5), with the EMA
        torques (Eqs. 10-11) and activation dynamics (Eqs. 12-13). With ``cells``, the form the
        compiled derivatives evaluate (``ocp.derivatives``), f(x, u, gear, phi, c, m): the EMA
        spline's cell coefficients c at the point (``exuchair.ema.cells``) and the model's
        numbers m (``point_values``) are inputs, so its code is the same for every configuration."""
        if cells:
            dyn = parametric_dynamics()
            m = ca.SX.sym("m", len(self.point_values()))
            c, extra = ca.SX.sym("c", CELL_SIZE), [m[:-2]]  # the mechanics, then t_act, t_deact
            ta, td = m[-2], m[-1]
        else:
            dyn, extra, c, m = dynamics(self.params), [], None, None
            ta, td = self.params.activation.t_act, self.params.activation.t_deact
        u = ca.SX.sym("u", NU)
        gear, phi = ca.SX.sym("gear"), ca.SX.sym("phi")

        def torque(aa, an, g, gd):  # Eqs. 10-11
            ago, ant = EMACells.torque_max(c, g, gd) if cells else self.ema.casadi(g, gd)
            return aa * ago + an * ant

        def rates(aa, an):  # Eqs. 12-13
            return activation_rate(u[0], aa, ta, td), activation_rate(u[1], an, ta, td)

        inputs = [c, m] if cells else []
        x1 = ca.SX.sym("x1", NX1)
        g, gd, aa, an = x1[0], x1[1], x1[2], x1[3]
        gdd = dyn.propulsion_accel(g, gd, torque(aa, an, g, gd), gear, phi, *extra)  # Eq. 4
        rhs1 = ca.vertcat(gd, gdd, *rates(aa, an))
        f1 = ca.Function("f_propulsion", [x1, u, gear, phi, *inputs], [ca.cse(rhs1)])

        x2 = ca.SX.sym("x2", NX2)
        g, gd, x, xd, aa, an = (x2[i] for i in range(NX2))
        qdd = dyn.recovery_accel(ca.vertcat(g, x), ca.vertcat(gd, xd), torque(aa, an, g, gd), phi,
                                 *extra)  # Eq. 5
        rhs2 = ca.vertcat(gd, qdd[0], xd, qdd[1], *rates(aa, an))
        f2 = ca.Function("f_recovery", [x2, u, gear, phi, *inputs], [ca.cse(rhs2)])
        return f1, f2

    def point_values(self) -> list[float]:
        """The numbers m of the per-point dynamics: ``Mechanics`` values, t_act, t_deact [s]."""
        a = self.params.activation
        return [*Mechanics.of(self.params).values(), a.t_act, a.t_deact]

    def _point_dynamics(self) -> PointDynamics:
        """The phase dynamics in the form the compiled derivatives take (``ocp.derivatives``)."""
        return PointDynamics(*self._phase_functions(cells=True), self.ema.cells, self.point_values())

    def bounds(self, gear: float | str) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds for a pinned gear ratio or ``"free"`` (Eqs. 15, 23, phase bounds);
        read-only arrays, computed once per gear."""
        key = gear if gear == "free" else float(gear)
        if key not in self._bounds:
            lo, hi = self.transcription.bounds(self.limits, gear)
            lo.flags.writeable = hi.flags.writeable = False
            self._bounds[key] = (lo, hi)
        return self._bounds[key]

    # ------------------------------------------------------------------ solving
    def solver(self, warm: bool, fallback: bool = False, polish: bool = False) -> ca.Function:
        """IPOPT solver (exact Hessian, tol TOL); a warm variant takes multipliers too, and the
        ``polish`` variant is the warm one stopping at POLISH_TOL.

        Warm and polish solvers take WARM_START, all but the polish STEP_MUMPS (measured, see
        there). The ``fallback`` cold solver uses the monotone update; ``solve`` retries a failed
        cold start with it (measured: the isometric B1 surface at gear 2.0 fails with the adaptive
        update at 0.1 m/s, converges with it).
        """
        return self._call(warm, fallback, polish).f

    def _call(self, warm: bool, fallback: bool = False, polish: bool = False) -> BufferedCall:
        """The variant of ``solver``, called on numpy arrays; built on first use."""
        key = "polish" if polish else "warm" if warm else ("cold_monotone" if fallback else "cold")
        if key not in self._calls:
            opts = {"ipopt.tol": TOL, "ipopt.constr_viol_tol": TOL, "ipopt.print_level": 0,
                    "ipopt.sb": "yes", "print_time": False, "ipopt.max_iter": 3000,
                    "ipopt.mu_strategy": "monotone" if fallback else "adaptive",
                    "iteration_callback": self._watch}  # stops on Ctrl-C or a cycle (ocp.iteration_callback)
            if warm or polish:
                opts.update(WARM_START)
            if not polish:
                opts.update(STEP_MUMPS)
            opts.update(self._ipopt_options)
            if polish:
                opts.update({"ipopt.tol": POLISH_TOL, "ipopt.constr_viol_tol": POLISH_TOL})
            if self.scheme == "hermite-simpson":  # same NLP, compiled block-sparse derivatives
                if self._compiled is None:  # built once per machine, then loaded (ocp.nlp_cache)
                    t0 = time.perf_counter()
                    self._compiled = cached_nlp(self.params, self.ema, self.transcription,
                                                self._point_dynamics)
                    self.build_time_s += time.perf_counter() - t0
                nlp = self._compiled.nlp
                opts.update(self._compiled.options)
            else:
                nlp = self.transcription.nlp
                if self._calls:  # reuse the derivative functions generated for the other variant
                    other = next(iter(self._calls.values())).f
                    opts.update({"hess_lag": other.get_function("nlp_hess_l"),
                                 "jac_g": other.get_function("nlp_jac_g"),
                                 "grad_f": other.get_function("nlp_grad_f")})
            self._calls[key] = BufferedCall(ca.nlpsol(f"lever_ocp_{key}", "ipopt", nlp, opts))
        return self._calls[key]

    def solve(self, speed: float, slope_deg: float = 0.0, gear: float | str = 1.0,
              guess: Solution | np.ndarray | None = None, polish: bool = False) -> Solution:
        """Solve one case; warm-start from a previous Solution, or cold-start from a generated guess;
        ``polish`` (with a Solution) stops at POLISH_TOL instead of TOL."""
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"mean speed must be > 0 m/s, got {speed}")
        lo, hi = self.bounds(gear)
        pv = [speed, math.radians(slope_deg)]
        warm = isinstance(guess, Solution)
        if polish and not warm:
            raise ValueError("a polish starts from a Solution")
        if warm:
            w0 = guess.w.copy()
            extra = {"lam_x0": guess.lam_x, "lam_g0": guess.lam_g}
            if gear != "free":
                self.transcription.layout.put(w0, "gear", float(gear))
        else:
            start_gear = 1.0 if gear == "free" else float(gear)
            w0 = initial_guess(self.transcription, self.limits, speed, start_gear) if guess is None else guess
            extra = {}
        w0 = np.clip(w0, lo, hi)
        solver = self._call(warm, polish=polish)
        t0 = time.perf_counter()
        built = self._compiled if self._compiled is not None else self.transcription
        bounds = {"lbx": lo, "ubx": hi, "lbg": built.lbg, "ubg": built.ubg}
        with interrupt.deferred():  # Ctrl-C: IPOPT stops, then KeyboardInterrupt is raised here
            self._watch.reset()
            sol = solver(x0=w0, p=pv, **bounds, **extra)
            stats = solver.stats()
            if not warm and not stats["success"] and not interrupt.requested():  # one retry of a cold
                solver = self._call(False, fallback=True)  # start, monotone barrier update
                self._watch.reset()
                sol = solver(x0=w0, p=pv, **bounds)
                stats = solver.stats()
        status = CYCLE_STATUS if self._watch.cycled else str(stats["return_status"])
        elapsed = time.perf_counter() - t0
        w = sol["x"]
        L = self.transcription.layout
        return Solution(
            X1=L.get(w, "X1"), U1=L.get(w, "U1"), X2=L.get(w, "X2"), U2=L.get(w, "U2"),
            T1=float(L.get(w, "T1")[0, 0]), T2=float(L.get(w, "T2")[0, 0]),
            gear=float(L.get(w, "gear")[0, 0]),
            objective=float(sol["f"][0]), speed=speed, slope_deg=slope_deg,
            success=bool(stats["success"]), status=status,
            iterations=int(stats.get("iter_count", -1)), solve_time_s=elapsed,
            w=w, lam_x=sol["lam_x"], lam_g=sol["lam_g"],
            tol=POLISH_TOL if polish else TOL)

    def polish(self, sol: Solution, gear: float | str) -> Solution:
        """``sol`` solved again from itself to POLISH_TOL: what a reported case stores, the same
        to ~1e-7 whichever path of continuation steps reached it. Iterations and time include
        ``sol``'s; where the polish does not converge, ``sol``'s point (its ``tol`` stays TOL).
        IPOPT's Solved_To_Acceptable_Level counts as success but meets only acceptable_tol, not
        POLISH_TOL, so it keeps ``sol`` too."""
        p = self.solve(sol.speed, sol.slope_deg, gear, sol, polish=True)
        spent = {"iterations": sol.iterations + p.iterations,
                 "solve_time_s": sol.solve_time_s + p.solve_time_s}
        return replace(p if p.status == CONVERGED else sol, **spent)
