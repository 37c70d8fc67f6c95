"""What a replay in the pitch model (exuchair.pitch_model) says about the chair's stability:
caster loads, lift and tipping, pitch, the static rear-stability margin, and how far the
level-chair OCP's gamma, x_dot and clutch events move when pitch is allowed.

``python -m exuchair.replay result.npz --pitch [--params FILE] [--json] [--report DIR]`` prints
these; the study pass (python -m validation.pitch) tabulates them for every case.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from exuchair.fileio import atomic_write_many, check_output_dir, figure_png
from exuchair.params import ParameterError, load_params, ocp_json
from exuchair.pitch_model import HeldChair
from exuchair.pitch_statics import statics, tipping_slope
from exuchair.replay_series import Replay
from exuchair.result import Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PITCH_JSON_KEYS = ("caster_static_N", "caster_min_N", "caster_min_share", "caster_min_time_s", "lifts",
                   "lift_time_s", "touchdown_time_s", "lift_duration_s", "tipped_over_time_s",
                   "peak_pitch_deg", "rear_min_N", "static_margin_deg", "static_margin_model_deg",
                   "gamma_max_err_rad", "xdot_max_err_mps", "xdot_max_err_rel", "release_time_s",
                   "engage_time_s", "t1_s", "t2_s", "drift_max_m", "energy_residual_rel", "wall_time_s",
                   "step_s")
LEVEL_KEYS = ("gamma_max_err_rad", "xdot_max_err_mps", "xdot_max_err_rel", "release_time_s", "engage_time_s",
              "t1_s", "t2_s", "drift_max_m", "wall_time_s", "step_s", "cycles")


def with_pitch_params(r: Result, path: str | Path | None) -> Result:
    """``r`` with a parameter file's values over its own; only the ``[pitch]`` table may change
    (anything else would change the optimal cycle being replayed): ParameterError otherwise."""
    if path is None:
        return r
    p = load_params(path, base=r.params)
    if ocp_json(p) != ocp_json(r.params):
        raise ParameterError(f"parameter file {path}: with --pitch only [pitch] values may change "
                             "(the others define the optimal cycle; solve it again with ocp.solve)")
    return replace(r, params=p)


def _lift_intervals(rp: Replay) -> list[tuple[float, float | None]]:
    """(lift, touchdown) times [s] of the casters; touchdown None if they stay lifted."""
    out, start = [], (0.0 if not rp.series["caster_contact"][0] else None)
    for e in rp.caster_events:
        if e.kind == "lift" and start is None:
            start = e.t_est
        elif e.kind == "touchdown" and start is not None:
            out.append((start, e.t_est))
            start = None
    if start is not None:
        out.append((start, None))
    return out


def energy_residual(rp: Replay, level: dict) -> float:
    """(W_muscle + W_rolling + W_damping - E_lift - dT - dV) / W_muscle [-] of a pitch replay: V
    with gravity and the caster spring while in contact, W_damping the caster damper's work,
    E_lift the spring energy a lift discards (the contact lets go when N = 0, which with damping
    happens while the tyre is still compressed); W_muscle, W_rolling as ``level``
    (exuchair.replay.metrics) integrates them."""
    m, on = rp.model, rp.series["caster_contact"]
    gap, rate = m.caster_gap(rp.q, rp.qd)
    k, d = m.params.pitch.caster_stiffness, m.params.pitch.caster_damping
    w_damp = float(np.trapezoid(np.where(on, -d * rate**2, 0.0), rp.t))
    lifts = on[:-1] & ~on[1:]
    e_lift = float(np.sum(0.5 * k * gap[:-1][lifts] ** 2))
    T, V = m.energies(rp.q, rp.qd, on)
    w = level["muscle_work_J"]
    balance = w + level["rolling_work_J"] + w_damp - e_lift - (T[-1] - T[0]) - (V[-1] - V[0])
    return balance / max(abs(w), 1e-12)


def pitch_metrics(r: Result, rp: Replay, level: dict, model_margin: bool = True) -> dict:
    """Caster, pitch and stability numbers of a pitch replay ``rp`` of ``r``; ``level`` is
    exuchair.replay.metrics(r, rp) (the deviations from the OCP). Forces [N], times [s],
    angles [deg]; the static values are those of the user at rest holding the lever at gamma(0)
    (exuchair.pitch_statics), ``model_margin`` adds the model's own tipping slope (HeldChair)."""
    p, gamma0 = r.params, float(r.gamma[0])
    st = statics(p, gamma0, math.radians(r.slope_deg))
    s = rp.series
    force, pitch = s["caster_force"], s["pitch"]
    i = int(np.argmin(force))
    lifts = _lift_intervals(rp)
    end = float(rp.t[-1])
    lifted = sum((b if b is not None else end) - a for a, b in lifts)
    tipped = rp.model.tipped_at
    out = {
        "caster_static_N": float(st.caster), "rear_static_N": float(st.rear),
        "caster_min_N": float(force[i]),
        "caster_min_share": float(force[i] / st.caster) if st.caster > 0 else None,
        "caster_min_time_s": float(rp.t[i]), "caster_max_N": float(force.max()),
        "lifts": bool(lifts), "lift_time_s": lifts[0][0] if lifts else None,
        "touchdown_time_s": lifts[0][1] if lifts else None, "lift_count": len(lifts),
        "lift_duration_s": float(lifted), "lift_share": float(lifted / (rp.cycles * r.t2)),
        "tipped_over_time_s": None if tipped is None else float(tipped),
        "peak_pitch_deg": float(np.degrees(pitch.max())), "static_pitch_deg": float(np.degrees(st.pitch)),
        "rear_min_N": float(s["rear_force"].min()),
        "static_margin_deg": math.degrees(tipping_slope(p, gamma0)),
        "static_margin_model_deg": (math.degrees(HeldChair(p, r.gear, gamma0).tipping_slope())
                                    if model_margin else None),
        "energy_residual_rel": float(energy_residual(rp, level)),
    }
    out.update({k: level[k] for k in LEVEL_KEYS})
    return out


