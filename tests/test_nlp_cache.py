"""The on-disk NLP cache (ocp.nlp_cache): a loaded build solves bit for bit like a fresh one,
its key follows everything the NLP is built from, and a damaged or dangling file is rebuilt."""

from __future__ import annotations

import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from exuchair.ema import shipped_surface
from exuchair.params import configuration
from ocp.derivatives import cache_dir, compile_functions
from ocp.nlp_cache import MAGIC, BuiltNLP, _build, _load, _store, cached_nlp, nlp_key
from ocp.problem import LeverOCP

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache holding the compiled libraries already built on this machine (no gcc
    run in the test), but no NLP file."""
    for so in cache_dir().glob("*.so"):
        shutil.copy(so, tmp_path / so.name)
    monkeypatch.setenv("EXUCHAIR_JIT_CACHE", str(tmp_path))
    return tmp_path


def _cached(ocp: LeverOCP) -> BuiltNLP:
    """The cached build of ``ocp``'s NLP, as LeverOCP takes it."""
    return cached_nlp(ocp.params, ocp.ema, ocp.transcription, ocp._point_dynamics)


def _chain(ocp: LeverOCP) -> list:
    out, prev = [], None
    for speed in (0.1, 0.2, 0.3):
        prev = ocp.solve(speed, 0.0, 1.5, prev)
        out.append((prev.iterations, prev.objective, prev.w.tobytes()))
    return out


def test_loaded_build_solves_bit_for_bit(cache, monkeypatch):
    p, ema = configuration("B2"), shipped_surface("B2")
    fresh = LeverOCP(p, ema)
    first = _chain(fresh)
    files = list(cache.glob("nlp_*.casadi"))
    assert len(files) == 1 and files[0].read_bytes().startswith(MAGIC)
    # a loaded build needs neither the phase dynamics (0.11 s, measured) nor the symbolic NLP
    monkeypatch.setattr(LeverOCP, "_phase_functions", lambda self, cells=False: pytest.fail("dynamics built"))
    loaded = LeverOCP(p.with_gear(2.0), ema)  # another default gear: the same NLP, loaded
    assert _chain(loaded) == first
    assert "constraints" not in vars(loaded.transcription)


def test_key_follows_what_the_nlp_is_built_from():
    p, ema = configuration("B2"), shipped_surface("B2")
    tr = LeverOCP(p, ema).transcription
    key = nlp_key(p, ema, tr)
    assert nlp_key(p.with_gear(2.25), ema, tr) == key
    heavier = replace(p, chair=replace(p.chair, rolling_resistance=25.0))
    weaker = replace(ema, tau_ago=0.9 * ema.tau_ago)
    coarse = LeverOCP(p, ema, nodes=25).transcription
    assert len({key, nlp_key(heavier, ema, tr), nlp_key(p, weaker, tr), nlp_key(p, ema, coarse)}) == 4


def test_the_nlp_does_not_depend_on_the_default_gear_nor_the_pitch_values(cache):
    """Why the key may drop the default gear ratio and the pitch group (it hashes ocp_json):
    the built functions are the same bytes."""
    p, ema = configuration("C2"), shipped_surface("C2")
    casters = replace(p, pitch=replace(p.pitch, caster_x=0.6, trunk_com_x=0.1))
    tr = LeverOCP(p, ema).transcription
    assert nlp_key(casters, ema, tr) == nlp_key(p, ema, tr)
    built = [_cached(LeverOCP(q, ema)) for q in (p, p.with_gear(0.5))]
    ocp = LeverOCP(casters, ema)
    built.append(_build(ocp.transcription, ocp._point_dynamics()))  # built, not loaded from the cache
    a, *others = ([f.serialize() for f in (b.nlp, b.options["hess_lag"], b.options["jac_g"])] for b in built)
    assert all(o == a for o in others)


def test_damaged_file_is_rebuilt(cache):
    p, ema = configuration("A0"), shipped_surface("A0")
    ocp = LeverOCP(p, ema)
    good = _cached(ocp)
    path = next(cache.glob("nlp_*.casadi"))
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 1  # one flipped bit: the checksum no longer matches
    path.write_bytes(bytes(data))
    assert _load(path) is None
    again = _cached(ocp)
    assert _load(path) is not None and again.lbg.size == good.lbg.size
    path.write_bytes(b"not a cache file")
    assert _load(path) is None


def test_file_naming_a_removed_library_is_not_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv("EXUCHAIR_JIT_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 2)
    [ext] = compile_functions([ca.Function("sq", [x], [x * x])], "test")
    X = ca.MX.sym("X", 2)
    fn = ca.Function("nlp", [X, ca.MX.sym("p", 2)], [ca.sum1(ext(X)), ext(X)], ["x", "p"], ["f", "g"])
    options = {"hess_lag": fn, "jac_g": fn, "grad_f": fn}
    path = tmp_path / "nlp_test.casadi"
    _store(path, BuiltNLP(fn, options, np.zeros(2), np.zeros(2)))
    for so in tmp_path.glob("*.so"):
        so.unlink()
    # a fresh process (this one keeps the library it has loaded) cannot load the file: rebuild
    code = f"from pathlib import Path; from ocp.nlp_cache import _load; print(_load(Path({str(path)!r})))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert run.returncode == 0 and run.stdout.strip() == "None", run.stderr
