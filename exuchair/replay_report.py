"""The replay's report: the human-readable summary of exuchair.replay.metrics and the Markdown
report with its figures (exuchair.replay_figures), written atomically into a checked folder."""

from __future__ import annotations

from pathlib import Path

from exuchair.fileio import atomic_write_many, check_output_dir, figure_png
from exuchair.replay_series import Replay
from exuchair.result import Result


def summary_text(r: Result, m: dict) -> str:
    """Human-readable validation summary."""

    def fmt(v, unit="s"):
        return "none" if v is None else f"{v:.4f} {unit}"

    def dt(a, b):
        return (
            "" if a is None else f"  (diff {1e3 * (a - b):+.2f} ms = {100 * (a - b) / r.t2:+.2f} % of cycle)"
        )

    lines = [
        f"Exudyn replay of {r.config}, gear {r.gear:g}, {r.speed:g} m/s, slope {r.slope_deg:g} deg "
        f"({m['cycles']} cycle(s), h = {m['step_s']:g} s)",
        f"  gamma error      max {m['gamma_max_err_rad']:.3e} rad   rms {m['gamma_rms_err_rad']:.3e} rad",
        f"  gamma_dot error  max {m['gamma_dot_max_err_radps']:.3e} rad/s "
        f"rms {m['gamma_dot_rms_err_radps']:.3e} rad/s",
        f"  x_dot error      max {m['xdot_max_err_mps']:.3e} m/s   rms {m['xdot_rms_err_mps']:.3e} m/s"
        f"   ({100 * m['xdot_max_err_rel']:.3f} % of mean speed)",
        f"  clutch release   {fmt(m['release_time_s'])}  vs t1 = {r.t1:.4f} s{dt(m['release_time_s'], r.t1)}",
        f"  clutch engage    {fmt(m['engage_time_s'])}  vs t2 = {r.t2:.4f} s{dt(m['engage_time_s'], r.t2)}",
        f"  clutch events    {m['clutch_events']} in {m['cycles']} cycle(s) (2 per cycle expected)",
        f"  constraint drift max {m['drift_max_m']:.3e} m",
        f"  periodicity      {m['periodicity_err']:.3e}  (dgamma {m['periodicity_gamma_rad']:+.2e} rad, "
        f"dgamma_dot {m['periodicity_gamma_dot_radps']:+.2e} rad/s, "
        f"dx_dot {m['periodicity_xdot_mps']:+.2e} m/s)",
        f"  energy residual  {m['energy_residual_rel']:+.3e} of muscle work {m['muscle_work_J']:.3f} J "
        f"(rolling {m['rolling_work_J']:.3f} J)",
        f"  peak forces      hand {m['hand_force_max_N']:.1f} N, elbow {m['elbow_force_max_N']:.1f} N, "
        f"shoulder {m['shoulder_force_max_N']:.1f} N",
        f"  wall time        {m['wall_time_s']:.3f} s (Exudyn solve {m['solve_time_s']:.3f} s)",
    ]
    c = r.params.chair
    if c.eom_radius != c.wheel_radius:  # e.g. preset paper: not a cycle of one mechanical system
        lines.append(f"  note             the equations move the chair on R_w = {c.eom_radius:g} m, the "
                     f"OCP's transitions on {c.wheel_radius:g} m: the chair runs ahead by the "
                     "difference x i_r gamma_dot")
    return "\n".join(lines)


# ---------------------------------------------------------------------- report


def write_report(r: Result, rp: Replay, m: dict, out_dir: str | Path, title: str | None = None,
                 extra: tuple[str, dict[str, bytes]] = ("", {})) -> Path:
    """Markdown report with PNG overlays (OCP vs Exudyn) and the metric table, then ``extra``
    (Markdown and its PNG files by name, e.g. the shoulder-load section), all written together;
    returns its path."""
    out = check_output_dir(out_dir, "report folder")
    from exuchair.replay_figures import forces_figure, overlay_figure  # matplotlib: only for reports

    figures = {out / "overlay.png": figure_png(overlay_figure(r, rp), dpi=110),
               out / "forces.png": figure_png(forces_figure(r, rp), dpi=110),
               **{out / name: png for name, png in extra[1].items()}}
    rows = [(k, m[k]) for k in m]
    table = "\n".join(f"| {k} | {_cell(v)} |" for k, v in rows)
    title = title or f"Exudyn replay: {r.config}, gear {r.gear:g}, {r.speed:g} m/s, slope {r.slope_deg:g} deg"
    text = f"""# {title}

OCP status: {r.status}, objective {r.objective:.6g}, t1 = {r.t1:.4f} s, t2 = {r.t2:.4f} s.
Replay: {rp.cycles} cycle(s) open loop, step h = {rp.step:g} s, clutch decided by the physics.

```
{summary_text(r, m)}
```

![OCP vs Exudyn: lever angle and speed, chair speed, clutch state, activations](overlay.png)

Joint forces (beyond the paper): the hand-lever interaction force and the elbow and shoulder
reaction forces over the cycle, chair frame (x forward, y up), both sides together.

![joint forces](forces.png)

| metric | value |
| --- | --- |
{table}
{extra[0]}"""
    path = out / "REPORT.md"
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_many({**figures, path: text.encode()})
    return path


def _cell(v) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
