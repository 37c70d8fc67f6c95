"""Figures of a cycle's shoulder loads (exuchair.shoulder_loads), in the style of the paper's Fig. 3:
quantities over the cycle in % of its duration, the propulsion phase shaded grey; and the
shoulder-load section of the replay report (``python -m exuchair.replay --report DIR``).

Drawn on plain matplotlib Figures (no pyplot state, no backend switch).
"""

from __future__ import annotations

import importlib.util

import numpy as np
from matplotlib.figure import Figure

from exuchair.das3_grid import DAS3Error
from exuchair.fileio import figure_png
from exuchair.replay_series import Replay
from exuchair.result import Result
from exuchair.shoulder_loads import (
    LOAD_SHARE,
    LoadsError,
    ShoulderLoads,
    check_source,
    shoulder_loads,
    summary,
    summary_text,
)

ELEMENTS_SHOWN = 8  # the elements of largest peak force drawn one by one


def _axes(L: ShoulderLoads, rows: int, height: float):
    fig = Figure(figsize=(7.5, height))
    axs = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    pct = 100.0 * (L.t - L.t[0]) / L.result.t2
    for ax in axs:
        ax.axvspan(0.0, 100.0 * L.result.duty_cycle, color="0.92", lw=0)
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("cycle [%] (grey: propulsion phase)")
    return fig, axs, pct


def _title(L: ShoulderLoads) -> str:
    r = L.result
    return f"{r.config}, i_r = {r.gear:g}, v = {r.speed:g} m/s, slope {r.slope_deg:g} deg (DAS3, per arm)"


def muscle_figure(L: ShoulderLoads) -> Figure:
    """Element forces (the largest ones and the agonist / antagonist sums) and the shoulder and elbow
    muscle moments along the map, over the cycle."""
    fig, axs, pct = _axes(L, 3, 9.0)
    el = L.elements
    order = np.argsort(-el.force.max(axis=0))[:ELEMENTS_SHOWN]
    for i in order:
        axs[0].plot(pct, el.force[:, i], lw=1, label=el.names[i])
    axs[0].set_ylabel("element force [N]")
    axs[0].legend(fontsize=7, ncol=2, loc="best")
    ago = np.where(el.agonist, el.force, 0.0).sum(axis=1)
    axs[1].plot(pct, ago, "C3", label="agonists (lambda > 0), at a_ago")
    axs[1].plot(pct, el.force.sum(axis=1) - ago, "C0", label="antagonists (lambda < 0), at a_ant")
    axs[1].set_ylabel("sum of element forces [N]")
    axs[1].legend(fontsize=8, loc="best")
    axs[2].plot(pct, L.shoulder_moment, "C4", label="shoulder (alpha)")
    axs[2].plot(pct, L.elbow_moment, "C5", label="elbow (beta)")
    axs[2].plot(pct, L.elements.ema_torque / L.elements.sides, "k:", lw=1, label="EMA lever torque / sides")
    axs[2].set_ylabel("muscle moment [N m]")
    axs[2].legend(fontsize=8, loc="best")
    axs[0].set_title(_title(L), fontsize=9)
    fig.tight_layout()
    return fig


def shoulder_figure(L: ShoulderLoads) -> Figure:
    """Hand force (muscle-driven arm and Exudyn's passive arm), the GH contact force in the scapula
    frame in body weights, and shear over compression relative to the glenoid."""
    fig, axs, pct = _axes(L, 3, 9.0)
    axs[0].plot(pct, L.hand[:, 0], "C0", label="F_x forward (muscle-driven)")
    axs[0].plot(pct, L.hand[:, 1], "C1", label="F_y up (muscle-driven)")
    axs[0].plot(pct, np.linalg.norm(L.hand_exudyn, axis=1), "k:", lw=1, label="|F| Exudyn passive arm")
    axs[0].set_ylabel("hands on lever [N]\n(both sides)")
    axs[0].legend(fontsize=7, loc="best")
    bw = L.body_weight
    for k, (lab, c) in enumerate((("x_s (~ glenoid normal)", "C0"), ("y_s", "C1"), ("z_s", "C2"))):
        axs[1].plot(pct, L.gh.scapula[:, k] / bw, c, lw=1, label=lab)
    axs[1].plot(pct, L.gh.magnitude / bw, "k", lw=1.4, label="|F_GH|")
    axs[1].set_ylabel("GH force on scapula\n[body weight]")
    axs[1].legend(fontsize=7, ncol=2, loc="best")
    ratio = np.where(L.gh.magnitude >= LOAD_SHARE * L.gh.magnitude.max(), L.gh.shear_ratio, np.nan)
    axs[2].plot(pct, ratio, "C3")
    axs[2].set_ylabel(f"shear / compression [-]\n(|F_GH| >= {100 * LOAD_SHARE:.0f} % of peak)")
    axs[0].set_title(_title(L), fontsize=9)
    fig.tight_layout()
    return fig


SECTION = """
## Shoulder loads (beyond the paper; DAS3, exuchair.shoulder_loads)

Every DAS3 element at the activation of its EMA role, the hand force of the muscle-driven arm and
the glenohumeral (GH) contact force by Newton-Euler on humerus + forearm + hand, per arm. The EMA
fixes the co-contraction (one activation for all agonists, one for all antagonists): these are the
EMA's muscle forces, not an optimized load sharing.

```
{summary}
```

![muscle forces and moments](muscles.png)

![hand force, GH contact force in the scapula frame, shear / compression](shoulder.png)
"""


def report_section(r: Result, rp: Replay) -> tuple[str, dict[str, bytes]]:
    """The replay report's shoulder-load section and its PNGs (muscles.png, shoulder.png), or one
    line saying why there is none (surface not from DAS3, no OpenSim) and no files."""
    try:
        check_source(r.ema)
        if importlib.util.find_spec("opensim") is None:
            raise LoadsError("the opensim extra is not installed")
        L = shoulder_loads(r, rp)
    except (LoadsError, DAS3Error) as exc:
        return f"\nShoulder loads: not computed ({str(exc).splitlines()[0]}).\n", {}
    files = {"muscles.png": figure_png(muscle_figure(L), dpi=110),
             "shoulder.png": figure_png(shoulder_figure(L), dpi=110)}
    return SECTION.format(summary=summary_text(summary(L))), files
