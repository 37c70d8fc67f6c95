"""Drawing data and headless rendering of the teaching demos (``python -m exuchair.demo``).

Two layers, kept apart so a test can check the first without looking at pixels:

* **data** (pure numpy): ``frames_from_replay`` samples an Exudyn replay (exuchair.replay) at
  the frame times and returns every segment's end points as the *bodies themselves* place them
  (upper arm, forearm, lever, chassis points, wheel centre and angle), the clutch state decided
  by the physics, the OCP phase and the speeds of the live strip; ``fourbar_poses`` does the
  same for the static four-bar explainer from exuchair.kinematics.
* **rendering** (matplotlib Agg + Pillow): ``AnimationFigure`` draws one frame of ``Frames``,
  ``write_gif``/``write_mp4`` stream the frames to a file (atomically), ``fourbar_figure``
  draws the explainer.

Coordinates are SI [m, s, rad] in the chair frame of SPEC (x forward, y up, origin at the
shoulder at the chair's starting position); the animation's camera follows the chair, so the
ground marks move backwards while the chair stays in view.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from exuchair.fileio import atomic_write_bytes
from exuchair.kinematics import fourbar
from exuchair.params import Params

if TYPE_CHECKING:
    from exuchair.replay import Replay
    from exuchair.result import Result

# Colours: clutch engaged / free (colour-blind safe pair), links, joints.
ENGAGED = "#d95f02"
FREE = "#1b9e77"
ARM = "#1f78b4"
FOREARM = "#984ea3"
JOINT = "#222222"
CHAIR = "#8c8c8c"

SEGMENTS = ("upper_arm", "forearm", "lever")
JOINTS = ("shoulder", "elbow", "hand", "pivot", "axle")


# ---------------------------------------------------------------------- data: the animation


@dataclass(frozen=True)
class Frames:
    """Per-frame drawing data of an animation (F frames).

    ``segments[name]`` has shape (F, 2, 2): the proximal and distal end [m] of upper arm
    (shoulder -> elbow), forearm (elbow -> grip) and lever (pivot -> grip), each computed from
    that body's own coordinates. ``chassis[name]`` (F, 2) are the chassis' points of the shoulder,
    pivot and axle joints; ``joints[name]`` (F, 2) the five joint positions as drawn. ``index``
    is the replay sample shown in each frame (the nearest stored step, so no interpolation
    can open a joint). ``strip_*`` are the full-resolution series of the speed strip [s, rad/s].
    """

    t: np.ndarray  # (F,) frame times [s]
    t_sample: np.ndarray  # (F,) time of the replay sample shown [s]
    index: np.ndarray  # (F,) replay sample indices
    segments: dict[str, np.ndarray]
    chassis: dict[str, np.ndarray]
    joints: dict[str, np.ndarray]
    x_chair: np.ndarray  # (F,) chair position x [m]
    wheel_center: np.ndarray  # (F, 2) [m]
    wheel_angle: np.ndarray  # (F,) wheel rotation, counter-clockwise positive [rad]
    engaged: np.ndarray  # (F,) bool, clutch state of the Exudyn replay
    phase: np.ndarray  # (F,) OCP phase of the cycle time (1 propulsion, 2 recovery)
    cycle: np.ndarray  # (F,) cycle number, from 1
    lever_speed: np.ndarray  # (F,) i_r gamma_dot [rad/s], the lever speed seen at the wheel
    wheel_speed: np.ndarray  # (F,) omega_w = x_dot / R_w, forward positive [rad/s]
    strip_t: np.ndarray
    strip_lever: np.ndarray
    strip_wheel: np.ndarray
    strip_engaged: np.ndarray
    fps: float
    cycles: int
    t1: float  # [s]
    t2: float  # [s]
    wheel_radius: float  # [m]
    handrim_radius: float  # [m]
    gear: float  # [-]
    title: str

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Playing time [s] at ``fps``."""
        return self.n_frames / self.fps


