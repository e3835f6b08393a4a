"""Drawing helpers shared by every figure: style, saving, the robot and the target.

Every figure is a ``matplotlib.figure.Figure`` built without pyplot (no global figure
state; it renders with the Agg canvas), with a fixed size, constrained layout and
labelled axes (lengths in m, angles in rad). Output is deterministic: fixed sizes and
dpi, and no timestamps in the file metadata (``save``).
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib.style
import numpy as np
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from jaxcr import contact, kinematics
from jaxcr.target import Target

DPI = 150
#: One colour per segment, base to tip (cycled for more segments).
SEGMENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
TRUE_GREY = "0.35"  # the target's true size (Section 4: dark grey)
EXPANDED_GREY = "0.78"  # the target expanded by r_CR (light grey)
AXIS_RED = "tab:red"  # the target's centre line
VIEW = {"elev": 20, "azim": -60}  # fixed camera of every 3-D panel

PNG_METADATA = {"Software": None}
PDF_METADATA = {"CreationDate": None}


def default_style(func):
    """Run ``func`` under matplotlib's default rcParams (not the user's matplotlibrc or
    style), so a figure looks and renders the same in every process."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with matplotlib.style.context("default"):  # rcParams restored afterwards
            return func(*args, **kwargs)

    return wrapper


def figure(figsize: tuple[float, float]) -> Figure:
    """A pyplot-free figure with the house dpi and constrained layout."""
    return Figure(figsize=figsize, dpi=DPI, layout="constrained")


def seg_color(j: int) -> str:
    return SEGMENT_COLORS[j % len(SEGMENT_COLORS)]


@default_style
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


def safe_name(name: str) -> str:
    """A file-name-safe version of a variant name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("_") or "variant"


def fmt_vec(v, spec: str = "+.3f") -> str:
    """``(x, y, z)`` with tiny components shown as 0."""
    v = np.where(np.abs(np.asarray(v, dtype=float)) < 5e-4, 0.0, v)
    return "(" + ", ".join(format(float(x), spec) for x in v) + ")"


# ------------------------------------------------------------------------------ geometry

_FK_CHUNK = 128  # configurations per forward-kinematics call (one compiled shape)


@jax.jit
def _joints_and_ends(robot, q):
    kin = kinematics.forward(robot, q)
    return kin.joints, kin.segment_end_positions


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
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (robot.n_q,):
        raise ValueError(f"q: expected shape (..., {robot.n_q}), got {q.shape}")
    batch = q.shape[:-1]
    flat = q.reshape(-1, robot.n_q)
    rows = flat.shape[0]
    padded = np.zeros((max(1, math.ceil(rows / _FK_CHUNK)) * _FK_CHUNK, robot.n_q))
    padded[:rows] = flat
    outs = [_joints_and_ends(robot, jnp.asarray(padded[i:i + _FK_CHUNK]))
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


def link_clearances(robot, q, target) -> tuple[np.ndarray, np.ndarray]:
    """Each link tube's exact clearance from the solid target at one configuration
    (``contact.link_clearances``; < 0: the link passes into the target) and the links'
    end points (``contact.backbone``).

    Args:
      robot: ``Robot``. q: ``(2 S,)`` configuration (rad). target: ``Target``.

    Returns:
      ``(n_links,)`` clearances (m) and ``(n_links + 1, 3)`` link end points (m).
    """
    kin = kinematics.forward(robot, jnp.asarray(q, dtype=jnp.float64))
    t = Target(*(jnp.asarray(np.asarray(x, np.float64)) for x in
                 (target.centre, target.axis, target.radius, target.length)))
    return (np.asarray(contact.link_clearances(robot, kin, t), np.float64),
            np.asarray(contact.backbone(robot, kin), np.float64))


#: Links that pass into the target are drawn over the backbone in this colour.
COLLISION_COLOR = "#D55E00"  # Okabe-Ito vermillion


def draw_collisions_3d(ax, clear: np.ndarray, vertices: np.ndarray, gid: str) -> int:
    """Thick ``COLLISION_COLOR`` lines over the links with ``clear < 0`` (gids
    ``gid:link<i>``); returns how many there are."""
    bad = np.flatnonzero(clear < 0)
    for i in bad:
        p = vertices[i:i + 2]
        (line,) = ax.plot(p[:, 0], p[:, 1], p[:, 2], color=COLLISION_COLOR, lw=4.5,
                          alpha=0.9, solid_capstyle="round", zorder=10)
        line.set_gid(f"{gid}:link{int(i)}")
    return int(bad.size)


def segment_slices(robot) -> list[slice]:
    """Slices of ``backbone_points`` per segment (each includes both end points)."""
    n = robot.joints_per_segment + 1
    return [slice(j * n, (j + 1) * n + 1) for j in range(robot.n_segments)]


def target_arrays(target) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``(centre (3,), unit axis (3,), radius, length)`` of a ``Target`` as numpy."""
    centre = np.asarray(target.centre, dtype=np.float64).reshape(3)
    axis = np.asarray(target.axis, dtype=np.float64).reshape(3)
    axis = axis / max(np.linalg.norm(axis), 1e-300)
    return centre, axis, float(np.asarray(target.radius)), float(np.asarray(target.length))