def _t(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f} s"


def pitch_summary_text(r: Result, m: dict) -> str:
    """Human-readable summary of pitch_metrics ``m``."""
    share = "" if m["caster_min_share"] is None else f" = {m['caster_min_share']:.2f} of static"
    if m["lifts"]:
        lift = (f"yes: first at {_t(m['lift_time_s'])}, down again at {_t(m['touchdown_time_s'])}; "
                f"{m['lift_count']} lift(s), lifted {m['lift_duration_s']:.3f} s = "
                f"{100 * m['lift_share']:.0f} % of the time")
    else:
        lift = "no"
    tip = "no" if m["tipped_over_time_s"] is None else (
        f"YES at {_t(m['tipped_over_time_s'])} (pitched back beyond the limit: replay ended there)")
    model = "" if m["static_margin_model_deg"] is None else f", model {m['static_margin_model_deg']:.3f} deg"
    lines = [
        f"Pitch replay of {r.config}, gear {r.gear:g}, {r.speed:g} m/s, slope {r.slope_deg:g} deg "
        f"({m['cycles']} cycle(s), h = {m['step_s']:g} s): chair free to pitch on rear wheels and casters",
        f"  at rest          casters {m['caster_static_N']:.1f} N, rear wheels {m['rear_static_N']:.1f} N "
        f"(lever held at gamma(0), slope {r.slope_deg:g} deg)",
        f"  caster force     min {m['caster_min_N']:.1f} N{share} at {_t(m['caster_min_time_s'])}, "
        f"max {m['caster_max_N']:.1f} N",
        f"  casters lift     {lift}",
        f"  tips over        {tip}",
        f"  peak pitch       {m['peak_pitch_deg']:+.3f} deg "
        f"(nose up positive; at rest {m['static_pitch_deg']:+.3f})",
        f"  rear wheels      min normal force {m['rear_min_N']:.1f} N",
        f"  static margin    {m['static_margin_deg']:.3f} deg analytic{model} "
        "(slope at which the casters unload at rest)",
        f"  vs level OCP     gamma max {m['gamma_max_err_rad']:.2e} rad, "
        f"x_dot max {m['xdot_max_err_mps']:.2e} m/s "
        f"({100 * m['xdot_max_err_rel']:.2f} % of mean speed)",
        f"  clutch           release {_t(m['release_time_s'])} (t1 {m['t1_s']:.3f} s), "
        f"engage {_t(m['engage_time_s'])} (t2 {m['t2_s']:.3f} s)",
        f"  energy residual  {m['energy_residual_rel']:+.2e} of the muscle work (caster damping included); "
        f"drift {m['drift_max_m']:.1e} m",
        f"  wall time        {m['wall_time_s']:.3f} s",
    ]
    return "\n".join(lines)


