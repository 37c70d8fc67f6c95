"""A CasADi Function called on numpy arrays through its FunctionBuffer, without DM conversions.

Calling ``f(x0=..., lbx=...)`` turns every numpy argument into a DM and every output back
(``np.asarray(dm)``). For the OCP's IPOPT solver that took 0.56 ms of a 2.1 ms solve that ends
at its start (B2, 1.0 m/s; the study makes 1416 such calls). ``BufferedCall`` points the
function's buffer at float64 arrays instead: the same inputs give the same outputs, bit for bit
(tests/test_buffered_call.py).
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np


class BufferedCall:
    """Call ``f`` (dense inputs and outputs) with named numpy arrays; a missing input takes
    ``f``'s default. Returns copies of the outputs, by name; ``stats`` is that of the last call."""

    def __init__(self, f: ca.Function):
        self.f = f
        self._in = f.name_in()
        for k, name in enumerate(self._in):
            if not f.sparsity_in(k).is_dense():
                raise ValueError(f"BufferedCall: input {name} of {f.name()} is not dense")
        self._defaults = [np.full(f.nnz_in(k), f.default_in(k)) for k in range(f.n_in())]
        self._out = {}
        for k, name in enumerate(f.name_out()):
            if not f.sparsity_out(k).is_dense():
                raise ValueError(f"BufferedCall: output {name} of {f.name()} is not dense")
            self._out[name] = np.zeros(f.nnz_out(k))
        self._buffer, self._eval = f.buffer()
        for k, out in enumerate(self._out.values()):
            self._buffer.set_res(k, memoryview(out))

    def __call__(self, **args: np.ndarray | ca.DM | float | list) -> dict[str, np.ndarray]:
        unknown = set(args) - set(self._in)
        if unknown:
            raise TypeError(f"BufferedCall: {self.f.name()} has no input {sorted(unknown)[0]!r}")
        held = [self._array(k, args.get(name)) for k, name in enumerate(self._in)]
        for k, a in enumerate(held):  # the arrays live until the call has returned
            self._buffer.set_arg(k, memoryview(a))
        self._eval()
        return {name: out.copy() for name, out in self._out.items()}

    def _array(self, k: int, value) -> np.ndarray:
        if value is None:
            return self._defaults[k]
        a = np.asarray(value, dtype=float).ravel(order="F")  # contiguous: what the buffer reads
        if a.size != self._defaults[k].size:
            raise ValueError(f"BufferedCall: input {self._in[k]} of {self.f.name()} has {a.size} "
                             f"values, expected {self._defaults[k].size}")
        return a

    def stats(self) -> Mapping:
        """The solver statistics of the last call (e.g. IPOPT's return_status, iter_count)."""
        return self._buffer.stats()