def perp_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(e_u, e_v)`` spanning the plane normal to ``axis``, ``e_u x e_v = axis``;
    ``e_v`` is the world z axis projected on the plane (world x if the axis is vertical)."""
    up = np.array([0.0, 0.0, 1.0])
    if abs(float(axis @ up)) > 0.95:
        up = np.array([1.0, 0.0, 0.0])
    e_v = up - (up @ axis) * axis
    e_v /= np.linalg.norm(e_v)
    e_u = np.cross(e_v, axis)
    return e_u, e_v


def _revolution_mesh(centre, axis, rho, a, n_theta=40):
    """A surface of revolution about ``axis`` through ``centre`` with the profile
    ``(rho, a)`` (radius and axial coordinate per profile point), as x, y, z grids."""
    e_u, e_v = perp_basis(axis)
    th = np.linspace(0.0, 2 * np.pi, n_theta)
    pts = (centre[None, None, :] + np.asarray(a)[:, None, None] * axis[None, None, :]
           + np.asarray(rho)[:, None, None] * (np.cos(th)[None, :, None] * e_u
                                               + np.sin(th)[None, :, None] * e_v))
    return pts[..., 0], pts[..., 1], pts[..., 2]


def expanded_profile(radius: float, length: float, r_cr: float, n_rim: int = 8):
    """``(rho, a)`` profile of the set of points within ``r_cr`` of the solid cylinder
    (what a link's backbone may not enter, ``contact.point_clearance``): the side at
    radius ``radius + r_cr``, quarter-circle rims, and the end faces moved out by
    ``r_cr``."""
    phi = np.linspace(0.0, np.pi / 2, n_rim)
    rim_rho = radius + r_cr * np.cos(phi)
    rim_a = length / 2 + r_cr * np.sin(phi)
    rho = np.concatenate([[0.0], rim_rho[::-1], rim_rho, [0.0]])
    a = np.concatenate([[-length / 2 - r_cr], -rim_a[::-1], rim_a, [length / 2 + r_cr]])
    return rho, a


def _target_meshes(target, r_cr: float):
    """``[(x, y, z, colour, alpha)]`` surfaces (expanded, then true) and the axis' ends."""
    centre, axis, radius, length = target_arrays(target)
    profiles = (expanded_profile(radius, length, r_cr),
                ([radius, radius], [-length / 2, length / 2]))
    meshes = [(*_revolution_mesh(centre, axis, rho, a), colour, alpha)
              for (rho, a), colour, alpha in zip(profiles, (EXPANDED_GREY, TRUE_GREY),
                                                 (0.22, 0.45))]
    ends = np.stack([centre - 0.6 * length * axis, centre + 0.6 * length * axis])
    return meshes, ends


def target_points(target, r_cr: float) -> np.ndarray:
    """The points ``draw_target_3d`` returns (what its drawing spans), without drawing."""
    meshes, ends = _target_meshes(target, r_cr)
    return np.concatenate([np.stack(m[:3], -1).reshape(-1, 3) for m in meshes] + [ends])


def draw_target_3d(ax, target, r_cr: float, gid: str | None = None) -> np.ndarray:
    """The expanded target (light grey: every point within r_CR of the solid cylinder,
    end faces and rounded rims included, as the contact model has it), the true solid
    cylinder (dark grey) and the red axis; returns points spanning the drawing (for the
    axis limits). With ``gid``, the artists carry gids ``<gid>:expanded``,
    ``<gid>:solid`` (surfaces) and ``<gid>:axis`` (the axis line, centre at its middle)."""
    meshes, ends = _target_meshes(target, r_cr)
    for (x, y, z, colour, alpha), part in zip(meshes, ("expanded", "solid")):
        surf = ax.plot_surface(x, y, z, color=colour, alpha=alpha, linewidth=0, shade=False)
        if gid is not None:
            surf.set_gid(f"{gid}:{part}")
    (line,) = ax.plot(ends[:, 0], ends[:, 1], ends[:, 2], color=AXIS_RED, lw=1.5)
    if gid is not None:
        line.set_gid(f"{gid}:axis")
    return np.concatenate([np.stack(m[:3], -1).reshape(-1, 3) for m in meshes] + [ends])


#: Trajectory columns of the target's pose at the row's time (centre, unit axis).
POSE_COLUMNS = ("target_x", "target_y", "target_z", "axis_x", "axis_y", "axis_z")


#: Trajectory columns of the base's pose (mount point, unit quaternion w, x, y, z).
BASE_COLUMNS = ("base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz")


def _in_mount_frame(pose: np.ndarray, base: np.ndarray) -> np.ndarray:
    """Target poses ``(T, 6)`` (inertial) as the arm's base at ``base (T, 7)`` sees them:
    ``c' = R^T (c - p)``, ``a' = R^T a`` (the frame the backbone is drawn in)."""
    w, x, y, z = base[:, 3], base[:, 4], base[:, 5], base[:, 6]
    rot = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                    np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                    np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)],
                   -2)
    centre = np.einsum("tji,tj->ti", rot, pose[:, :3] - base[:, :3])
    axis = np.einsum("tji,tj->ti", rot, pose[:, 3:])
    return np.concatenate([centre, axis], -1)


