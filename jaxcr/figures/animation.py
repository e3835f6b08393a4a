"""An animation of one plan: the backbone moving around the target, step by step."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.figure import Figure

from jaxcr import results
from jaxcr.figures import draw


class PlanFrames(NamedTuple):
    """The figure of ``animate_plan`` and its frames: ``update(k)`` draws frame ``k``
    (``0 <= k < n``) of the recorded ``steps``."""

    fig: Figure
    update: Callable[[int], list]
    n: int
    steps: np.ndarray


@draw.default_style
def plan_frames(robot, traj, target, title: str = "", max_frames: int = 60) -> PlanFrames:
    """What ``animate_plan`` draws, frame by frame (see there).

    Artist gids: ``anim:c0:seg<j>`` (the start, dashed), ``anim:now:seg<j>`` (the frame's
    backbone) and ``anim:target:expanded|solid|axis`` (the target; where it moves,
    redrawn at each frame's pose, ``draw.moving_poses``).
    """
    traj = traj.sort_values("step", kind="stable")
    qs = traj[results.q_columns(robot.n_segments)].to_numpy(dtype=np.float64)
    steps = traj["step"].to_numpy()
    idx = np.unique(np.linspace(0, len(steps) - 1, min(max_frames, len(steps))).astype(int))
    bb = draw.backbone_points(robot, qs[idx])
    r_cr = float(robot.r_cr)
    poses = draw.moving_poses(traj)
    targets = None if poses is None else [draw.posed(target, poses[i]) for i in idx]
    fig = draw.figure((6.4, 6.0))
    ax = fig.add_subplot(projection="3d")
    span = draw.draw_target_3d(ax, target if targets is None else targets[0], r_cr,
                               gid="anim:target")
    if targets is not None:  # the view stays fixed: framed on every frame's target
        span = np.concatenate([span] + [draw.target_points(t, r_cr) for t in targets[1:]])
    draw.draw_robot_3d(ax, robot, bb[0], "anim:c0", lw=1.0, ls="--", alpha=0.5)
    lines = draw.draw_robot_3d(ax, robot, bb[0], "anim:now", lw=2.4)
    draw.set_equal_3d(ax, np.concatenate([span, bb.reshape(-1, 3)]))
    gap = traj["gap"].to_numpy(dtype=float)[idx]
    clearance = traj["clearance"].to_numpy(dtype=float)[idx]
    status = traj["status"].astype(str).to_numpy()[idx]
    times = traj["time"].to_numpy(dtype=float)[idx] if "time" in traj else None
    drawn = [0]  # the frame whose target pose is drawn

    def update(k: int):
        if targets is not None and drawn[0] != k:
            for artist in [a for a in (*ax.collections, *ax.lines)
                           if str(a.get_gid()).startswith("anim:target:")]:
                artist.remove()
            draw.draw_target_3d(ax, targets[k], r_cr, gid="anim:target")
            drawn[0] = k
        for line, sl in zip(lines, draw.segment_slices(robot)):
            p = bb[k][sl]
            line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        when = "" if times is None else f", t = {times[k]:.2f} s"
        ax.set_title(f"{title}\nstep {int(steps[idx[k]])}{when}: {status[k]}, "
                     f"gap {gap[k]:.3f} m, clearance {clearance[k]:+.3f} m", fontsize=9)
        return lines

    return PlanFrames(fig, update, len(idx), steps[idx])


@draw.default_style
def animate_plan(robot, traj, target, path: str | Path, title: str = "",
                 max_frames: int = 60, fps: int = 12, dpi: int = 80) -> Path:
    """Write a GIF of one plan (``trajectories.parquet`` rows of one (variant, round)).

    Each frame draws the backbone (one colour per segment) at a recorded step, with the
    target (dark grey) and the target expanded by ``r_CR`` (light grey) and the step's
    time (where the rows have ``time``), gap and clearance in the title; at most
    ``max_frames`` evenly spaced steps (the first and the last always). Where the rows
    record a moving target (``draw.moving_poses``: ``target_x..z``, ``axis_x..z`` that
    change), the target is drawn where it is at each frame's time; otherwise it is
    ``target`` (the runs row's, at t = 0) throughout. All in the servicer's base frame.
    The 3-D view is framed on the robot and the target (every frame's) with equal scales
    (``draw.set_equal_3d``). Returns the written path.
    """
    frames = plan_frames(robot, traj, target, title, max_frames)
    anim = FuncAnimation(frames.fig, frames.update, frames=frames.n, blit=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    return path
