"""A cold-start initial guess for the two-phase OCP, generated from the case alone.

Propulsion: the lever sweeps the middle 70 % of its feasible range (shorter if the phase would
exceed its time bound) at the coupled speed v / (i_r R_w). Recovery: a cubic Hermite curve
brings it back with the coupled speed at both ends, so every transition constraint holds in the
guess; the chair rolls at the mean speed. Low constant activations and excitations.
"""

from __future__ import annotations

import numpy as np

from ocp.transcription import NX1, NX2, Limits, Transcription

STROKE_SHARE = 0.7  # of the feasible lever range
PHASE_SHARE = 0.8  # of the phase-duration upper bound
SPEED_SHARE = 0.9  # of the lever-speed upper bound
GUESS_ACTIVATION = (0.1, 0.05)  # agonist, antagonist


def initial_guess(tr: Transcription, limits: Limits, speed: float, gear: float) -> np.ndarray:
    """Flat decision vector of ``tr`` for a cold start at mean speed ``speed`` [m/s] and ``gear``."""
    n = tr.nodes
    glo, ghi = limits.gamma
    phase_min, phase_max = limits.duration("T1")
    ir_rw = gear * tr.wheel_radius  # chair speed per lever speed while coupled [m/rad] (Eq. 1)
    omega = speed / ir_rw  # coupled lever speed [rad/s]
    stroke = min(STROKE_SHARE * (ghi - glo), PHASE_SHARE * phase_max * omega,
                 SPEED_SHARE * limits.gamma_dot[1] * phase_max)
    T1 = max(stroke / omega, phase_min)
    stroke = omega * T1
    T2 = float(np.clip(T1, *limits.duration("T2")))
    g_a = 0.5 * (glo + ghi) - stroke / 2
    s = np.linspace(0.0, 1.0, n)

    X1 = np.zeros((NX1, n))
    X1[0] = g_a + stroke * s
    X1[1] = omega
    # Recovery: p(0) = g_b, p(1) = g_a, p'(0) = p'(1) = omega*T2 (cubic Hermite)
    m = omega * T2
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    g_b = g_a + stroke
    X2 = np.zeros((NX2, n))
    X2[0] = np.clip(h00 * g_b + h10 * m + h01 * g_a + h11 * m, glo, ghi)
    X2[1] = (d00 * g_b + d10 * m + d01 * g_a + d11 * m) / T2
    X2[2] = stroke * ir_rw + speed * T2 * s
    X2[3] = speed
    for X, rows in ((X1, (2, 3)), (X2, (4, 5))):
        X[rows[0]], X[rows[1]] = GUESS_ACTIVATION

    L = tr.layout
    w = np.zeros(L.size)
    L.put(w, "X1", X1)
    L.put(w, "X2", X2)
    L.put(w, "U1", np.array(GUESS_ACTIVATION)[:, None])
    L.put(w, "U2", np.array(GUESS_ACTIVATION)[:, None])
    L.put(w, "T1", T1)
    L.put(w, "T2", T2)
    L.put(w, "gear", gear)
    if "Xm1" in L:  # midpoint states: means of the neighbouring nodes
        L.put(w, "Xm1", 0.5 * (X1[:, :-1] + X1[:, 1:]))
        L.put(w, "Xm2", 0.5 * (X2[:, :-1] + X2[:, 1:]))
    return w