def frame_times(t_end: float, fps: float) -> np.ndarray:
    """Frame times k / fps [s] covering [0, t_end) (t_end [s], fps [1/s])."""
    n = int(np.floor(t_end * fps + 1e-9))
    return np.arange(max(n, 1)) / fps


def nearest_samples(t_stored: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the stored time nearest to each t (t_stored ascending) [s]."""
    j = np.clip(np.searchsorted(t_stored, t), 1, t_stored.size - 1)
    left_closer = (t - t_stored[j - 1]) <= (t_stored[j] - t)
    return np.where(left_closer, j - 1, j)


def frames_from_replay(r: Result, rp: Replay, fps: float = 25.0, cycles: int | None = None,
                       title: str = "") -> Frames:
    """Drawing data of the replay ``rp`` (exuchair.replay.Replay) of result ``r``
    (exuchair.result.Result) at ``fps`` frames per second over ``cycles`` cycles (default: all
    replayed)."""
    cycles = rp.cycles if cycles is None else int(cycles)
    t_end = min(cycles * r.t2, float(rp.t[-1]))
    t = frame_times(t_end, fps)
    idx = nearest_samples(rp.t, t)
    q = rp.q[idx]
    jp = rp.model.joint_positions(q)  # joint -> (point on body 0, point on body 1), see exudyn_model
    # Exudyn marker pairs: shoulder (upper_arm, chassis), elbow (forearm, upper_arm),
    # hand (lever, forearm), pivot (lever, chassis), axle (wheel, chassis).
    segments = {
        "upper_arm": np.stack([jp["shoulder"][0], jp["elbow"][1]], axis=1),
        "forearm": np.stack([jp["elbow"][0], jp["hand"][1]], axis=1),
        "lever": np.stack([jp["pivot"][0], jp["hand"][0]], axis=1),
    }
    chassis = {"shoulder": jp["shoulder"][1], "pivot": jp["pivot"][1], "axle": jp["axle"][1]}
    joints = {
        "shoulder": segments["upper_arm"][:, 0],
        "elbow": segments["upper_arm"][:, 1],
        "hand": segments["lever"][:, 1],
        "pivot": segments["lever"][:, 0],
        "axle": jp["axle"][0],
    }
    p = r.params
    R = p.chair.wheel_radius
    wheel_omega = -rp.qd[:, 5]  # the wheel's theta is counter-clockwise; forward roll is clockwise
    lever = r.gear * rp.gamma_dot  # Eq. 1: the wheel speed the lever would impose if engaged
    tau = np.mod(t, r.t2)
    return Frames(
        t=t,
        t_sample=rp.t[idx],
        index=idx,
        segments=segments,
        chassis=chassis,
        joints=joints,
        x_chair=q[:, 0].copy(),
        wheel_center=jp["axle"][0],
        wheel_angle=q[:, 5].copy(),
        engaged=rp.engaged[idx].copy(),
        phase=np.where(tau < r.t1, 1, 2),
        cycle=(np.floor(t / r.t2 + 1e-12) + 1).astype(int),
        lever_speed=lever[idx],
        wheel_speed=wheel_omega[idx],
        strip_t=rp.t,
        strip_lever=lever,
        strip_wheel=wheel_omega,
        strip_engaged=rp.engaged,
        fps=float(fps),
        cycles=cycles,
        t1=float(r.t1),
        t2=float(r.t2),
        wheel_radius=R,
        handrim_radius=p.chair.handrim_radius,
        gear=float(r.gear),
        title=title,
    )


def joint_gaps(f: Frames) -> dict[str, float]:
    """Largest distance [m] over all frames between the drawn ends that share a joint."""
    s, c = f.segments, f.chassis

    def gap(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.max(np.linalg.norm(a - b, axis=-1)))

    return {
        "shoulder": gap(s["upper_arm"][:, 0], c["shoulder"]),
        "elbow": gap(s["upper_arm"][:, 1], s["forearm"][:, 0]),
        "hand": gap(s["forearm"][:, 1], s["lever"][:, 1]),
        "pivot": gap(s["lever"][:, 0], c["pivot"]),
        "axle": gap(f.wheel_center, c["axle"]),
    }


# ---------------------------------------------------------------------- data: the four-bar explainer


@dataclass(frozen=True)
class FourBarData:
    """The chain over a lever-angle sweep and at a few drawn poses (angles [rad], points [m])."""

    gamma: np.ndarray  # (n,) sweep where the chain closes
    alpha: np.ndarray
    beta: np.ndarray
    dalpha: np.ndarray  # d alpha / d gamma [-]
    dbeta: np.ndarray  # d beta / d gamma [-]
    feasible: tuple[float, float]  # Eq. 23 interval [rad]
    pose_gamma: np.ndarray  # (k,) drawn lever angles
    poses: dict[str, np.ndarray]  # point name -> (k, 2), exuchair.kinematics.chain_points names
    alpha_range: tuple[float, float]  # shoulder limits [rad]
    beta_range: tuple[float, float]  # elbow limits [rad]


def fourbar_poses(p: Params, n_poses: int = 5, margin: float = np.radians(25.0), n: int = 401) -> FourBarData:
    """Sweep of the chain of ``p`` over its feasible interval widened by ``margin`` [rad] (where it
    closes) and ``n_poses`` poses evenly spread over the feasible interval."""
    fb = fourbar(p)
    lo, hi = fb.feasible_interval()
    sweep = np.linspace(lo - margin, hi + margin, n)
    sweep = sweep[fb.closes(sweep)]
    ang = fb.angles(sweep)
    pose_gamma = np.linspace(lo, hi, n_poses)
    return FourBarData(
        gamma=sweep,
        alpha=ang["alpha"],
        beta=ang["beta"],
        dalpha=ang["dalpha"],
        dbeta=ang["dbeta"],
        feasible=(lo, hi),
        pose_gamma=pose_gamma,
        poses=fb.points(pose_gamma),
        alpha_range=p.bounds.alpha_range,
        beta_range=p.bounds.beta_range,
    )


# ---------------------------------------------------------------------- rendering helpers


def _use_agg():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def chair_outline(p: Params) -> list[np.ndarray]:
    """Schematic chair polylines [m] in the chair frame (shoulder at the origin): backrest and
    seat, the frame tube to the axle and the lever pivot, the caster fork. Only for drawing;
    the model's chassis is a rigid body with the shoulder, axle and pivot points."""
    ax, ay = p.chair.axle_x, p.chair.axle_y
    R = p.chair.wheel_radius
    g = fourbar(p).geometry
    seat_y = ay + 0.18
    ground = ay - R
    caster = (ax + 0.45, ground + 0.08)
    back = np.array([[-0.14, -0.18], [-0.14, seat_y], [ax + 0.38, seat_y]])
    tube = np.array([[ax - 0.06, seat_y], [ax, ay], [g.pivot[0], g.pivot[1]]])
    fork = np.array([[ax + 0.38, seat_y], [caster[0], caster[1]]])
    return [back, tube, fork]


def _circle(center: tuple[float, float], radius: float, n: int = 60) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n)
    return np.stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)], axis=1)