def moving_poses(traj) -> np.ndarray | None:
    """The target's pose per trajectory row, ``(T, 6)`` (centre m, axis), in the arm's
    base frame, where the rows have ``POSE_COLUMNS``, all finite, and the pose changes
    over them; ``None`` otherwise (a hovering target, or rows written before the pose was
    recorded: draw the static target of the runs row). With a free base
    (``BASE_COLUMNS`` that move) the target is posed as the moved base sees it."""
    if any(c not in traj for c in POSE_COLUMNS) or len(traj) == 0:
        return None
    pose = traj[list(POSE_COLUMNS)].to_numpy(dtype=np.float64)
    if all(c in traj for c in BASE_COLUMNS):
        base = traj[list(BASE_COLUMNS)].to_numpy(dtype=np.float64)
        if np.isfinite(base).all() and not (base == [0, 0, 0, 1, 0, 0, 0]).all():
            pose = _in_mount_frame(pose, base)
    if not np.isfinite(pose).all() or float(np.ptp(pose, axis=0).max()) <= 1e-12:
        return None
    return pose


def posed(target, pose) -> Target:
    """``target`` (its radius and length) at one pose row ``(6,)`` of ``moving_poses``."""
    pose = np.asarray(pose, np.float64)
    return Target(centre=pose[:3], axis=pose[3:], radius=np.asarray(target.radius),
                  length=np.asarray(target.length))


def set_equal_3d(ax, points: np.ndarray, margin: float = 0.05, zoom: float = 1.0,
                 min_share: float = 0.2) -> None:
    """Equal scale on all three axes, framed on ``points``, and the fixed camera.

    Each axis spans the points' own range (plus ``margin``, and at least ``min_share`` of
    the largest range, so a flat drawing keeps some depth); the box's aspect follows the
    spans, so one metre is as long on every axis and no side is left empty.
    """
    lo, hi = points.min(0), points.max(0)
    mid = (lo + hi) / 2
    half = (hi - lo) / 2 * (1 + margin)
    half = np.maximum(half, max(float(half.max()) * min_share, 1e-3))
    ax.set_xlim(mid[0] - half[0], mid[0] + half[0])
    ax.set_ylim(mid[1] - half[1], mid[1] + half[1])
    ax.set_zlim(mid[2] - half[2], mid[2] + half[2])
    ax.set_box_aspect(tuple(half), zoom=zoom)
    ax.view_init(**VIEW)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def draw_robot_3d(ax, robot, pts: np.ndarray, gid: str, **kw) -> list:
    """Each segment of one backbone ``(M, 3)`` in its colour; Line3D gids ``gid:seg<j>``."""
    lines = []
    for j, sl in enumerate(segment_slices(robot)):
        p = pts[sl]
        (line,) = ax.plot(p[:, 0], p[:, 1], p[:, 2], color=seg_color(j), **kw)
        line.set_gid(f"{gid}:seg{j}")
        lines.append(line)
    return lines


def legend_with_points(ax, **kw) -> None:
    """Legend in which scatter entries get a readable marker (tiny points otherwise)."""
    handles, labels = ax.get_legend_handles_labels()
    handles = [Line2D([], [], ls="none", marker="o", ms=5, alpha=0.8,
                      color=h.get_facecolor()[0]) if isinstance(h, PathCollection) else h
               for h in handles]
    ax.legend(handles, labels, **kw)


def draw_robot_2d(ax, robot, pts2: np.ndarray, label_prefix: str | None = None, **kw) -> None:
    """Each segment of one backbone projected to 2-D ``(M, 2)`` in its colour."""
    for j, sl in enumerate(segment_slices(robot)):
        p = pts2[sl]
        label = f"{label_prefix} segment {j + 1}" if label_prefix else None
        ax.plot(p[:, 0], p[:, 1], color=seg_color(j), label=label, **kw)
    ax.plot(pts2[0, 0], pts2[0, 1], "ks", ms=4)
