"""A CasADi function of one point evaluated at many points in one mapped call.

Called with inputs of n > 1 columns, a CasADi Function maps itself over them, but that call
took 4-6 times as long as one of ``f.map(n)`` (the four-bar's angles on its 2001-point grid:
11.6 ms against 2.0 ms, plus 0.7 ms to build the map, built once per function and count here),
which computes the same numbers bit for bit (tests/test_pointwise.py).
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca

MAPS_KEPT = 64  # mapped functions kept for reuse, by function and number of points


@lru_cache(maxsize=MAPS_KEPT)
def _mapped(f: ca.Function, n: int) -> ca.Function:
    return f.map(n)


def at_points(f: ca.Function, *inputs) -> list[np.ndarray]:
    """The outputs of ``f`` (each of shape (rows, n)) at n points: input k of point j is column j
    of ``inputs[k]`` (a 1-D array of n values for a scalar input, else (rows, n)), or the same
    for every point where ``inputs[k]`` is a single number; n >= 1."""
    cols = [np.asarray(x, dtype=float) for x in inputs]
    cols = [x[None, :] if x.ndim == 1 else x for x in cols]
    widths = {x.shape[1] for x in cols if x.ndim == 2}
    if len(widths) != 1 or 0 in widths or any(x.ndim not in (0, 2) for x in cols):
        raise ValueError("at_points needs inputs with the same number n >= 1 of points")
    n = widths.pop()
    out = (f if n == 1 else _mapped(f, n))(*(float(x) if x.ndim == 0 else x for x in cols))
    return [np.asarray(v) for v in (out if isinstance(out, (list, tuple)) else [out])]
