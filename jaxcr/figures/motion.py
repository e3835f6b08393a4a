"""Figures 12-15: one plan's motion, joint angles and final configuration."""

from __future__ import annotations

import math

import numpy as np

from jaxcr import results
from jaxcr.figures import draw
from jaxcr.params import Options

MOTION_ZOOM = 1.0  # 3-D panels of fig_motion: box zoom (> 1 clips the z label)
#: Motion figures ``make_all`` draws per variant (the first recorded rounds).
MAX_MOTION_ROUNDS = 4


def motion_stem(variant: str, round_: int) -> str:
    """File stem of a motion figure: ``fig_motion_<variant>_r<round>``."""
    return f"fig_motion_{draw.safe_name(variant)}_r{int(round_)}"


@draw.default_style
def fig_motion(robot, traj, target, every: int | None = None, options=None,
               title: str | None = None):
    """Figures 12-15 for one round: (a) motion process, (b) joint angles, (c) final.

    Args:
      robot: ``Robot``. traj: the rows of ``trajectories.parquet`` of one (variant,
        round): ``step``, ``q_1x..q_Sy`` (and optionally ``status``, ``gap``). target:
        ``Target`` (the axis sign does not matter for drawing). every: draw every k-th
        step in (a) (default: about 12 frames). options: ``Options`` (for ``n_grasp``:
        ``P_A``, the start of the grasping segments, is marked in (c)).

    Where the rows record a moving target (``draw.moving_poses``: ``target_x..z``,
    ``axis_x..z`` that change), panel (a) draws it at the start (the first row's pose)
    and its axis at each drawn step (thin red lines, gids ``target:step<k>:axis``) with
    the centre's path (dotted, gid ``target:path``), and panel (c) draws it where it is
    at the final step; otherwise both draw ``target`` (the runs row's, at t = 0). All in
    the servicer's base frame; with a ``time`` column the final step's time is in (c)'s
    title.

    Collisions are the physics' word, not the planner's: where a recorded step's
    ``clearance`` is negative the title says COLLIDES with the depth and step, and the
    links inside the target are drawn thick in ``draw.COLLISION_COLOR`` (exact
    ``contact.link_clearances``), in (c) at the final step (gids
    ``collision:final:link<i>``) and in (a) at the deepest step (``collision:step<k>:
    link<i>``).

    3-D panels have equal scale on their axes, the fixed camera ``VIEW``, and are framed
    on what they draw (panel a: the drawn frames and the target; c: the final
    configuration and the target). Backbone Line3D
    objects carry gids ``backbone:c0:seg<j>``, ``backbone:step<k>:seg<j>`` (panel a) and
    ``backbone:final:seg<j>`` (panel c); the target's artists ``target:a:...`` and
    ``target:c:...`` (``draw.draw_target_3d``).
    """
    options = Options() if options is None else options
    traj = traj.sort_values("step", kind="stable")
    qs = traj[results.q_columns(robot.n_segments)].to_numpy(dtype=np.float64)
    steps = traj["step"].to_numpy()
    n_t = len(steps)
    every = max(1, math.ceil((n_t - 1) / 12)) if every is None else max(1, int(every))
    frames = sorted(set(range(0, n_t, every)) | {n_t - 1})
    bb = draw.backbone_points(robot, qs)  # (T, M, 3)
    poses = draw.moving_poses(traj)
    start, final = ((target, target) if poses is None else
                    (draw.posed(target, poses[0]), draw.posed(target, poses[-1])))
    centre, axis, radius, length = draw.target_arrays(start)
    r_cr = float(robot.r_cr)
    end_time = float(traj["time"].iloc[-1]) if "time" in traj else float("nan")
    status = str(traj["status"].iloc[-1]) if "status" in traj else "?"
    gap = float(traj["gap"].iloc[-1]) if "gap" in traj else float("nan")

    fig = draw.figure((16.0, 5.8))
    gs = fig.add_gridspec(1, 3, width_ratios=(1.15, 1.0, 1.15))
    ax_a = fig.add_subplot(gs[0], projection="3d")
    ax_b = fig.add_subplot(gs[1])
    ax_c = fig.add_subplot(gs[2], projection="3d")

    span_a = draw.draw_target_3d(ax_a, start, r_cr, gid="target:a")
    span_c = draw.draw_target_3d(ax_c, final, r_cr, gid="target:c")
    if poses is not None:  # the moving target's axis at each drawn step, its centre's path
        for k in frames[1:]:
            c, n = poses[k, :3], poses[k, 3:] / max(np.linalg.norm(poses[k, 3:]), 1e-300)
            ends = np.stack([c - 0.6 * length * n, c + 0.6 * length * n])
            (ln,) = ax_a.plot(*ends.T, color=draw.AXIS_RED, lw=0.8, alpha=0.45)
            ln.set_gid(f"target:step{int(steps[k])}:axis")
            span_a = np.concatenate([span_a, ends])
        (ln,) = ax_a.plot(*poses[:, :3].T, color=draw.AXIS_RED, ls=":", lw=1.0)
        ln.set_gid("target:path")
    # each 3-D panel is framed on what it draws: the robot's drawn frames and the target
    limits_a = np.concatenate([bb[frames].reshape(-1, 3), span_a])
    limits_c = np.concatenate([bb[-1], span_c])

    draw.draw_robot_3d(ax_a, robot, bb[0], "backbone:c0", lw=3.0, ls="--")
    for k in frames[1:]:
        last = k == frames[-1]
        draw.draw_robot_3d(ax_a, robot, bb[k], f"backbone:step{int(steps[k])}",
                       lw=1.6 if last else 0.9, alpha=1.0 if last else 0.45)
    draw.set_equal_3d(ax_a, limits_a, zoom=MOTION_ZOOM)
    moving = "" if poses is None else ";\ntarget at the start, its axis at each drawn step"
    ax_a.set_title(f"(a) motion process (every {every} steps; C0 thick dashed{moving})",
                   fontsize=10)

    q_max = float(robot.q_max)
    for j in range(robot.n_segments):
        c = draw.seg_color(j)
        ax_b.plot(steps, qs[:, 2 * j], color=c, ls="--", lw=1.3, label=f"$q_{{{j + 1},x}}$")
        ax_b.plot(steps, qs[:, 2 * j + 1], color=c, ls="-", lw=1.3, label=f"$q_{{{j + 1},y}}$")
    ax_b.axhline(q_max, color="k", ls="--", lw=1.0, label=r"$\pm q_{max}$")
    ax_b.axhline(-q_max, color="k", ls="--", lw=1.0)
    ax_b.set_ylim(-1.15 * q_max, 1.15 * q_max)
    ax_b.set_xlim(steps[0], max(steps[-1], steps[0] + 1))
    ax_b.set_xlabel("step")
    ax_b.set_ylabel("joint angle (rad)")
    ax_b.set_title("(b) joint angles ($q_{i,x}$ dashed, $q_{i,y}$ solid)", fontsize=10)
    ax_b.grid(alpha=0.3)
    ax_b.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=5, fontsize=8)

    draw.draw_robot_3d(ax_c, robot, bb[-1], "backbone:final", lw=2.2)
    # the physics, not the planner's word: each recorded step's exact link clearances
    clear_k = (traj["clearance"].to_numpy(dtype=float) if "clearance" in traj
               else np.full(n_t, np.nan))
    deepest = int(np.nanargmin(clear_k)) if np.isfinite(clear_k).any() else None
    final_clear, final_links = draw.link_clearances(robot, qs[-1], final)
    n_bad = draw.draw_collisions_3d(ax_c, final_clear, final_links, "collision:final")
    collides = deepest is not None and clear_k[deepest] < 0
    if collides and deepest != n_t - 1:  # the deepest step, drawn in (a) as well
        target_k = start if poses is None else draw.posed(target, poses[deepest])
        c_k, links_k = draw.link_clearances(robot, qs[deepest], target_k)
        draw.draw_collisions_3d(ax_a, c_k, links_k, f"collision:step{int(steps[deepest])}")
    n_arr = robot.n_segments - int(options.n_grasp)
    p_a = bb[-1][draw.segment_slices(robot)[n_arr].start] if 0 <= n_arr < robot.n_segments else None
    p_e = bb[-1][-1]
    if p_a is not None:
        ax_c.plot(*[[p_a[i], p_e[i]] for i in range(3)], color="k", ls=":", lw=1.2)
        ax_c.scatter(*p_a, color="k", s=25, marker="o", depthshade=False,
                     label="$P_A$ (start of the grasping segments)")
    ax_c.scatter(*p_e, color="tab:red", s=40, marker="*", depthshade=False,
                 label="$P_E$ (end of the robot)")
    ax_c.legend(loc="upper left", fontsize=7)
    draw.set_equal_3d(ax_c, limits_c, zoom=MOTION_ZOOM)
    gap_txt = "" if math.isnan(gap) else f", $\\|P_AP_E\\|$ = {gap:.3f} m"
    when = "" if math.isnan(end_time) else f", t = {end_time:.2f} s"
    where = "" if poses is None else "\n(the target where it is then)"
    ax_c.set_title(f"(c) final configuration: {status}, step {int(steps[-1])}{when}"
                   f"{gap_txt}{where}", fontsize=10)
    if n_bad:
        ax_c.plot([], [], color=draw.COLLISION_COLOR, lw=4.5,
                  label=f"links inside the target ({n_bad})")
        ax_c.legend(loc="upper left", fontsize=7)
    head = f"{title}: " if title else ""
    at = "" if poses is None else " at t = 0"
    text = (f"{head}target{at} $O_{{tar}}$ = {draw.fmt_vec(centre, '.3f')} m, axis "
            f"{draw.fmt_vec(axis)}, $r_{{tar}}$ = {radius:.3f} m")
    if collides:
        text += (f"\nCOLLIDES: the arm passes {-clear_k[deepest] * 1000:.0f} mm into the "
                 f"target (step {int(steps[deepest])}; links inside drawn thick)")
    fig.suptitle(text, fontsize=11, color=draw.COLLISION_COLOR if collides else "black")
    return fig


# ------------------------------------------------------------------------------ Table 3
