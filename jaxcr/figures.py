"""Figures of the paper (Figures 9-15, Table 3) and outcome maps of a result folder.

Usage::

    python -m jaxcr.figures RESULTS_DIR [--out DIR] [--pdf]

``RESULTS_DIR`` is a folder written by ``python -m jaxcr.experiment`` (``runs.parquet``,
``summary.csv``, optionally ``trajectories.parquet``); the figures go to ``--out``
(default ``RESULTS_DIR/figures``) as PNG (and PDF with ``--pdf``). Errors (a missing
folder, no ``runs.parquet``) print one line ``error: ...`` to stderr and exit with 2.

Every ``fig_*`` function returns a ``matplotlib.figure.Figure`` built without pyplot
(no global figure state; it renders with the Agg canvas), with a fixed size, constrained
layout and labelled axes (lengths in m, angles in rad). Output is deterministic: fixed
PRNG keys, fixed sizes and dpi, and no timestamps in the file metadata (``save``).

Figure index (paper numbering):
  * ``fig_fields``: Figure 9, the rotating / position-attractive / repulsive / resultant
    fields in the target's mid-plane.
  * ``fig_workspace``: Figure 10 (planar, x-z) and Figure 11 (spatial, 4 views).
  * ``fig_motion``: Figures 12-15, motion process, joint angles, final configuration.
  * ``fig_table3``: Table 3 as bars with 95 % confidence intervals beside the paper.
  * ``fig_outcomes``: where the targets of each variant succeed or fail, and histograms.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from jaxcr import cli

DPI = 150
#: One colour per segment, base to tip (cycled for more segments).
SEGMENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
TRUE_GREY = "0.35"  # the target's true size (Section 4: dark grey)
EXPANDED_GREY = "0.78"  # the target expanded by r_CR (light grey)
AXIS_RED = "tab:red"  # the target's centre line
VIEW = {"elev": 20, "azim": -60}  # fixed camera of every 3-D panel
#: Outcome categories of ``fig_outcomes`` (label, colour).
OUTCOME_COLORS = {
    "success, collision-free": "tab:green",
    "success, collided": "tab:orange",
    "step limit": "tab:blue",
    "non-finite": "black",
}
#: Fixed PRNG seeds of the Monte Carlo workspace figures.
WORKSPACE_SEEDS = {"planar": 10, "spatial": 11}
MAX_MOTION_ROUNDS = 4
MOTION_ZOOM = 1.0  # 3-D panels of fig_motion: box zoom (> 1 clips the z label)

PNG_METADATA = {"Software": None}
PDF_METADATA = {"CreationDate": None}


def _default_style(func):
    """Run ``func`` under matplotlib's default rcParams (not the user's matplotlibrc or
    style), so a figure looks and renders the same in every process."""
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        import matplotlib.style

        with matplotlib.style.context("default"):  # rcParams restored afterwards
            return func(*args, **kwargs)

    return wrapper


def _figure(figsize: tuple[float, float]):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=DPI, layout="constrained")


def _seg_color(j: int) -> str:
    return SEGMENT_COLORS[j % len(SEGMENT_COLORS)]


@_default_style
def save(fig, stem: str | Path, pdf: bool = False) -> list[Path]:
    """Write ``stem.png`` (and ``stem.pdf``) deterministically; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = [stem.parent / f"{stem.name}.png"]  # not with_suffix: a stem may contain dots
    fig.savefig(out[0], dpi=DPI, metadata=PNG_METADATA)
    if pdf:
        out.append(stem.parent / f"{stem.name}.pdf")
        fig.savefig(out[1], dpi=DPI, metadata=PDF_METADATA)
    return out


# ------------------------------------------------------------------------------ geometry


def q_columns(n_segments: int) -> list[str]:
    """``q_1x, q_1y, ..., q_Sx, q_Sy`` (the configuration columns of the result files)."""
    return [f"q_{s}{ax}" for s in range(1, n_segments + 1) for ax in "xy"]


_FK_CHUNK = 128  # configurations per forward-kinematics call (one compiled shape)


_JIT_CACHE: dict = {}


def _jitted(name: str, make):
    if name not in _JIT_CACHE:
        _JIT_CACHE[name] = make()
    return _JIT_CACHE[name]


def _forward_fn():
    import jax

    from jaxcr import kinematics

    def fk(robot, q):
        kin = kinematics.forward(robot, q)
        return kin.joints, kin.segment_end_positions

    return jax.jit(fk)


def backbone_points(robot, q) -> np.ndarray:
    """The backbone polyline: base, then per segment its joints and its end.

    Args:
      robot: ``jaxcr.robot.Robot``.
      q: ``(..., 2 S)`` configuration (rad).

    Returns:
      ``(..., M, 3)`` numpy points (m), ``M = 1 + S (J + 1)``; segment ``j`` (0-based) is
      ``points[..., j (J+1) : (j+1) (J+1) + 1, :]`` (``segment_slices``), from
      ``kinematics.forward(robot, q)``: ``joints`` and ``segment_end_positions``.
    """
    import jax.numpy as jnp

    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (robot.n_q,):
        raise ValueError(f"q: expected shape (..., {robot.n_q}), got {q.shape}")
    batch = q.shape[:-1]
    flat = q.reshape(-1, robot.n_q)
    rows = flat.shape[0]
    padded = np.zeros((max(1, math.ceil(rows / _FK_CHUNK)) * _FK_CHUNK, robot.n_q))
    padded[:rows] = flat
    fk = _jitted("forward", _forward_fn)
    outs = [fk(robot, jnp.asarray(padded[i:i + _FK_CHUNK]))
            for i in range(0, len(padded), _FK_CHUNK)]
    joints = np.concatenate([np.asarray(o[0], np.float64) for o in outs])[:rows]
    ends = np.concatenate([np.asarray(o[1], np.float64) for o in outs])[:rows]
    joints = joints.reshape(batch + joints.shape[-2:])
    ends = ends.reshape(batch + ends.shape[-2:])
    n_j = robot.joints_per_segment
    pieces = [ends[..., :1, :]]
    for j in range(robot.n_segments):
        pieces.append(joints[..., j * n_j:(j + 1) * n_j, :])
        pieces.append(ends[..., j + 1:j + 2, :])
    return np.concatenate(pieces, axis=-2)


