"""Exact NLP derivatives of the Hermite-Simpson OCP, assembled from compiled per-point blocks.

Every dynamics evaluation point p depends only on its own z_p (state, control, and in phase 1 the
gear; a midpoint's control is the mean of its neighbours'), and the phase duration T multiplies
f linearly through h = T / (N - 1). So the Lagrangian Hessian is

    Hess L = Hess_x[ sigma J + lam^T g |_{f=0} ]
             + sum_p h A_p^T Hess_z(w_p . f)(z_p) A_p + (1/(N-1)) [dT x grad_z(w_p . f)(z_p) A_p + sym.]

with z_p = A_p x and w_p = d(lam^T g)/d f(z_p) per unit h. The per-point functions (Hessian of
w.f with its gradient; f with its Jacobian; f) are small: they are mapped over the points,
code-generated to C and compiled with gcc (on-disk cache keyed by a hash of the code). They take
the configuration's numbers (``LeverOCP.point_values``) and EMA cells as inputs, so their code is
the same for every configuration and compiles once per machine and mesh (a test compares the
code), while the linear and bilinear rest of the NLP is
assembled symbolically from a copy of g in which every f(z_p) is a placeholder (the defect
blocks of ``ocp.transcription``, found by name), so no index bookkeeping is written by hand.
The per-point functions evaluate the EMA spline from its grid cell's bicubic polynomial, whose
coefficients each point takes as an input (``exuchair.ema.cells``: looked up from the point's
lever angle and speed, constant on a cell, so never differentiated): CasADi's B-spline would run
a de Boor recursion for the value and each derivative apart (``benchmarks/instruction_count.py``
on B2's warm steps: the compiled blocks 16.6 -> 4.3 million instructions per IPOPT iteration,
the lookups 1.6 million in CasADi's virtual machine; the whole iteration 55.5 -> 44.9 million).
The result is the same NLP with the same derivatives (a test compares them with CasADi's own to
round-off), about 4x cheaper per IPOPT iteration. Without gcc the mapped functions run in
CasADi's virtual machine (still about 1.5x faster than the inlined graph).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import casadi as ca

from exuchair.ema.cells import CELL_SIZE, EMACells
from ocp.transcription import NU, NX1, NX2, Transcription

COMPILE_FLAGS = ("-O1",)  # measured: -O0 3x slower Hessian, -O2 no faster than -O1 but slower to build


def cache_dir() -> Path:
    """Where compiled per-point libraries are kept ($EXUCHAIR_JIT_CACHE or ~/.cache/exuchair/jit)."""
    return Path(os.environ.get("EXUCHAIR_JIT_CACHE", Path.home() / ".cache" / "exuchair" / "jit"))


@contextmanager
def _compile_lock(cache: Path) -> Iterator[None]:
    """Hold the cache's compile lock (flock: released when its process ends, even killed)."""
    fd = os.open(cache / "compile.lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def compile_functions(funcs: list[ca.Function], prefix: str) -> list[ca.Function]:
    """Compile each function to a shared library (in parallel, cached by code hash) and load it;
    without gcc the functions are returned as they are. Processes that miss libraries compile one
    at a time: the study's workers start on different configurations with the same code, and the
    second then loads what the first compiled."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return list(funcs)
    cache = cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    jobs = [library(f, prefix) for f in funcs]
    if not all(so.exists() for _, so in jobs):
        with _compile_lock(cache):
            _compile([(code, so) for code, so in jobs if not so.exists()], gcc)
    return [ca.external(f.name(), str(so)) for f, (_, so) in zip(funcs, jobs, strict=True)]


def library(f: ca.Function, prefix: str) -> tuple[str, Path]:
    """The C code of ``f`` and the cached library it compiles to (named by a hash of the code,
    the flags and CasADi's version)."""
    cg = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
    cg.add(f)
    code = cg.dump()
    key = hashlib.sha1((code + " ".join(COMPILE_FLAGS) + ca.__version__).encode()).hexdigest()[:16]
    return code, cache_dir() / f"{prefix}_{f.name()}_{key}.so"


def _compile(jobs: list[tuple[str, Path]], gcc: str) -> None:
    """gcc of each (code, library), all at once; a library appears complete or not at all."""
    running = []
    for code, so in jobs:  # per-process temporary names, renamed when done
        src, tmp = so.with_suffix(f".{os.getpid()}.c"), so.with_suffix(f".{os.getpid()}.tmp")
        src.write_text(code)
        cmd = [gcc, *COMPILE_FLAGS, "-shared", "-fPIC", "-o", str(tmp), str(src), "-lm"]
        running.append((subprocess.Popen(cmd, stderr=subprocess.PIPE), src, tmp, so))
    for proc, src, tmp, so in running:
        _, err = proc.communicate()
        src.unlink(missing_ok=True)
        if proc.returncode != 0:
            raise RuntimeError(f"gcc failed for {so.name}: {err.decode(errors='replace')[:200]}")
        os.replace(tmp, so)


class PointDynamics(NamedTuple):
    """The phase dynamics xdot = f(x, u, gear, phi, c, m) with the EMA spline given at each point
    by its cell's coefficients c (``exuchair.ema.cells``) and the model's numbers by m, the
    cells that ``lookup`` c and the values of m (``LeverOCP.point_values``)."""

    f1: ca.Function  # propulsion (Eq. 4 with Eqs. 10-13)
    f2: ca.Function  # recovery (Eq. 5 with Eqs. 10-13)
    cells: EMACells
    values: list[float]


def _point_functions(f: ca.Function, nx: int, nu: int, with_gear: bool, tag: str):
    """Per-point Hessian (lower triangle) and gradient of w.f, f with its Jacobian, and f; each
    takes the point's EMA cell coefficients c and the model's numbers m as its last inputs."""
    nz = nx + nu + (1 if with_gear else 0)
    z, w, phi, c = ca.SX.sym("z", nz), ca.SX.sym("w", nx), ca.SX.sym("phi"), ca.SX.sym("c", CELL_SIZE)
    m = ca.SX.sym("m", f.size1_in(f.n_in() - 1))  # the last input
    if not with_gear:  # the recovery dynamics take the gear as an argument but must not use it
        gear = ca.SX.sym("gear")
        if ca.depends_on(f(z[:nx], z[nx:nx + nu], gear, phi, c, m), gear):
            raise ValueError(f"{f.name()} depends on the gear: add it to the point variables")
    fz = f(z[:nx], z[nx:nx + nu], z[nz - 1] if with_gear else 0.0, phi, c, m)
    H, G = ca.hessian(ca.dot(w, fz), z)
    H, G, J = ca.sparsify(ca.tril(H)), ca.sparsify(G), ca.sparsify(ca.jacobian(fz, z))
    hf = ca.Function(f"hf_{tag}", [z, w, phi, c, m], ca.cse([H, G]))
    jf = ca.Function(f"jf_{tag}", [z, phi, c, m], ca.cse([fz, J]))
    ff = ca.Function(f"ff_{tag}", [z, phi, c, m], [fz])
    return hf, jf, ff, nz


class _PointFunctions(NamedTuple):
    """The compiled per-point functions of both phases, mapped over the 2N - 1 points of a phase."""

    hf1: ca.Function  # (z, w, phi, c, m) -> lower Hessian and gradient of w.f, propulsion
    hf2: ca.Function
    jf1: ca.Function  # (z, phi, c, m) -> f and its Jacobian
    jf2: ca.Function
    ff1: ca.Function  # (z, phi, c, m) -> f
    ff2: ca.Function
    nz1: int  # variables per point: state, control (and the gear in propulsion)
    nz2: int


def _compiled_points(tr: Transcription, points: PointDynamics, npts: int) -> _PointFunctions:
    hf1, jf1, ff1, nz1 = _point_functions(points.f1, NX1, NU, True, "p1")
    hf2, jf2, ff2, nz2 = _point_functions(points.f2, NX2, NU, False, "p2")
    tag = f"exuchair_n{tr.nodes}"
    hf1m, hf2m, jf1m, jf2m, ff1m, ff2m = compile_functions(
        [fn.map(npts) for fn in (hf1, hf2, jf1, jf2, ff1, ff2)], tag)
    return _PointFunctions(hf1m, hf2m, jf1m, jf2m, ff1m, ff2m, nz1, nz2)


def _point_variables(tr: Transcription) -> tuple[ca.SX, ca.SX]:
    """z_p of every evaluation point of each phase, nodes then midpoints (the order of defects())."""
    L, n = tr.layout, tr.nodes
    X1, U1, X2, U2, Xm1, Xm2, gear = (L.symbol(k) for k in ("X1", "U1", "X2", "U2", "Xm1", "Xm2", "gear"))
    ones = ca.DM.ones(1, n)
    Z1 = ca.horzcat(ca.vertcat(X1, U1, gear * ones),
                    ca.vertcat(Xm1, (U1[:, :-1] + U1[:, 1:]) / 2, gear * ones[:, :-1]))
    Z2 = ca.horzcat(ca.vertcat(X2, U2), ca.vertcat(Xm2, (U2[:, :-1] + U2[:, 1:]) / 2))
    return Z1, Z2


def _placeholder(F: ca.SX):
    """Stand-in dynamics whose k-th call returns column k of F (g is linear in these columns)."""
    columns = iter(range(F.shape[1]))
    return lambda *_args: F[:, next(columns)]


def _hessian_assembly(tr: Transcription, pf: _PointFunctions, lg: ca.SX, lam_g: ca.SX, Fall: ca.SX,
                      Z1: ca.SX, Z2: ca.SX, npts: int) -> ca.Function:
    """Q = sigma J + lam^T g|_{F=0} + sum_p [h G_p . z_p + h0 z_p^T H_p z_p / 2], and its Hessian."""
    nlp, n = tr.nlp, tr.nodes
    T1, T2 = tr.layout.symbol("T1"), tr.layout.symbol("T2")
    lam_f = ca.SX.sym("lam_f")
    H1s, H2s = ca.SX.sym("H1", pf.hf1.sparsity_out(0)), ca.SX.sym("H2", pf.hf2.sparsity_out(0))
    G1s, G2s = ca.SX.sym("G1", pf.hf1.sparsity_out(1)), ca.SX.sym("G2", pf.hf2.sparsity_out(1))
    h01, h02 = ca.SX.sym("h01"), ca.SX.sym("h02")
    Q = lam_f * nlp["f"] + ca.substitute(lg, Fall, ca.DM.zeros(Fall.numel()))
    for Z, Hs, Gs, T, h0, nz in ((Z1, H1s, G1s, T1, h01, pf.nz1), (Z2, H2s, G2s, T2, h02, pf.nz2)):
        for p in range(npts):
            zp, Hp = Z[:, p], Hs[:, p * nz:(p + 1) * nz]
            Hsym = Hp + Hp.T - ca.diag(ca.diag(Hp))
            Q += T / (n - 1) * ca.dot(Gs[:, p], zp) + h0 * 0.5 * ca.bilin(Hsym, zp, zp)
    return ca.Function("asm_hess", [nlp["x"], nlp["p"], lam_f, lam_g, H1s, G1s, H2s, G2s, h01, h02],
                       [ca.triu(ca.hessian(Q, nlp["x"])[0])])


def _jacobian_assembly(tr: Transcription, pf: _PointFunctions, gF: ca.SX, F1s: ca.SX, F2s: ca.SX,
                       Z1: ca.SX, Z2: ca.SX, npts: int) -> tuple[ca.Function, ca.Function]:
    """g with f(z_p) := F_p + J_p (z_p - z*_p), differentiated, then z* := z_p; and g itself."""
    xs, P = tr.nlp["x"], tr.nlp["p"]
    Fall = ca.vertcat(ca.vec(F1s), ca.vec(F2s))
    J1s, J2s = ca.SX.sym("J1", pf.jf1.sparsity_out(1)), ca.SX.sym("J2", pf.jf2.sparsity_out(1))
    Zs1, Zs2 = ca.SX.sym("Zs1", pf.nz1, npts), ca.SX.sym("Zs2", pf.nz2, npts)
    lin = [ca.horzcat(*[F[:, k] + ca.mtimes(Js[:, k * nz:(k + 1) * nz], Z[:, k] - Zs[:, k])
                        for k in range(npts)])
           for F, Js, Z, Zs, nz in ((F1s, J1s, Z1, Zs1, pf.nz1), (F2s, J2s, Z2, Zs2, pf.nz2))]
    g_lin = ca.substitute(gF, Fall, ca.vertcat(ca.vec(lin[0]), ca.vec(lin[1])))
    Jg, g_lin = ca.substitute([ca.jacobian(g_lin, xs), g_lin], [ca.vertcat(ca.vec(Zs1), ca.vec(Zs2))],
                              [ca.vertcat(ca.vec(Z1), ca.vec(Z2))])
    asm_jac = ca.Function("asm_jac", [xs, P, F1s, J1s, F2s, J2s], [g_lin, Jg])
    asm_g = ca.Function("asm_g", [xs, P, F1s, F2s], [gF])
    return asm_jac, asm_g


def compiled_nlp(tr: Transcription, points: PointDynamics) -> tuple[dict, dict]:
    """The NLP of ``tr`` as MX (objective, compiled g) and the nlpsol options that pass IPOPT
    the assembled exact Hessian, Jacobian and gradient; ``points``: the phase dynamics of ``tr``
    in the per-point form (the EMA spline by cell coefficients)."""
    if tr.scheme != "hermite-simpson":
        raise ValueError("compiled derivatives cover the Hermite-Simpson scheme")
    n, L, nlp = tr.nodes, tr.layout, tr.nlp
    npts = 2 * n - 1  # nodes, then midpoints: the order in which defects() evaluates f
    xs = nlp["x"]
    pf = _compiled_points(tr, points, npts)
    Z1, Z2 = _point_variables(tr)

    # g with every f(z_p) replaced by a placeholder column F_p in the defect blocks
    F1s, F2s = ca.SX.sym("F1", NX1, npts), ca.SX.sym("F2", NX2, npts)
    gF = tr.g_with(_placeholder(F1s), _placeholder(F2s))
    lam_g = ca.SX.sym("lam_g", gF.numel())
    lg = ca.dot(lam_g, gF)
    T1, T2 = L.symbol("T1"), L.symbol("T2")
    W1 = ca.substitute(ca.reshape(ca.gradient(lg, ca.vec(F1s)), NX1, npts), T1, n - 1)  # per unit h
    W2 = ca.substitute(ca.reshape(ca.gradient(lg, ca.vec(F2s)), NX2, npts), T2, n - 1)
    Fall = ca.vertcat(ca.vec(F1s), ca.vec(F2s))
    prep = ca.Function("prep", [xs, lam_g], [Z1, Z2, W1, W2])
    asm_hess = _hessian_assembly(tr, pf, lg, lam_g, Fall, Z1, Z2, npts)
    asm_jac, asm_g = _jacobian_assembly(tr, pf, gF, F1s, F2s, Z1, Z2, npts)

    # MX composition of the pieces
    x, p = ca.MX.sym("x", xs.numel()), ca.MX.sym("p", nlp["p"].numel())
    lf, lgm = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", lam_g.numel())

    def cells(z):  # each point's EMA cell coefficients, from its gamma and gamma_dot (rows 0, 1)
        return points.cells.lookup(z[0, :], z[1, :])

    m = ca.DM(points.values)  # the same for every point: broadcast by the mapped functions
    z1, z2, w1, w2 = prep(x, lgm)
    H1, G1 = pf.hf1(z1, w1, p[1], cells(z1), m)
    H2, G2 = pf.hf2(z2, w2, p[1], cells(z2), m)
    i1, i2 = L.start("T1"), L.start("T2")
    hess = asm_hess(x, p, lf, lgm, H1, G1, H2, G2, x[i1] / (n - 1), x[i2] / (n - 1))
    z1, z2, _, _ = prep(x, ca.DM.zeros(lam_g.numel()))
    c1, c2 = cells(z1), cells(z2)
    F1, J1 = pf.jf1(z1, p[1], c1, m)
    F2, J2 = pf.jf2(z2, p[1], c2, m)
    gg, jj = asm_jac(x, p, F1, J1, F2, J2)
    objective = ca.Function("objective", [xs, nlp["p"]], [nlp["f"], ca.gradient(nlp["f"], xs)])
    f_x, grad_x = objective(x, p)
    options = {
        "hess_lag": ca.Function("nlp_hess_l", [x, p, lf, lgm], [hess],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        "jac_g": ca.Function("nlp_jac_g", [x, p], [gg, jj], ["x", "p"], ["g", "jac_g_x"]),
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f_x, grad_x], ["x", "p"], ["f", "grad_f_x"]),
        "calc_lam_p": False, "no_nlp_grad": True,
    }
    mx_nlp = {"x": x, "p": p, "f": f_x, "g": asm_g(x, p, pf.ff1(z1, p[1], c1, m), pf.ff2(z2, p[1], c2, m))}
    return mx_nlp, options