# ---------------------------------------------------------------------- the animation figure


class AnimationFigure:
    """One matplotlib figure (Agg) whose artists are updated per frame; ``rgb(i)`` renders frame i.

    Top: the mechanism in a camera that follows the chair; bottom: the live strip of
    i_r gamma_dot against the wheel speed with the engaged intervals shaded.
    """

    def __init__(self, f: Frames, p: Params, width_px: int = 640, height_px: int = 560, dpi: int = 80):
        plt = _use_agg()
        self.f, self.p = f, p
        self.fig = fig = plt.figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
        gs = fig.add_gridspec(2, 1, height_ratios=[3.0, 1.25], hspace=0.28, left=0.11, right=0.97,
                              top=0.90, bottom=0.09)
        self.ax = ax = fig.add_subplot(gs[0])
        self.strip = st = fig.add_subplot(gs[1])
        R = f.wheel_radius
        axle = f.chassis["axle"][0] - np.array([f.x_chair[0], 0.0])
        ground = axle[1] - R
        # view limits from every drawn point relative to the chair
        pts = [f.segments[s][:, k] - np.stack([f.x_chair, 0 * f.x_chair], axis=1)
               for s in SEGMENTS for k in (0, 1)]
        allp = np.concatenate(pts + [_circle(tuple(axle), R)] + chair_outline(p))
        x0, x1 = allp[:, 0].min() - 0.12, allp[:, 0].max() + 0.12
        y0, y1 = ground - 0.06, max(allp[:, 1].max(), 0.3) + 0.06
        box = ax.get_window_extent()  # widen x to fill the panel at equal aspect: more ground in view
        half = 0.5 * max(x1 - x0, (y1 - y0) * box.width / box.height)
        x0, x1 = 0.5 * (x0 + x1) - half, 0.5 * (x0 + x1) + half
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m] (camera follows the chair; ground marks every 0.25 m)")
        ax.set_ylabel("y [m]")
        self.x_view = (x0, x1)
        self.ground = ground
        ax.axhline(ground, color="k", lw=1.2)
        (self.ticks,) = ax.plot([], [], "|", color="k", ms=10, mew=1.2)
        # static in the chair frame: trunk, head, chair, wheel rim
        ax.plot([0.0, -0.06], [0.0, axle[1] + 0.18], color="#c9b79c", lw=9, solid_capstyle="round", zorder=1)
        ax.add_patch(_patch_circle((-0.01, 0.19), 0.10, "#c9b79c"))
        for line in chair_outline(p):
            ax.plot(line[:, 0], line[:, 1], color=CHAIR, lw=3, zorder=2, solid_capstyle="round")
        caster = chair_outline(p)[2][-1]
        cc = _circle((caster[0], caster[1]), 0.08)
        ax.plot(cc[:, 0], cc[:, 1], color=CHAIR, lw=2, zorder=2)
        rim = _circle(tuple(axle), R)
        ax.plot(rim[:, 0], rim[:, 1], color="k", lw=2.2, zorder=3)
        hr = _circle(tuple(axle), f.handrim_radius)
        ax.plot(hr[:, 0], hr[:, 1], color="0.6", lw=0.8, zorder=3)
        # moving artists
        (self.spokes,) = ax.plot([], [], color="0.35", lw=1.2, zorder=3)
        (self.marker,) = ax.plot([], [], "o", color="#e7298a", ms=7, zorder=4)
        (self.upper_arm,) = ax.plot([], [], color=ARM, lw=6, solid_capstyle="round", zorder=5)
        (self.forearm,) = ax.plot([], [], color=FOREARM, lw=5, solid_capstyle="round", zorder=5)
        (self.lever,) = ax.plot([], [], color=ENGAGED, lw=5, solid_capstyle="round", zorder=6)
        (self.joint_dots,) = ax.plot([], [], "o", color="white", mec=JOINT, mew=1.6, ms=7, zorder=7)
        (self.ratchet,) = ax.plot([], [], "s", ms=11, color=ENGAGED, mec="k", zorder=4)
        self.clutch_text = ax.text(0.98, 0.95, "", transform=ax.transAxes, fontsize=11, weight="bold",
                                   va="top", ha="right")
        self.caption = fig.text(0.5, 0.955, "", ha="center", va="center", fontsize=11)
        fig.text(0.5, 0.915, f.title, ha="center", va="center", fontsize=9, color="0.3")
        # strip
        t_end = f.t[-1] + 1.0 / f.fps
        st.set_xlim(0.0, t_end)
        sel = f.strip_t <= t_end
        vals = np.concatenate([f.strip_lever[sel], f.strip_wheel[sel]])
        pad = 0.08 * (vals.max() - vals.min() + 1e-9)
        st.set_ylim(vals.min() - pad, vals.max() + pad)
        for a, b in _intervals(f.strip_t[sel], f.strip_engaged[sel]):
            st.axvspan(a, b, color=ENGAGED, alpha=0.13, lw=0)
        st.plot(f.strip_t[sel], f.strip_lever[sel], color="0.85", lw=1)
        st.plot(f.strip_t[sel], f.strip_wheel[sel], color="0.85", lw=1)
        (self.s_lever,) = st.plot([], [], color=ENGAGED, lw=1.8, label=r"$i_r\,\dot\gamma$ (lever)")
        (self.s_wheel,) = st.plot([], [], color="k", lw=1.4, label=r"$\omega_w$ (wheel)")
        self.cursor = st.axvline(0.0, color="0.3", lw=0.8)
        st.set_xlabel("time [s]   (shaded: clutch engaged)")
        st.set_ylabel("speed [rad/s]")
        st.legend(loc="lower right", fontsize=8, ncol=2, framealpha=0.8)
        self.sel = sel
        fig.canvas.draw()
        self.size = fig.canvas.get_width_height()

    def update(self, i: int) -> None:
        """Set every moving artist to frame i."""
        f = self.f
        dx = np.array([f.x_chair[i], 0.0])
        seg = {k: f.segments[k][i] - dx for k in SEGMENTS}
        self.upper_arm.set_data(seg["upper_arm"][:, 0], seg["upper_arm"][:, 1])
        self.forearm.set_data(seg["forearm"][:, 0], seg["forearm"][:, 1])
        self.lever.set_data(seg["lever"][:, 0], seg["lever"][:, 1])
        js = np.array([f.joints[j][i] - dx for j in JOINTS])
        self.joint_dots.set_data(js[:, 0], js[:, 1])
        c = f.wheel_center[i] - dx
        R = f.wheel_radius
        th = f.wheel_angle[i] + np.array([0.0, 0.5 * np.pi])  # two diameters: four spokes
        xs = np.ravel(np.stack([c[0] + R * np.cos(th), c[0] - R * np.cos(th), np.full(2, np.nan)], axis=1))
        ys = np.ravel(np.stack([c[1] + R * np.sin(th), c[1] - R * np.sin(th), np.full(2, np.nan)], axis=1))
        self.spokes.set_data(xs, ys)
        self.marker.set_data([c[0] + 0.85 * R * np.cos(th[0])], [c[1] + 0.85 * R * np.sin(th[0])])
        spacing = 0.25
        x0, x1 = self.x_view
        k0 = np.ceil((x0 + f.x_chair[i]) / spacing)
        k1 = np.floor((x1 + f.x_chair[i]) / spacing)
        tx = np.arange(k0, k1 + 1) * spacing - f.x_chair[i]
        self.ticks.set_data(tx, np.full(tx.size, self.ground))
        col = ENGAGED if f.engaged[i] else FREE
        self.lever.set_color(col)
        self.ratchet.set_color(col)
        pv = f.joints["pivot"][i] - dx
        self.ratchet.set_data([pv[0]], [pv[1]])
        self.clutch_text.set_text("clutch ENGAGED: lever drives wheel" if f.engaged[i]
                                  else "clutch free: lever returns, chair coasts")
        self.clutch_text.set_color(col)
        phase = "propulsion" if f.phase[i] == 1 else "recovery"
        self.caption.set_text(f"t = {f.t[i]:5.2f} s   cycle {f.cycle[i]}/{f.cycles}   "
                              f"OCP phase: {phase}   chair x = {f.x_chair[i]:4.2f} m")
        upto = f.strip_t <= f.t_sample[i]
        self.s_lever.set_data(f.strip_t[upto], f.strip_lever[upto])
        self.s_wheel.set_data(f.strip_t[upto], f.strip_wheel[upto])
        self.cursor.set_xdata([f.t[i], f.t[i]])

    def rgb(self, i: int) -> np.ndarray:
        """Frame i as an (H, W, 3) uint8 array."""
        self.update(i)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        """Release the figure."""
        import matplotlib.pyplot as plt

        plt.close(self.fig)