def pitch_json(m: dict) -> str:
    """One JSON object of the key pitch metrics."""
    return json.dumps({k: m[k] for k in PITCH_JSON_KEYS})


def pitch_figure(r: Result, rp: Replay, m: dict) -> Figure:
    """Pitch angle, caster and rear normal forces, and gamma against the OCP's nodes."""
    from matplotlib.figure import Figure  # matplotlib only where a figure is drawn (start-up)

    fig = Figure(figsize=(7.5, 8.5))
    axs = fig.subplots(4, 1, sharex=True)
    s = rp.series
    tk = np.concatenate([r.t + k * r.t2 for k in range(rp.cycles)])
    axs[0].plot(rp.t, np.degrees(s["pitch"]), color="C3")
    axs[0].set_ylabel("pitch [deg]\n(nose up +)")
    axs[1].plot(rp.t, s["caster_force"], color="C1")
    axs[1].axhline(m["caster_static_N"], color="0.5", ls="--", lw=0.8, label="at rest")
    axs[1].set_ylabel("caster force [N]")
    axs[1].legend(fontsize=8)
    axs[2].plot(rp.t, s["rear_force"], color="C2")
    axs[2].set_ylabel("rear wheels [N]")
    axs[3].plot(tk, np.degrees(np.tile(r.gamma, rp.cycles)), "o", ms=3, color="C0", label="OCP nodes")
    axs[3].plot(rp.t, np.degrees(rp.gamma), color="C3", lw=1.2, label="pitch replay")
    axs[3].set_ylabel("lever angle [deg]")
    axs[3].legend(fontsize=8)
    axs[3].set_xlabel("time [s]")
    for ax in axs:
        for a, b in _lift_intervals(rp):
            ax.axvspan(a, rp.t[-1] if b is None else b, color="C1", alpha=0.12, lw=0)
    fig.suptitle(f"{r.config}, i_r {r.gear:g}, {r.speed:g} m/s, slope {r.slope_deg:g} deg "
                 "(shaded: casters lifted)")
    fig.tight_layout()
    return fig


def write_pitch_report(r: Result, rp: Replay, m: dict, out_dir: str | Path) -> Path:
    """DIR/REPORT.md with the summary and pitch.png, written together atomically; returns its path."""
    out = check_output_dir(out_dir, "report folder")
    png = figure_png(pitch_figure(r, rp, m), dpi=110)
    table = "\n".join(f"| {k} | {v if not isinstance(v, float) else f'{v:.4g}'} |" for k, v in m.items())
    text = (f"# Pitch replay: {r.config}, gear {r.gear:g}, {r.speed:g} m/s, slope {r.slope_deg:g} deg\n\n"
            f"```\n{pitch_summary_text(r, m)}\n```\n\n![pitch, caster force, lever angle](pitch.png)\n\n"
            f"| metric | value |\n| --- | --- |\n{table}\n")
    path = out / "REPORT.md"
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_many({out / "pitch.png": png, path: text.encode()})
    return path
