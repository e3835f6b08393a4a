"""Figures 10-11: the grasping workspace (eq. 20-22), planar and spatial."""

from __future__ import annotations

import jax
import numpy as np
from matplotlib.patches import Circle

from jaxcr import grasping, scenarios
from jaxcr.figures import draw

#: Fixed PRNG seeds of the Monte Carlo workspace figures.
WORKSPACE_SEEDS = {"planar": 10, "spatial": 11}


def _box_edges(box) -> list[np.ndarray]:
    (x0, x1), (y0, y1), (z0, z1) = box
    c = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(c[i] != c[j]) == 1:
                edges.append(np.stack([c[i], c[j]]))
    return edges


@draw.default_style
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
    kind = "planar" if planar else "spatial"
    key = jax.random.PRNGKey(WORKSPACE_SEEDS[kind]) if key is None else key
    q = (scenarios.default_c0("planar" if planar else "box", robot.n_segments)
         if q is None else q)
    rg, rp = (float(x) for x in grasping.torus_radii(robot, r_tar, method))
    bb = draw.backbone_points(robot, q)
    n_frames = 200 if n_frames is None else int(n_frames)
    info = (f"$r_{{tar}}$ = {r_tar:.3f} m, $r_{{grasp}}$ = {rg:.5f} m, $r'$ = {rp:.5f} m, "
            f"$n_{{arr}}$ = {grasping.n_arr(robot, r_tar)}")
    pt_kw = dict(s=1.0, color="tab:cyan", alpha=0.25, linewidths=0, rasterized=True)
    if planar:
        pts = np.asarray(grasping.planar_workspace_points(
            robot, key, n_frames, r_tar, n_gamma=64,
            method=method, filled=True))
        fig = draw.figure((7.0, 7.5))
        ax = fig.add_subplot()
        ax.scatter(pts[:, 0], pts[:, 2], label="grasping workspace ($O_{tar}$)", **pt_kw)
        draw.draw_robot_2d(ax, robot, bb[:, [0, 2]], "C0,", lw=2.0)
        if box is not None:
            (x0, x1), _, (z0, z1) = box
            ax.plot([x0, x1, x1, x0, x0], [z0, z0, z1, z1, z0], "k--", lw=1,
                    label="target box")
        if targets is not None and len(targets):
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
        draw.legend_with_points(ax, loc="best", fontsize=8)
        ax.set_title("Planar grasping workspace in the x-z plane (Figure 10)\n" + info,
                     fontsize=10)
        return fig

    pts = np.asarray(grasping.workspace_points(
        robot, key, n_frames, r_tar, n_beta=24, n_gamma=12,
        method=method, filled=True))
    fig = draw.figure((11.0, 10.0))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    sub = pts[:: max(1, len(pts) // 8000)]
    ax3.scatter(sub[:, 0], sub[:, 1], sub[:, 2], s=3.0, color="tab:cyan", alpha=0.5,
                linewidths=0, rasterized=True)
    draw.draw_robot_3d(ax3, robot, bb, "workspace:c0", lw=2.0)
    span = [sub, bb]
    if box is not None:
        for e in _box_edges(box):
            ax3.plot(e[:, 0], e[:, 1], e[:, 2], "k--", lw=0.8)
    draw.set_equal_3d(ax3, np.concatenate(span))
    ax3.set_title("(a) overall view", fontsize=10)
    views = [("(b) x-y plane", 0, 1), ("(c) x-z plane", 0, 2), ("(d) y-z plane", 1, 2)]
    names = "xyz"
    for k, (title, i, j) in enumerate(views):
        ax = fig.add_subplot(2, 2, k + 2)
        ax.scatter(pts[:, i], pts[:, j], label="grasping workspace ($O_{tar}$)", **pt_kw)
        draw.draw_robot_2d(ax, robot, bb[:, [i, j]], "C0," if k == 0 else None, lw=2.0)
        if box is not None:
            b = np.asarray(box, dtype=float)
            ax.plot(b[i, [0, 1, 1, 0, 0]], b[j, [0, 0, 1, 1, 0]], "k--", lw=1,
                    label="target box" if k == 0 else None)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{names[i]} (m)")
        ax.set_ylabel(f"{names[j]} (m)")
        ax.set_title(title, fontsize=10)
        if k == 0:
            draw.legend_with_points(ax, loc="best", fontsize=7)
    fig.suptitle("Spatial grasping workspace (Figure 11): " + info, fontsize=10)
    return fig


# ------------------------------------------------------------------------------ Figures 12-15
