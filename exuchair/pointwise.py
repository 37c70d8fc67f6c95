"""A CasADi function of one point evaluated at many points in one mapped call.

Called with inputs of n > 1 columns, a CasADi Function maps itself over them, but that call
took 4-6 times as long as one of ``f.map(n)`` (the four-bar's angles on its 2001-point grid:
11.6 ms against 2.0 ms, plus 0.7 ms to build the map, built once per function and count here),
which computes the same numbers bit for bit (tests/test_pointwise.py).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

MAPS_KEPT = 64  # mapped functions kept for reuse, by function and number of points


@lru_cache(maxsize=MAPS_KEPT)
def _mapped(f: ca.Function, n: int) -> ca.Function:
    return f.map(n)


def at_points(f: ca.Function, *inputs) -> list[np.ndarray]:
    """The outputs of ``f`` (each of shape (rows, n)) at n points: input k of point j is column j
    of ``inputs[k]`` (a 1-D array of n values for a scalar input, else (rows, n)); n >= 1."""
    cols = [np.asarray(x, dtype=float) for x in inputs]
    cols = [x[None, :] if x.ndim == 1 else x for x in cols]
    n = cols[0].shape[1]
    if n == 0 or any(x.ndim != 2 or x.shape[1] != n for x in cols):
        raise ValueError("at_points needs inputs with the same number n >= 1 of points")
    out = (f if n == 1 else _mapped(f, n))(*cols)
    return [np.asarray(v) for v in (out if isinstance(out, (list, tuple)) else [out])]