def segment_slices(robot) -> list[slice]:
    """Slices of ``backbone_points`` per segment (each includes both end points)."""
    n = robot.joints_per_segment + 1
    return [slice(j * n, (j + 1) * n + 1) for j in range(robot.n_segments)]


def _target_arrays(target) -> tuple[np.ndarray, np.ndarray, float, float]:
    centre = np.asarray(target.centre, dtype=np.float64).reshape(3)
    axis = np.asarray(target.axis, dtype=np.float64).reshape(3)
    axis = axis / max(np.linalg.norm(axis), 1e-300)
    return centre, axis, float(np.asarray(target.radius)), float(np.asarray(target.length))


def _perp_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(e_u, e_v)`` spanning the plane normal to ``axis``, ``e_u x e_v = axis``;
    ``e_v`` is the world z axis projected on the plane (world x if the axis is vertical)."""
    up = np.array([0.0, 0.0, 1.0])
    if abs(float(axis @ up)) > 0.95:
        up = np.array([1.0, 0.0, 0.0])
    e_v = up - (up @ axis) * axis
    e_v /= np.linalg.norm(e_v)
    e_u = np.cross(e_v, axis)
    return e_u, e_v


def _cylinder_mesh(centre, axis, radius, length, n_theta=40):
    e_u, e_v = _perp_basis(axis)
    th = np.linspace(0.0, 2 * np.pi, n_theta)
    s = np.array([-length / 2, length / 2])
    pts = (centre[None, None, :] + s[:, None, None] * axis[None, None, :]
           + radius * (np.cos(th)[None, :, None] * e_u + np.sin(th)[None, :, None] * e_v))
    return pts[..., 0], pts[..., 1], pts[..., 2]


def _draw_target_3d(ax, target, r_cr: float) -> np.ndarray:
    """Expanded (light grey) and true (dark grey) cylinders and the red axis; returns
    points spanning the drawing (for the axis limits)."""
    centre, axis, radius, length = _target_arrays(target)
    span = []
    for rad, colour, alpha in ((radius + r_cr, EXPANDED_GREY, 0.22), (radius, TRUE_GREY, 0.45)):
        x, y, z = _cylinder_mesh(centre, axis, rad, length)
        ax.plot_surface(x, y, z, color=colour, alpha=alpha, linewidth=0, shade=False)
        span.append(np.stack([x, y, z], -1).reshape(-1, 3))
    ends = np.stack([centre - 0.6 * length * axis, centre + 0.6 * length * axis])
    ax.plot(ends[:, 0], ends[:, 1], ends[:, 2], color=AXIS_RED, lw=1.5)
    span.append(ends)
    return np.concatenate(span)


def _set_equal_3d(ax, points: np.ndarray, margin: float = 0.05, zoom: float = 1.0) -> None:
    """Equal scale on all three axes around ``points`` and the fixed camera."""
    lo, hi = points.min(0), points.max(0)
    mid, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2 * (1 + margin)
    half = max(half, 1e-3)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1), zoom=zoom)
    ax.view_init(**VIEW)
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def _draw_robot_3d(ax, robot, pts: np.ndarray, gid: str, **kw) -> list:
    """Each segment of one backbone ``(M, 3)`` in its colour; Line3D gids ``gid:seg<j>``."""
    lines = []
    for j, sl in enumerate(segment_slices(robot)):
        p = pts[sl]
        (line,) = ax.plot(p[:, 0], p[:, 1], p[:, 2], color=_seg_color(j), **kw)
        line.set_gid(f"{gid}:seg{j}")
        lines.append(line)
    return lines


def _legend_with_points(ax, **kw) -> None:
    """Legend in which scatter entries get a readable marker (tiny points otherwise)."""
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    handles = [Line2D([], [], ls="none", marker="o", ms=5, alpha=0.8,
                      color=h.get_facecolor()[0]) if isinstance(h, PathCollection) else h
               for h in handles]
    ax.legend(handles, labels, **kw)


def _draw_robot_2d(ax, robot, pts2: np.ndarray, label_prefix: str | None = None, **kw) -> None:
    for j, sl in enumerate(segment_slices(robot)):
        p = pts2[sl]
        label = f"{label_prefix} segment {j + 1}" if label_prefix else None
        ax.plot(p[:, 0], p[:, 1], color=_seg_color(j), label=label, **kw)
    ax.plot(pts2[0, 0], pts2[0, 1], "ks", ms=4)


# ------------------------------------------------------------------------------ Figure 9


def _fields_fn():
    import jax

    from jaxcr import fields

    def grid_forces(robot, tgt, params, options, pts):
        rot = jax.vmap(lambda p: fields.rotating_force(tgt, p, params))(pts)
        attp = jax.vmap(
            lambda p: fields.position_attraction(tgt, p, params, options.attraction_form))(pts)
        rep = jax.vmap(lambda p: fields.repulsive_forces(
            tgt, p[None], robot.r_cr, params, options.repulsion_distance)[0])(pts)
        return rot, attp, rep

    return jax.jit(grid_forces)


def _fmt_vec(v, spec: str = "+.3f") -> str:
    v = np.where(np.abs(np.asarray(v, dtype=float)) < 5e-4, 0.0, v)
    return "(" + ", ".join(format(float(x), spec) for x in v) + ")"


def field_grid(robot, target, params=None, options=None, extent: float = 0.35, n: int = 25):
    """Forces of eq. (27)-(33) on an ``n x n`` grid of hypothetical end positions in the
    mid-plane of the (planning) target.

    Returns a dict: ``u, v`` ``(n, n)`` in-plane coordinates (m) from ``O_tar`` along
    ``e_u, e_v``; ``points`` ``(n*n, 3)``; ``rot, attp, rep, sum`` ``(n*n, 3)`` forces;
    ``centre, axis, e_u, e_v``.
    """
    import jax.numpy as jnp

    from jaxcr import fields
    from jaxcr.params import Options, Params

    params = Params() if params is None else params
    options = Options() if options is None else options
    tgt = fields.planning_target(target, options)
    centre, axis, _, _ = _target_arrays(tgt)
    e_u, e_v = _perp_basis(axis)
    g = np.linspace(-extent, extent, n)
    uu, vv = np.meshgrid(g, g)
    pts = centre + uu.reshape(-1, 1) * e_u + vv.reshape(-1, 1) * e_v
    rot, attp, rep = _jitted("fields", _fields_fn)(robot, tgt, params, options,
                                                   jnp.asarray(pts))
    out = {"u": uu, "v": vv, "points": pts, "centre": centre, "axis": axis, "e_u": e_u,
           "e_v": e_v, "rot": np.asarray(rot, np.float64), "attp": np.asarray(attp, np.float64),
           "rep": np.asarray(rep, np.float64)}
    out["sum"] = out["rot"] + out["attp"] + out["rep"]
    return out


@_default_style
def fig_fields(robot, target, params=None, options=None, q=None, extent: float | None = None,
               n: int = 25):
    """Figure 9: the fields of eq. (27)-(33) in the target's mid-plane.

    Hypothetical end positions on an ``n x n`` grid of the plane through ``O_tar`` normal
    to the (planning) axis; each panel shows the force direction (unit arrows) coloured by
    ``log10 |F|``: (a) ``F_rot``, (b) ``F_attp``, (c) ``F_rep`` (on a key point at the
    grid point), (d) their sum. Grid points inside the true target are left out. The robot
    at ``q`` (default: the spatial C0) is drawn projected on the plane.

    Args:
      robot: ``Robot``. target: ``Target`` as the scenario gives it (``planning_target``
        is applied with ``options``). params, options: ``Params``/``Options`` (defaults).
      q: configuration drawn (rad). extent: half-width of the grid (m; default
        ``2.2 (r_tar + r_CR)``, widened up to 0.6 m to show the robot's end).
      n: grid points per side.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    from jaxcr import fields, scenarios
    from jaxcr.params import Options, Params

    params = Params() if params is None else params
    options = Options() if options is None else options
    q = scenarios.C0_SPATIAL if q is None else q
    centre, axis, radius, _ = _target_arrays(fields.planning_target(target, options))
    r_cr = float(robot.r_cr)
    e_u, e_v = _perp_basis(axis)
    bb = backbone_points(robot, q)
    rel = bb - centre
    bb2 = np.stack([rel @ e_u, rel @ e_v], -1)
    if extent is None:
        ext = 2.2 * (radius + r_cr)
        end_r = float(np.max(np.abs(bb2[-1])))
        if end_r < 0.6:
            ext = max(ext, 1.1 * end_r)
    else:
        ext = float(extent)
    grid = field_grid(robot, target, params, options, ext, n)
    uu, vv = grid["u"], grid["v"]
    step = 2 * ext / (n - 1)
    inside = np.hypot(uu, vv).reshape(-1) < radius

    rep_edge = {"centre": float(params.rho_rep), "axis": float(params.rho_rep)}.get(
        options.repulsion_distance, radius + r_cr + float(params.rho_rep))
    panels = [
        ("rot", "(a) rotating field $F_{rot}$ (eq. 27-29)", None),
        ("attp", "(b) position-attractive field $F_{attp}$ (eq. 30)", float(params.rho_att)),
        ("rep", "(c) repulsive field $F_{rep}$ "
                f"(eq. 33, '{options.repulsion_distance}' distance)",
         rep_edge),
        ("sum", "(d) resultant $F_{rot}+F_{attp}+F_{rep}$", None),
    ]
    fig = _figure((11.5, 10.5))
    axes = fig.subplots(2, 2)
    for ax, (key, title, edge) in zip(axes.ravel(), panels):
        f = grid[key]
        fu, fv = f @ e_u, f @ e_v
        mag = np.linalg.norm(f, axis=-1)
        keep = (~inside) & (mag > 1e-12) & np.isfinite(mag)
        ax.add_patch(Circle((0, 0), radius + r_cr, color=EXPANDED_GREY, zorder=0))
        ax.add_patch(Circle((0, 0), radius, color=TRUE_GREY, zorder=1))
        if keep.any():
            norm = np.hypot(fu, fv)[keep]
            norm = np.where(norm > 0, norm, 1.0)
            qv = ax.quiver(uu.reshape(-1)[keep], vv.reshape(-1)[keep], fu[keep] / norm,
                           fv[keep] / norm, np.log10(mag[keep]), cmap="viridis",
                           angles="xy", scale_units="xy", scale=1.0 / (0.8 * step),
                           width=0.004, zorder=2)
            fig.colorbar(qv, ax=ax, label=r"$\log_{10}|F|$ (field units)", shrink=0.85)
        else:
            ax.text(0, 0.6 * ext, "zero everywhere outside the target", ha="center",
                    fontsize=9)
        if edge is not None:
            ax.add_patch(Circle((0, 0), edge, fill=False, ls=":", color="k", lw=1.2, zorder=3))
        ax.plot(bb2[:, 0], bb2[:, 1], color="0.15", lw=1.0, zorder=4)
        ax.plot(bb2[-1, 0], bb2[-1, 1], marker="*", color="tab:red", ms=10, ls="none",
                zorder=5)
        ax.set_xlim(-ext, ext)
        ax.set_ylim(-ext, ext)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(r"$u = (p - O_{tar})\cdot e_u$ (m)")
        ax.set_ylabel(r"$v = (p - O_{tar})\cdot e_v$ (m)")
    handles = [
        Patch(color=TRUE_GREY, label=r"target ($r_{tar}$)"),
        Patch(color=EXPANDED_GREY, label=r"expanded target ($r_{tar}+r_{CR}$)"),
        Line2D([], [], color="k", ls=":", label=r"influence boundary ($\rho_{att}$, $\rho_{rep}$)"),
        Line2D([], [], color="0.15", label="robot at $q$ (projected)"),
        Line2D([], [], color="tab:red", marker="*", ls="none", ms=10,
               label=r"$P_{end}(q)$ (projected)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle(
        f"Fields in the target's mid-plane (Figure 9): $O_{{tar}}$ = {_fmt_vec(centre)} m, "
        f"$r_{{tar}}$ = {radius:.3f} m, planning axis $n_{{tar}}$ = {_fmt_vec(axis)} "
        f"(towards the viewer)\n$e_u$ = {_fmt_vec(e_u)}, $e_v$ = {_fmt_vec(e_v)}; "
        "arrows: unit direction of the force on an end at that point, colour: magnitude",
        fontsize=10)
    return fig


# ------------------------------------------------------------------------------ Figures 10-11


def _box_edges(box) -> list[np.ndarray]:
    (x0, x1), (y0, y1), (z0, z1) = box
    c = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(c[i] != c[j]) == 1:
                edges.append(np.stack([c[i], c[j]]))
    return edges


@_default_style
def fig_workspace(robot, r_tar: float, key=None, planar: bool = True, q=None,
                  n_frames: int | None = None, box=None, method: str = "taylor",
                  targets=None):
    """Figures 10 (``planar``: the x-z plane) and 11 (spatial: 3-D, x-y, x-z, y-z).

    Monte Carlo grasping workspace (eq. 20-22) from ``jaxcr.grasping``
    (``planar_workspace_points`` / ``workspace_points`` with ``filled=True``), with the
    robot drawn at ``q`` (default: the planar / spatial C0).

    Args:
      r_tar: target radius (m). key: PRNG key (default ``PRNGKey(WORKSPACE_SEEDS[...])``).
      n_frames: delivery configurations sampled (default 200).
      box: optional ``((x0, x1), (y0, y1), (z0, z1))`` (m), e.g. Table 3's target box.
      targets: optional ``(P, 3)`` target centres (m) to mark (planar: with their circle).
    """
    import jax

    from jaxcr import grasping, scenarios

    kind = "planar" if planar else "spatial"
    key = jax.random.PRNGKey(WORKSPACE_SEEDS[kind]) if key is None else key
    q = (scenarios.C0_PLANAR if planar else scenarios.C0_SPATIAL) if q is None else q
    rg = float(grasping.r_grasp(robot, r_tar, method))
    rp = rg - float(robot.r_cr) - float(r_tar)
    bb = backbone_points(robot, q)
    n_frames = 200 if n_frames is None else int(n_frames)
    info = (f"$r_{{tar}}$ = {r_tar:.3f} m, $r_{{grasp}}$ = {rg:.5f} m, $r'$ = {rp:.5f} m, "
            f"$n_{{arr}}$ = {grasping.n_arr(robot, r_tar)}")
    pt_kw = dict(s=1.0, color="tab:cyan", alpha=0.25, linewidths=0, rasterized=True)
    if planar:
        pts = np.asarray(grasping.planar_workspace_points(
            robot, key, n_frames, r_tar, n_gamma=64,
            method=method, filled=True))
        fig = _figure((7.0, 7.5))
        ax = fig.add_subplot()
        ax.scatter(pts[:, 0], pts[:, 2], label="grasping workspace ($O_{tar}$)", **pt_kw)
        _draw_robot_2d(ax, robot, bb[:, [0, 2]], "C0,", lw=2.0)
        if box is not None:
            (x0, x1), _, (z0, z1) = box
            ax.plot([x0, x1, x1, x0, x0], [z0, z0, z1, z1, z0], "k--", lw=1,
                    label="target box")
        if targets is not None and len(targets):
            from matplotlib.patches import Circle

            t = np.asarray(targets, dtype=float).reshape(-1, 3)
            ax.plot(t[:, 0], t[:, 2], "r+", ms=9, label="targets $O_{tar}$ (radius $r_{tar}$)")
            for c in t:
                ax.add_patch(Circle((c[0], c[2]), r_tar, fill=False, color="tab:red", lw=0.8))
        allp = np.concatenate([pts[:, [0, 2]], bb[:, [0, 2]]])
        lo, hi = allp.min(0), allp.max(0)
        pad = 0.05 * float(np.max(hi - lo))
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        _legend_with_points(ax, loc="best", fontsize=8)
        ax.set_title("Planar grasping workspace in the x-z plane (Figure 10)\n" + info,
                     fontsize=10)
        return fig

    pts = np.asarray(grasping.workspace_points(
        robot, key, n_frames, r_tar, n_beta=24, n_gamma=12,
        method=method, filled=True))
    fig = _figure((11.0, 10.0))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    sub = pts[:: max(1, len(pts) // 8000)]
    ax3.scatter(sub[:, 0], sub[:, 1], sub[:, 2], s=3.0, color="tab:cyan", alpha=0.5,
                linewidths=0, rasterized=True)
    _draw_robot_3d(ax3, robot, bb, "workspace:c0", lw=2.0)
    span = [sub, bb]
    if box is not None:
        for e in _box_edges(box):
            ax3.plot(e[:, 0], e[:, 1], e[:, 2], "k--", lw=0.8)
    _set_equal_3d(ax3, np.concatenate(span))
    ax3.set_title("(a) overall view", fontsize=10)
    views = [("(b) x-y plane", 0, 1), ("(c) x-z plane", 0, 2), ("(d) y-z plane", 1, 2)]
    names = "xyz"
    for k, (title, i, j) in enumerate(views):
        ax = fig.add_subplot(2, 2, k + 2)
        ax.scatter(pts[:, i], pts[:, j], label="grasping workspace ($O_{tar}$)", **pt_kw)
        _draw_robot_2d(ax, robot, bb[:, [i, j]], "C0," if k == 0 else None, lw=2.0)
        if box is not None:
            b = np.asarray(box, dtype=float)
            ax.plot(b[i, [0, 1, 1, 0, 0]], b[j, [0, 0, 1, 1, 0]], "k--", lw=1,
                    label="target box" if k == 0 else None)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{names[i]} (m)")
        ax.set_ylabel(f"{names[j]} (m)")
        ax.set_title(title, fontsize=10)
        if k == 0:
            _legend_with_points(ax, loc="best", fontsize=7)
    fig.suptitle("Spatial grasping workspace (Figure 11): " + info, fontsize=10)
    return fig


# ------------------------------------------------------------------------------ Figures 12-15


@_default_style
def fig_motion(robot, traj, target, every: int | None = None, options=None,
               title: str | None = None):
    """Figures 12-15 for one round: (a) motion process, (b) joint angles, (c) final.

    Args:
      robot: ``Robot``. traj: the rows of ``trajectories.parquet`` of one (variant,
        round): ``step``, ``q_1x..q_Sy`` (and optionally ``status``, ``gap``). target:
        ``Target`` (the axis sign does not matter for drawing). every: draw every k-th
        step in (a) (default: about 12 frames). options: ``Options`` (for ``n_grasp``:
        ``P_A``, the start of the grasping segments, is marked in (c)).

    3-D panels share equal-scale limits and the fixed camera ``VIEW``. Backbone Line3D
    objects carry gids ``backbone:c0:seg<j>``, ``backbone:step<k>:seg<j>`` (panel a) and
    ``backbone:final:seg<j>`` (panel c).
    """
    from jaxcr.params import Options

    options = Options() if options is None else options
    traj = traj.sort_values("step", kind="stable")
    qs = traj[q_columns(robot.n_segments)].to_numpy(dtype=np.float64)
    steps = traj["step"].to_numpy()
    n_t = len(steps)
    every = max(1, math.ceil((n_t - 1) / 12)) if every is None else max(1, int(every))
    frames = sorted(set(range(0, n_t, every)) | {n_t - 1})
    bb = backbone_points(robot, qs)  # (T, M, 3)
    centre, axis, radius, _ = _target_arrays(target)
    r_cr = float(robot.r_cr)
    status = str(traj["status"].iloc[-1]) if "status" in traj else "?"
    gap = float(traj["gap"].iloc[-1]) if "gap" in traj else float("nan")

    fig = _figure((16.0, 5.8))
    gs = fig.add_gridspec(1, 3, width_ratios=(1.15, 1.0, 1.15))
    ax_a = fig.add_subplot(gs[0], projection="3d")
    ax_b = fig.add_subplot(gs[1])
    ax_c = fig.add_subplot(gs[2], projection="3d")

    span = [bb.reshape(-1, 3)]
    for ax in (ax_a, ax_c):
        span.append(_draw_target_3d(ax, target, r_cr))
    limits = np.concatenate(span)

    _draw_robot_3d(ax_a, robot, bb[0], "backbone:c0", lw=3.0, ls="--")
    for k in frames[1:]:
        last = k == frames[-1]
        _draw_robot_3d(ax_a, robot, bb[k], f"backbone:step{int(steps[k])}",
                       lw=1.6 if last else 0.9, alpha=1.0 if last else 0.45)
    _set_equal_3d(ax_a, limits, zoom=MOTION_ZOOM)
    ax_a.set_title(f"(a) motion process (every {every} steps; C0 thick dashed)", fontsize=10)

    q_max = float(robot.q_max)
    for j in range(robot.n_segments):
        c = _seg_color(j)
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

    _draw_robot_3d(ax_c, robot, bb[-1], "backbone:final", lw=2.2)
    n_arr = robot.n_segments - int(options.n_grasp)
    p_a = bb[-1][segment_slices(robot)[n_arr].start] if 0 <= n_arr < robot.n_segments else None
    p_e = bb[-1][-1]
    if p_a is not None:
        ax_c.plot(*[[p_a[i], p_e[i]] for i in range(3)], color="k", ls=":", lw=1.2)
        ax_c.scatter(*p_a, color="k", s=25, marker="o", depthshade=False,
                     label="$P_A$ (start of the grasping segments)")
    ax_c.scatter(*p_e, color="tab:red", s=40, marker="*", depthshade=False,
                 label="$P_E$ (end of the robot)")
    ax_c.legend(loc="upper left", fontsize=7)
    _set_equal_3d(ax_c, limits, zoom=MOTION_ZOOM)
    gap_txt = "" if math.isnan(gap) else f", $\\|P_AP_E\\|$ = {gap:.3f} m"
    ax_c.set_title(f"(c) final configuration: {status}, step {int(steps[-1])}{gap_txt}",
                   fontsize=10)
    head = f"{title}: " if title else ""
    fig.suptitle(f"{head}target $O_{{tar}}$ = {_fmt_vec(centre, '.3f')} m, axis "
                 f"{_fmt_vec(axis)}, $r_{{tar}}$ = {radius:.3f} m", fontsize=11)
    return fig


# ------------------------------------------------------------------------------ Table 3


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (``(nan, nan)`` for n = 0)."""
    if n <= 0:
        return float("nan"), float("nan")
    p = k / n
    denom = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, mid - half), min(1.0, mid + half)


def mean_interval(values) -> tuple[float, float, int]:
    """``(mean, 1.96 std / sqrt(n), n)`` (half-width nan for n < 2)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan"), 0
    half = 1.96 * float(np.std(v, ddof=1)) / math.sqrt(v.size) if v.size > 1 else float("nan")
    return float(v.mean()), half, int(v.size)


def _variant_order(runs, summary=None) -> list[str]:
    names = list(dict.fromkeys(runs["variant"].astype(str)))
    if summary is not None and "variant" in summary:
        first = [v for v in summary["variant"].astype(str) if v in names]
        names = first + [v for v in names if v not in first]
    return names


def table3_stats(runs, summary=None):
    """Per variant: rates with Wilson 95 % intervals and means over successful rounds
    (eq. 37-39) with ``1.96 std / sqrt(n)``; the paper's values from ``summary``.

    Returns a ``pandas.DataFrame`` indexed by variant.
    """
    import pandas as pd

    rows = []
    paper = {}
    if summary is not None and "variant" in summary:
        paper = summary.set_index(summary["variant"].astype(str)).to_dict("index")
    for name in _variant_order(runs, summary):
        d = runs[runs["variant"].astype(str) == name]
        n = len(d)
        ok = d["success"].to_numpy(dtype=bool)
        row = {"variant": name, "rounds": n, "successes": int(ok.sum())}
        for col, key in (("success", "success_rate"), ("collision_free", "collision_free_rate")):
            k = int(d[col].to_numpy(dtype=bool).sum()) if col in d else 0
            lo, hi = wilson_interval(k, n)
            row.update({key: k / n if n else float("nan"), f"{key}_lo": lo, f"{key}_hi": hi})
        for col in ("axis_error", "steps"):
            m, half, _ = mean_interval(d[col].to_numpy(dtype=float)[ok])
            row.update({col: m, f"{col}_ci": half})
        ref = paper.get(name, {})
        for key in ("success_rate", "axis_error", "steps"):
            val = ref.get(f"paper_{key}", float("nan"))
            row[f"paper_{key}"] = float(val) if val is not None else float("nan")
        rows.append(row)
    return pd.DataFrame(rows).set_index("variant")


@_default_style
def fig_table3(runs, summary=None):
    """Table 3 as bars per variant: success rate, collision-free success rate, mean axis
    error and mean steps over successful rounds, with 95 % intervals (Wilson for rates,
    ``1.96 std / sqrt(n)`` for means, from ``runs``); the paper's values (``summary``
    columns ``paper_*``) as red crosses."""
    st = table3_stats(runs, summary)
    names = list(st.index)
    nv = len(names)
    y = np.arange(nv)[::-1]
    fig = _figure((15.0, max(3.2, 0.42 * nv + 1.8)))
    axes = fig.subplots(1, 4, sharey=True)
    panels = [
        ("success_rate", "success rate $\\xi_{sr}$ (eq. 37)", "rate", "paper_success_rate"),
        ("collision_free_rate", "collision-free success rate", "rate", None),
        ("axis_error", "mean axis error $\\bar\\xi_{err,ave}$ (eq. 38)", "mean",
         "paper_axis_error"),
        ("steps", "mean steps $\\bar\\xi_n$ (eq. 39)", "mean", "paper_steps"),
    ]
    paper_drawn = False
    for ax, (key, label, kind, pkey) in zip(axes, panels):
        vals = st[key].to_numpy(dtype=float)
        if kind == "rate":
            lo = vals - st[f"{key}_lo"].to_numpy(dtype=float)
            hi = st[f"{key}_hi"].to_numpy(dtype=float) - vals
            err = np.stack([lo, hi])
            top = st[f"{key}_hi"].to_numpy(dtype=float)
        else:
            half = st[f"{key}_ci"].to_numpy(dtype=float)
            err = np.stack([half, half])
            top = vals + np.nan_to_num(half)
        shown = np.nan_to_num(vals)
        ax.barh(y, shown, color="tab:blue", alpha=0.75, height=0.6)
        ax.errorbar(shown, y, xerr=np.nan_to_num(err), fmt="none", ecolor="k", capsize=3,
                    lw=1, label="95 % interval")
        maxima = [np.nanmax(top) if np.isfinite(top).any() else 0.0]
        if pkey is not None:
            pv = st[pkey].to_numpy(dtype=float)
            has = np.isfinite(pv)
            if has.any():
                ax.scatter(pv[has], y[has], marker="x", color="red", s=70, zorder=5,
                           label="paper (Table 3)")
                maxima.append(float(np.nanmax(pv)))
                paper_drawn = True
        xmax = 1.0 if kind == "rate" else max(maxima)
        xmax = xmax if xmax > 0 else 1.0
        # value and interval as a column at the right edge (clear of bars and markers)
        right = ax.get_yaxis_transform()
        for yi, v, e in zip(y, vals, err.T):
            if not np.isfinite(v):
                text = "no successes"
            elif kind == "rate":
                text = f"{v:.1%}\n[{v - e[0]:.1%}, {v + e[1]:.1%}]"
            else:
                spec = ".4f" if key == "axis_error" else ".1f"
                text = f"{v:{spec}}" + (f"\n± {e[0]:{spec}}" if np.isfinite(e[0]) else "")
            ax.text(0.985, yi, text, transform=right, ha="right", va="center", fontsize=7.5)
        ax.set_xlim(0, xmax * 1.55)
        if kind == "rate":
            ax.set_xticks([0.0, 0.25, 0.5, 0.75, 1.0])
        ax.set_title(label, fontsize=10)
        ax.set_xlabel({"success_rate": "fraction of rounds",
                       "collision_free_rate": "fraction of rounds",
                       "axis_error": "axis error (dimensionless, eq. 36)",
                       "steps": "planning steps"}[key])
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, [f"{n}\n(n = {int(st.loc[n, 'rounds'])})" for n in names], fontsize=8)
    axes[0].set_ylabel("variant")
    axes[0].set_ylim(-0.7, nv - 0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    if paper_drawn and "paper (Table 3)" not in labels:
        for ax in axes[2:]:
            h, l = ax.get_legend_handles_labels()
            handles, labels = handles + h[-1:], labels + l[-1:]
            if "paper (Table 3)" in l:
                break
    axes[0].legend(handles, labels, loc="lower right", fontsize=7)
    fig.suptitle("Table 3: outcomes per variant (means over successful rounds)", fontsize=11)
    return fig


# ------------------------------------------------------------------------------ outcome maps


def outcome_category(runs) -> np.ndarray:
    """Per round: one of ``OUTCOME_COLORS``' keys."""
    success = runs["success"].to_numpy(dtype=bool)
    collided = (runs["collided"].to_numpy(dtype=bool) if "collided" in runs
                else np.zeros_like(success))
    status = runs["status"].astype(str).to_numpy() if "status" in runs else np.where(
        success, "success", "step_limit")
    cat = np.where(status == "non_finite", "non-finite", "step limit").astype(object)
    cat[success & ~collided] = "success, collision-free"
    cat[success & collided] = "success, collided"
    return cat


@_default_style
def fig_outcomes(runs, max_variants: int = 6):
    """Outcome maps per variant (one row each, at most ``max_variants``): target positions
    in x-y and x-z coloured by outcome (status, and collision for successes), and
    histograms of the steps and of the final axis error (successes filled, failures
    outlined). All rows share the axis limits and bins."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator

    names = _variant_order(runs)
    shown = names[:max_variants]
    cat_all = outcome_category(runs)
    steps_all = runs["steps"].to_numpy(dtype=float)
    err_all = runs["axis_error"].to_numpy(dtype=float)
    smax = max(1.0, float(np.nanmax(steps_all)) if steps_all.size else 1.0)
    sbins = np.linspace(0, smax, 26)
    efin = err_all[np.isfinite(err_all)]
    emax = float(efin.max()) if efin.size and efin.max() > 0 else 1.0
    ebins = np.linspace(0, emax * 1.0001, 26)

    def lims(col):
        v = runs[col].to_numpy(dtype=float)
        lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
        pad = max(0.05 * (hi - lo), 0.01)
        return lo - pad, hi + pad

    xl, yl, zl = lims("target_x"), lims("target_y"), lims("target_z")
    fig = _figure((16.0, 3.4 * len(shown) + 1.0))
    axes = fig.subplots(len(shown), 4, squeeze=False)
    for r, name in enumerate(shown):
        sel = (runs["variant"].astype(str) == name).to_numpy()
        d = runs[sel]
        cat = cat_all[sel]
        ax_xy, ax_xz, ax_s, ax_e = axes[r]
        for label, colour in OUTCOME_COLORS.items():
            m = cat == label
            if not m.any():
                continue
            kw = dict(color=colour, s=12, alpha=0.8, linewidths=0)
            ax_xy.scatter(d["target_x"].to_numpy()[m], d["target_y"].to_numpy()[m], **kw)
            ax_xz.scatter(d["target_x"].to_numpy()[m], d["target_z"].to_numpy()[m], **kw)
        counts = ", ".join(f"{int((cat == k).sum())} {k}" for k in OUTCOME_COLORS
                           if (cat == k).any())
        for ax, (col, lim, lab) in ((ax_xy, ("target_y", yl, "y")), (ax_xz, ("target_z", zl, "z"))):
            ax.set_xlim(*xl)
            ax.set_ylim(*lim)
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel("target x (m)")
            ax.set_ylabel(f"target {lab} (m)")
            ax.grid(alpha=0.3)
        ax_xy.set_title(f"{name}: targets (x-y), {len(d)} rounds", fontsize=9)
        ax_xz.set_title(f"{name}: targets (x-z)\n{counts}", fontsize=8)
        ok = d["success"].to_numpy(dtype=bool)
        st = d["steps"].to_numpy(dtype=float)
        er = d["axis_error"].to_numpy(dtype=float)
        ax_s.hist(st[ok], bins=sbins, color="tab:green", alpha=0.7)
        ax_s.hist(st[~ok], bins=sbins, histtype="step", color="tab:blue", lw=1.2)
        ax_s.set_xlabel("planning steps")
        ax_s.set_ylabel("rounds")
        ax_s.set_title(f"{name}: steps ({int(ok.sum())} successes, "
                       f"{int((~ok).sum())} failures)", fontsize=9)
        ax_e.hist(er[ok & np.isfinite(er)], bins=ebins, color="tab:green", alpha=0.7)
        ax_e.hist(er[~ok & np.isfinite(er)], bins=ebins, histtype="step", color="tab:blue",
                  lw=1.2)
        ax_e.set_xlabel(r"final axis error $\xi_{err,ave}$ (eq. 36)")
        ax_e.set_ylabel("rounds")
        ax_e.set_title(f"{name}: final axis error", fontsize=9)
        for ax in (ax_s, ax_e):
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.grid(alpha=0.3)
    handles = [Line2D([], [], marker="o", ls="none", color=c, label=k)
               for k, c in OUTCOME_COLORS.items()]
    handles += [Patch(color="tab:green", alpha=0.7, label="histogram: successes"),
                Patch(fill=False, edgecolor="tab:blue", label="histogram: failures")]
    fig.legend(handles=handles, loc="outside lower center", ncol=6, fontsize=8)
    more = f" (first {len(shown)} of {len(names)} variants)" if len(names) > len(shown) else ""
    fig.suptitle(f"Outcomes per round{more}", fontsize=11)
    return fig


# ------------------------------------------------------------------------------ result folders


def read_metadata(path: str | Path) -> dict:
    """The ``jaxcr`` JSON metadata of a Parquet file (``{}`` if absent or unreadable)."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
        raw = meta.get(b"jaxcr")
        out = json.loads(raw) if raw else {}
        return out if isinstance(out, dict) else {}
    except (OSError, ValueError, TypeError):
        return {}


def _build(cls, d: Any):
    """``cls(**d)`` with the known fields of ``d`` (lists -> tuples); ``cls()`` on failure."""
    if not isinstance(d, dict):
        return cls()
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in names}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError):
        return cls()


@dataclasses.dataclass
class ResultInfo:
    """What a result folder's metadata says (with fallbacks to the defaults)."""

    variants: dict  # name -> (Robot, Options, Params)
    scenario: dict
    c0: tuple | None


def result_info(meta: dict, names: Iterable[str] = ()) -> ResultInfo:
    """Per-variant ``(Robot, Options, Params)`` and the scenario from the metadata."""
    from jaxcr.params import Options, Params
    from jaxcr.robot import Robot

    variants = {}
    for v in meta.get("variants", []) or []:
        if isinstance(v, dict) and "name" in v:
            variants[str(v["name"])] = (_build(Robot, v.get("robot")),
                                        _build(Options, v.get("options")),
                                        _build(Params, v.get("params")))
    for n in names:
        variants.setdefault(str(n), (Robot(), Options(), Params()))
    config = meta.get("config") if isinstance(meta.get("config"), dict) else {}
    scenario = config.get("scenario") if isinstance(config.get("scenario"), dict) else {}
    c0 = config.get("c0")
    try:
        c0 = tuple(float(x) for x in c0) if c0 is not None else None
    except (TypeError, ValueError):
        c0 = None
    return ResultInfo(variants, scenario, c0)


def round_target(row, length: float = 0.5):
    """The ``Target`` of one ``runs.parquet`` row (axis ``Rz(axis_angle) e_y``)."""
    import jax.numpy as jnp

    from jaxcr import scenarios
    from jaxcr.target import Target

    return Target(
        centre=jnp.asarray([float(row["target_x"]), float(row["target_y"]),
                            float(row["target_z"])]),
        axis=jnp.asarray(scenarios.axis_from_angle(float(row["axis_angle"]))),
        radius=jnp.asarray(float(row["r_tar"])),
        length=jnp.asarray(float(length)),
    )


def motion_stem(variant: str, round_: int) -> str:
    """File stem of a motion figure: ``fig_motion_<variant>_r<round>``."""
    return f"fig_motion_{safe_name(variant)}_r{int(round_)}"


def safe_name(name: str) -> str:
    """A file-name-safe version of a variant name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("_") or "variant"


class ResultsError(ValueError):
    """The result folder cannot be rendered (one line for the user)."""


def check_results_dir(results_dir: str | Path) -> Path:
    """The folder's ``runs.parquet`` path; ``ResultsError`` if it cannot be there."""
    res = Path(results_dir)
    if not res.exists():
        raise ResultsError(f"RESULTS_DIR: {res} does not exist")
    if not res.is_dir():
        raise ResultsError(f"RESULTS_DIR: {res} is not a directory")
    runs_path = res / "runs.parquet"
    if not runs_path.is_file():
        raise ResultsError(f"RESULTS_DIR: {res} has no runs.parquet (not a jaxcr.experiment "
                           "result folder?)")
    return runs_path


def make_all(results_dir: str | Path, out_dir: str | Path | None = None,
             pdf: bool = False) -> list[Path]:
    """Write every figure the folder's data permits; returns the written paths.

    ``fig09_fields``, ``fig10_workspace_planar``, ``fig11_workspace_spatial``,
    ``table3``, ``outcomes`` and, when ``trajectories.parquet`` exists,
    ``fig_motion_<variant>_r<round>`` for the first ``MAX_MOTION_ROUNDS`` rounds of each
    variant. Raises ``ResultsError`` if the folder or its ``runs.parquet`` is missing.
    """
    import pandas as pd

    from jaxcr import scenarios

    res = Path(results_dir)
    runs_path = check_results_dir(res)
    try:
        runs = pd.read_parquet(runs_path)
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several types)
        raise ResultsError(f"{runs_path}: cannot read ({type(exc).__name__}: {exc})") from None
    if runs.empty:
        raise ResultsError(f"{runs_path}: no rows")
    out = res / "figures" if out_dir is None else Path(out_dir)
    summary = None
    if (res / "summary.csv").is_file():
        try:
            summary = pd.read_csv(res / "summary.csv")
        except Exception:  # noqa: BLE001
            summary = None
    names = _variant_order(runs, summary)
    info = result_info(read_metadata(runs_path), names)
    sc = info.scenario
    kind = sc.get("kind", "box")
    length = float(sc.get("target_length", 0.5) or 0.5)
    r_tar = float(sc.get("r_tar", runs["r_tar"].iloc[0]))
    box = None
    if kind == "box":
        b = sc.get("box") if isinstance(sc.get("box"), dict) else {}
        box = (tuple(b.get("x", (0.2, 0.4))), tuple(b.get("y", (-0.2, 0.2))),
               tuple(b.get("z", (0.3, 0.4))))
    first = names[0]
    robot, options, params = info.variants[first]
    c0 = info.c0 or (scenarios.C0_PLANAR if kind == "planar" else scenarios.C0_SPATIAL)
    written: list[Path] = []
    row0 = runs[runs["variant"].astype(str) == first].sort_values("round").iloc[0]
    written += save(fig_fields(robot, round_target(row0, length), params, options, c0),
                    out / "fig09_fields", pdf)
    centres = None
    if kind == "planar":
        first_rows = runs[runs["variant"].astype(str) == first]
        centres = first_rows[["target_x", "target_y", "target_z"]].to_numpy(dtype=float)[:20]
    written += save(fig_workspace(robot, r_tar, planar=True,
                                  q=c0 if kind == "planar" else None, targets=centres),
                    out / "fig10_workspace_planar", pdf)
    written += save(fig_workspace(robot, r_tar, planar=False,
                                  q=c0 if kind != "planar" else None, box=box),
                    out / "fig11_workspace_spatial", pdf)
    written += save(fig_table3(runs, summary), out / "table3", pdf)
    written += save(fig_outcomes(runs), out / "outcomes", pdf)
    traj_path = res / "trajectories.parquet"
    if traj_path.is_file():
        traj = pd.read_parquet(traj_path)
        for name in names:
            t_v = traj[traj["variant"].astype(str) == name]
            if t_v.empty:
                continue
            v_robot, v_options, _ = info.variants[name]
            for rnd in sorted(t_v["round"].unique())[:MAX_MOTION_ROUNDS]:
                rows = runs[(runs["variant"].astype(str) == name) & (runs["round"] == rnd)]
                if rows.empty:
                    continue
                label = str(rows["label"].iloc[0]) if "label" in rows else ""
                title = f"{name}, round {int(rnd)}" + (f" ({label})" if label else "")
                fig = fig_motion(v_robot, t_v[t_v["round"] == rnd],
                                 round_target(rows.iloc[0], length), options=v_options,
                                 title=title)
                written += save(fig, out / motion_stem(name, rnd), pdf)
    return written


# ------------------------------------------------------------------------------ CLI


def _parser() -> argparse.ArgumentParser:
    p = cli.Parser(prog="python -m jaxcr.figures",
                description="Render the figures of a result folder (jaxcr.experiment).")
    p.add_argument("results_dir", metavar="RESULTS_DIR", help="folder with runs.parquet")
    p.add_argument("--out", help="output folder (default: RESULTS_DIR/figures)")
    p.add_argument("--pdf", action="store_true", help="also write PDF files")
    return p


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        check_results_dir(args.results_dir)  # before the slow imports
    except ResultsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import jax

    jax.config.update("jax_enable_x64", True)
    try:
        paths = make_all(args.results_dir, args.out, pdf=args.pdf)
    except ResultsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