def _patch_circle(center, radius, color):
    from matplotlib.patches import Circle

    return Circle(center, radius, color=color, zorder=1)


def _intervals(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals [s] where ``flag`` is True (sample times t)."""
    out, start = [], None
    for k in range(t.size):
        if flag[k] and start is None:
            start = t[k]
        elif not flag[k] and start is not None:
            out.append((start, t[k]))
            start = None
    if start is not None:
        out.append((start, t[-1]))
    return out


# ---------------------------------------------------------------------- writers


def gif_delay_ms(fps: float) -> int:
    """GIF frame delay [ms]: GIF stores centiseconds, so the delay is 1/fps rounded to 10 ms."""
    return int(max(1, round(100.0 / fps)) * 10)


def gif_fps(fps: float) -> float:
    """The frame rate [1/s] a GIF can play for a requested ``fps`` (delays are multiples of 10 ms)."""
    return 1000.0 / gif_delay_ms(fps)


def render_frames(fig: AnimationFigure) -> Iterator[np.ndarray]:
    """Every frame of ``fig`` as RGB arrays."""
    for i in range(fig.f.n_frames):
        yield fig.rgb(i)


def write_gif(fig: AnimationFigure, path: str | Path, colors: int = 96) -> dict:
    """Render every frame and write an animated GIF (Pillow, one shared palette, loop forever)
    atomically; returns facts about the file (frames, delay [ms], size [bytes])."""
    from PIL import Image

    f = fig.f
    delay = gif_delay_ms(f.fps)
    # One palette for all frames, from frames across the animation (both clutch colours).
    picks = sorted({0, f.n_frames // 4, f.n_frames // 2, (3 * f.n_frames) // 4, f.n_frames - 1})
    sample = np.concatenate([fig.rgb(i) for i in picks], axis=0)
    pal = Image.fromarray(sample).quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
    frames = [Image.fromarray(rgb).quantize(palette=pal, dither=Image.Dither.NONE)
              for rgb in render_frames(fig)]
    with tempfile.TemporaryDirectory(prefix="exuchair-gif-") as tmp:
        out = Path(tmp) / "anim.gif"
        frames[0].save(out, save_all=True, append_images=frames[1:], duration=delay, loop=0,
                       optimize=False, disposal=1)
        data = out.read_bytes()
    atomic_write_bytes(path, data)
    return {"frames": len(frames), "delay_ms": delay, "bytes": len(data)}


def ffmpeg_executable() -> str | None:
    """Path of an ffmpeg binary (PATH, or the imageio-ffmpeg package), or None."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg  # type: ignore[import-not-found]

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # not installed or no binary for this platform
        return None


def write_mp4(fig: AnimationFigure, path: str | Path, ffmpeg: str) -> dict:
    """Render every frame, pipe raw RGB to ``ffmpeg`` (H.264, yuv420p) and move the file into
    place atomically; returns facts about the file."""
    f = fig.f
    w, h = fig.size
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".mp4", dir=path.parent)
    os.close(fd)
    cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", f"{f.fps:g}", "-i", "-", "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p",
           "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-movflags", "+faststart", tmp]
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        n = 0
        try:
            for rgb in render_frames(fig):
                proc.stdin.write(rgb.tobytes())
                n += 1
        finally:
            proc.stdin.close()
            err = proc.stderr.read().decode(errors="replace").strip()
            code = proc.wait()
        if code != 0:
            raise RuntimeError(f"ffmpeg failed: {err.splitlines()[-1] if err else f'exit status {code}'}")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return {"frames": n, "delay_ms": 1000.0 / f.fps, "bytes": path.stat().st_size}


