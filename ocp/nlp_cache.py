"""On-disk cache of built NLPs: the compiled-derivative NLP of one configuration, serialized.

Building the NLP of ``ocp.derivatives`` (per-point derivative functions, their generated code
to find the compiled libraries, the symbolic assembly of Hessian and Jacobian) takes ~0.5 s;
loading its CasADi serialization ~0.1 s, and the loaded functions compute the same numbers bit
for bit (tested). A file is keyed by everything the functions are built from: the parameters
(but the default gear ratio, which the NLP takes as a decision variable, and the pitch group,
which no level model reads: ``ocp_json``; both tested), the EMA surface, mesh and scheme,
CasADi's version, the compile flags and the source of every module of ``exuchair`` and
``ocp``, so a code change never loads an old build. Files are written
atomically with a SHA-256 of their payload; one that does not verify or does not load (e.g. its
compiled libraries were removed) is rebuilt and replaced. They live beside the compiled
libraries ($EXUCHAIR_JIT_CACHE, ``ocp.derivatives.cache_dir``), about 7 MB each.
"""

from __future__ import annotations

import hashlib
import importlib.util
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import NamedTuple

import casadi as ca
import numpy as np

from exuchair.ema import EMASurface
from exuchair.fileio import atomic_write_bytes
from exuchair.params import Params, ocp_json
from ocp.derivatives import COMPILE_FLAGS, PointDynamics, cache_dir, compiled_nlp
from ocp.transcription import Transcription

MAGIC = b"exuchair-nlp-cache 1\n"
# The code the functions are built by: every module of these packages (a change anywhere costs
# one rebuild; a list of the modules that matter would go stale when one is added).
SOURCE_PACKAGES = ("exuchair", "ocp")
NLP_FUNCTIONS = ("nlp", "hess_lag", "jac_g", "grad_f")
FIXED_OPTIONS = {"calc_lam_p": False, "no_nlp_grad": True}


class BuiltNLP(NamedTuple):
    """What nlpsol needs of a configuration's NLP: (x, p) -> (f, g), the options that pass IPOPT
    the compiled exact derivatives, and the bounds of g."""

    nlp: ca.Function
    options: dict
    lbg: np.ndarray
    ubg: np.ndarray


@cache  # the source of a running process does not change
def _source_digest() -> bytes:
    h = hashlib.sha256()
    for name in SOURCE_PACKAGES:
        root = Path(importlib.util.find_spec(name).origin).parent
        for path in sorted(root.rglob("*.py")):
            h.update(path.relative_to(root.parent).as_posix().encode() + b"\0" + path.read_bytes())
    return h.digest()


def nlp_key(params: Params, ema: EMASurface, tr: Transcription) -> str:
    """Hex key of the NLP of a configuration (module doc: what it covers)."""
    h = hashlib.sha256(_source_digest())
    h.update(ocp_json(params.with_gear(1.0)).encode())  # gear: a decision variable; pitch: unused (tested)
    for k in ("gamma", "gamma_dot", "tau_ago", "tau_ant"):
        h.update(np.ascontiguousarray(getattr(ema, k), dtype="<f8").tobytes())
    h.update(f"|nodes={tr.nodes}|scheme={tr.scheme}|vars={tr.layout.size}"
             f"|casadi={ca.__version__}|flags={' '.join(COMPILE_FLAGS)}".encode())
    return h.hexdigest()[:24]


def _build(tr: Transcription, points: PointDynamics) -> BuiltNLP:
    nlp, options = compiled_nlp(tr, points)
    fn = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])
    if set(options) != set(NLP_FUNCTIONS[1:]) | set(FIXED_OPTIONS):
        raise RuntimeError("ocp.derivatives returned options the NLP cache does not know")
    return BuiltNLP(fn, options, tr.lbg, tr.ubg)


def _load(path: Path) -> BuiltNLP | None:
    try:
        data = path.read_bytes()
    except OSError:
        return None
    head = len(MAGIC) + 65
    if not data.startswith(MAGIC) or len(data) < head:
        return None
    digest, payload = data[len(MAGIC):head - 1].decode(errors="replace"), data[head:]
    if hashlib.sha256(payload).hexdigest() != digest:
        return None
    try:
        de = ca.StringDeserializer(payload.decode())
        funcs = {name: de.unpack() for name in NLP_FUNCTIONS}
        lbg, ubg = (np.asarray(de.unpack(), dtype=float).ravel() for _ in range(2))
    except (RuntimeError, UnicodeDecodeError):  # e.g. a compiled library it names is gone
        return None
    return BuiltNLP(funcs["nlp"], {**{k: funcs[k] for k in NLP_FUNCTIONS[1:]}, **FIXED_OPTIONS}, lbg, ubg)


def _store(path: Path, built: BuiltNLP) -> None:
    ser = ca.StringSerializer()
    for f in (built.nlp, *(built.options[k] for k in NLP_FUNCTIONS[1:])):
        ser.pack(f)
    ser.pack(ca.DM(built.lbg))
    ser.pack(ca.DM(built.ubg))
    payload = ser.encode().encode()
    atomic_write_bytes(path, MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)


def cached_nlp(params: Params, ema: EMASurface, tr: Transcription,
               points: Callable[[], PointDynamics]) -> BuiltNLP:
    """The NLP of ``tr`` with its compiled exact derivatives: loaded from the cache, or built
    (``ocp.derivatives``, from the per-point dynamics ``points()`` makes) and stored."""
    path = cache_dir() / f"nlp_{nlp_key(params, ema, tr)}.casadi"
    built = _load(path) if path.is_file() else None
    if built is None:
        built = _build(tr, points())
        cache_dir().mkdir(parents=True, exist_ok=True)
        _store(path, built)
    return built
