"""Figure 9: the rotating, attractive and repulsive fields in the target's mid-plane."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from jaxcr import fields, scenarios
from jaxcr.figures import draw
from jaxcr.params import Options, Params


@jax.jit
def _grid_forces(robot, tgt, params, options, pts):
    """``F_rot``, ``F_attp`` on an end at each point and ``F_rep`` on a key point there."""
    rot = jax.vmap(lambda p: fields.rotating_force(tgt, p, params))(pts)
    attp = jax.vmap(
        lambda p: fields.position_attraction(tgt, p, params, options.attraction_form))(pts)
    rep = jax.vmap(lambda p: fields.repulsive_forces(
        tgt, p[None], robot.r_cr, params, options.repulsion_distance)[0])(pts)
    return rot, attp, rep


def field_grid(robot, target, params=None, options=None, extent: float = 0.35, n: int = 25):
    """Forces of eq. (27)-(33) on an ``n x n`` grid of hypothetical end positions in the
    mid-plane of the (planning) target.

    Returns a dict: ``u, v`` ``(n, n)`` in-plane coordinates (m) from ``O_tar`` along
    ``e_u, e_v``; ``points`` ``(n*n, 3)``; ``rot, attp, rep, sum`` ``(n*n, 3)`` forces;
    ``centre, axis, e_u, e_v``.
    """
    params = Params() if params is None else params
    options = Options() if options is None else options
    tgt = fields.planning_target(target, options)
    centre, axis, _, _ = draw.target_arrays(tgt)
    e_u, e_v = draw.perp_basis(axis)
    g = np.linspace(-extent, extent, n)
    uu, vv = np.meshgrid(g, g)
    pts = centre + uu.reshape(-1, 1) * e_u + vv.reshape(-1, 1) * e_v
    rot, attp, rep = _grid_forces(robot, tgt, params, options, jnp.asarray(pts))
    out = {"u": uu, "v": vv, "points": pts, "centre": centre, "axis": axis, "e_u": e_u,
           "e_v": e_v, "rot": np.asarray(rot, np.float64), "attp": np.asarray(attp, np.float64),
           "rep": np.asarray(rep, np.float64)}
    out["sum"] = out["rot"] + out["attp"] + out["rep"]
    return out


@draw.default_style
def fig_fields(robot, target, params=None, options=None, q=None, extent: float | None = None,
               n: int = 25):
    """Figure 9: the fields of eq. (27)-(33) in the target's mid-plane.

    Hypothetical end positions on an ``n x n`` grid of the plane through ``O_tar`` normal
    to the (planning) axis; each panel shows the force direction (unit arrows) coloured by
    ``log10 |F|``: (a) ``F_rot``, (b) ``F_attp``, (c) ``F_rep`` (on a key point at the
    grid point), (d) their sum. Grid points inside the true target are left out. The robot
    at ``q`` (default: the spatial C0) is drawn projected on the plane; its end
    ``P_end`` is marked where it is, or at the edge of the view in its direction when it
    lies beyond (the legend says which).

    Args:
      robot: ``Robot``. target: ``Target`` as the scenario gives it (``planning_target``
        is applied with ``options``). params, options: ``Params``/``Options`` (defaults).
      q: configuration drawn (rad). extent: half-width of the grid (m; default
        ``2.2 (r_tar + r_CR)``, widened up to 0.6 m to show the robot's end).
      n: grid points per side.
    """
    params = Params() if params is None else params
    options = Options() if options is None else options
    q = scenarios.default_c0("box", robot.n_segments) if q is None else q
    centre, axis, radius, _ = draw.target_arrays(fields.planning_target(target, options))
    r_cr = float(robot.r_cr)
    e_u, e_v = draw.perp_basis(axis)
    bb = draw.backbone_points(robot, q)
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
    # P_end is drawn where it is, or at the edge of the view in its direction
    end_in_view = bool(np.all(np.abs(bb2[-1]) <= ext))
    end_shown = bb2[-1] if end_in_view else bb2[-1] * (ext / np.max(np.abs(bb2[-1])))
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
    fig = draw.figure((11.5, 10.5))
    axes = fig.subplots(2, 2)
    for ax, (key, title, edge) in zip(axes.ravel(), panels):
        f = grid[key]
        fu, fv = f @ e_u, f @ e_v
        mag = np.linalg.norm(f, axis=-1)
        keep = (~inside) & (mag > 1e-12) & np.isfinite(mag)
        ax.add_patch(Circle((0, 0), radius + r_cr, color=draw.EXPANDED_GREY, zorder=0))
        ax.add_patch(Circle((0, 0), radius, color=draw.TRUE_GREY, zorder=1))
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
        ax.plot(*end_shown, marker="*", color="tab:red", ms=10, ls="none", zorder=5,
                clip_on=False)
        ax.set_xlim(-ext, ext)
        ax.set_ylim(-ext, ext)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(r"$u = (p - O_{tar})\cdot e_u$ (m)")
        ax.set_ylabel(r"$v = (p - O_{tar})\cdot e_v$ (m)")
    handles = [
        Patch(color=draw.TRUE_GREY, label=r"target ($r_{tar}$)"),
        Patch(color=draw.EXPANDED_GREY, label=r"expanded target ($r_{tar}+r_{CR}$)"),
        Line2D([], [], color="k", ls=":", label=r"influence boundary ($\rho_{att}$, $\rho_{rep}$)"),
        Line2D([], [], color="0.15", label="robot at $q$ (projected)"),
        Line2D([], [], color="tab:red", marker="*", ls="none", ms=10,
               label=r"$P_{end}(q)$ (projected)" if end_in_view else
               r"$P_{end}(q)$ (projected; beyond the view, drawn at its edge)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle(
        f"Fields in the target's mid-plane (Figure 9): $O_{{tar}}$ = {draw.fmt_vec(centre)} m, "
        f"$r_{{tar}}$ = {radius:.3f} m, planning axis $n_{{tar}}$ = {draw.fmt_vec(axis)} "
        f"(towards the viewer)\n$e_u$ = {draw.fmt_vec(e_u)}, $e_v$ = {draw.fmt_vec(e_v)}; "
        "arrows: unit direction of the force on an end at that point, colour: magnitude",
        fontsize=10)
    return fig


# ------------------------------------------------------------------------------ Figures 10-11