# ---------------------------------------------------------------------- the four-bar explainer


def _draw_chain(ax, pts: dict[str, np.ndarray], k: int, color, lw: float = 2.5, alpha: float = 1.0) -> list:
    """Draw pose k of chain points (exuchair.kinematics names); returns the artists."""
    sh, el, ha, pv = (pts[n][k] for n in ("shoulder", "elbow", "hand", "pivot"))
    arts = ax.plot([sh[0], el[0], ha[0]], [sh[1], el[1], ha[1]], color=color, lw=lw, alpha=alpha,
                   solid_capstyle="round", zorder=4)
    arts += ax.plot([pv[0], ha[0]], [pv[1], ha[1]], color=color, lw=lw + 1.5, alpha=alpha,
                    solid_capstyle="round", zorder=4)
    arts += ax.plot([sh[0], el[0], ha[0], pv[0]], [sh[1], el[1], ha[1], pv[1]], "o", color="white",
                    mec=color, mew=1.4, ms=5, alpha=alpha, zorder=5)
    return arts


def fourbar_figure(p: Params, d: FourBarData, config: str, interactive: bool = False):
    """The explainer figure: chain poses (left), alpha, beta (top right) and the gains
    d alpha/d gamma, d beta/d gamma (bottom right). With ``interactive`` a gamma slider is added
    (the caller must have chosen an interactive backend). Returns the figure (and the slider)."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11.5, 6.0), dpi=100)
    gs = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0], left=0.06, right=0.98, top=0.90,
                          bottom=0.17 if interactive else 0.09, wspace=0.22, hspace=0.12)
    ax = fig.add_subplot(gs[:, 0])
    a1 = fig.add_subplot(gs[0, 1])
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    c = p.chair
    axle = (c.axle_x, c.axle_y)
    ground = c.axle_y - c.wheel_radius
    ax.axhline(ground, color="k", lw=1)
    ax.plot([0.0, -0.06], [0.0, c.axle_y + 0.18], color="#c9b79c", lw=9, solid_capstyle="round", zorder=1)
    ax.add_patch(_patch_circle((-0.01, 0.19), 0.10, "#c9b79c"))
    for line in chair_outline(p):
        ax.plot(line[:, 0], line[:, 1], color=CHAIR, lw=3, zorder=2)
    rim = _circle(axle, c.wheel_radius)
    ax.plot(rim[:, 0], rim[:, 1], color="k", lw=1.5, zorder=2)
    fb = fourbar(p)
    lo, hi = d.feasible
    path = fb.points(np.linspace(lo, hi, 100))
    ax.plot(path["hand"][:, 0], path["hand"][:, 1], ":", color="0.3", lw=1.2,
            label="hand path (Eq. 23 range)")
    ax.plot(path["elbow"][:, 0], path["elbow"][:, 1], "--", color="0.55", lw=1.0, label="elbow path")
    cmap = plt.get_cmap("viridis")
    colors = [cmap(v) for v in np.linspace(0.05, 0.9, d.pose_gamma.size)]
    if not interactive:
        for k, g in enumerate(d.pose_gamma):
            _draw_chain(ax, d.poses, k, colors[k])
            ax.plot([], [], color=colors[k], lw=3, label=f"gamma = {np.degrees(g):.1f} deg")
    ax.set_aspect("equal")
    ax.set_xlim(-0.35, max(0.95, float(path["hand"][:, 0].max()) + 0.15))
    ax.set_ylim(ground - 0.05, 0.35)
    ax.set_xlabel("x [m] (forward)")
    ax.set_ylabel("y [m] (up; origin at the shoulder)")
    ax.set_title("closed chain: shoulder - elbow - hand - lever pivot", fontsize=10)
    ax.legend(loc="upper right", fontsize=7.5, framealpha=0.85)

    gd = np.degrees(d.gamma)
    for a in (a1, a2):
        a.axvspan(np.degrees(lo), np.degrees(hi), color="0.93", lw=0)
        a.grid(alpha=0.3)
    a1.plot(gd, np.degrees(d.alpha), color=ARM, label=r"shoulder $\alpha$")
    a1.plot(gd, np.degrees(d.beta), color=FOREARM, ls="--", label=r"elbow $\beta$")
    for lim, col in ((d.alpha_range, ARM), (d.beta_range, FOREARM)):
        for v in lim:
            a1.axhline(np.degrees(v), color=col, lw=0.8, ls=":")
    a1.plot([], [], color="0.4", lw=0.8, ls=":", label="joint limits")
    a1.set_ylabel("joint angle [deg]")
    a1.legend(loc="best", fontsize=8)
    a1.set_title(f"{config}: joint angles and mechanical gains (grey: feasible range, Eq. 23)", fontsize=10)
    a2.plot(gd, d.dalpha, color=ARM, label=r"$d\alpha/d\gamma$")
    a2.plot(gd, d.dbeta, color=FOREARM, ls="--", label=r"$d\beta/d\gamma$")
    a2.axhline(0.0, color="k", lw=0.6)
    inside = (d.gamma >= lo) & (d.gamma <= hi)
    gains = np.concatenate([d.dalpha[inside], d.dbeta[inside]])
    span = gains.max() - gains.min()
    a2.set_ylim(gains.min() - 0.6 * span, gains.max() + 0.6 * span)  # the gains diverge where beta -> 0
    a2.text(0.02, 0.04, r"gains $\to\infty$ where the elbow straightens ($\beta \to 0$)",
            transform=a2.transAxes, ha="left", fontsize=8, color="0.3")
    a2.set_xlabel(r"lever angle $\gamma$ [deg] (from vertical, forward positive)")
    a2.set_ylabel("gain [-]")
    a2.legend(loc="upper left", fontsize=8)
    a1.tick_params(labelbottom=False)
    pa = fb.angles(d.pose_gamma)
    if not interactive:
        for k, g in enumerate(d.pose_gamma):
            gk = np.degrees(g)
            a1.plot([gk, gk], np.degrees([pa["alpha"][k], pa["beta"][k]]), "o", color=colors[k], ms=5)
            a2.plot([gk, gk], [pa["dalpha"][k], pa["dbeta"][k]], "o", color=colors[k], ms=5)
        return fig, None

    from matplotlib.widgets import Slider

    sax = fig.add_axes([0.12, 0.04, 0.76, 0.03])
    slider = Slider(sax, "gamma [deg]", np.degrees(lo), np.degrees(hi), valinit=np.degrees(0.5 * (lo + hi)))
    state: dict[str, list] = {"arts": []}
    v1, v2 = a1.axvline(0, color="k", lw=0.8), a2.axvline(0, color="k", lw=0.8)
    info = ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=9)

    def redraw(val: float) -> None:
        g = np.radians(val)
        for art in state["arts"]:
            art.remove()
        state["arts"] = _draw_chain(ax, fb.points(g), 0, ENGAGED)
        an = fb.angles(g)
        v1.set_xdata([val, val])
        v2.set_xdata([val, val])
        info.set_text(f"alpha = {np.degrees(an['alpha'][0]):.1f} deg, beta = {np.degrees(an['beta'][0]):.1f} "
                      f"deg, dalpha/dgamma = {an['dalpha'][0]:.2f}, dbeta/dgamma = {an['dbeta'][0]:.2f}")
        fig.canvas.draw_idle()

    slider.on_changed(redraw)
    redraw(slider.val)
    return fig, slider
