"""The caging objective's Jacobian: forward mode (what the planner takes) against an
analytic form, side by side in one run.

``caging.joint_increment`` takes ``J = dr/dq`` of the hinge residuals (6 head rows and one
per key point) by ``jax.jacfwd``, which pushes 2S tangents through the whole forward
kinematics. The analytic form here (a measurement, not used by the planner) builds the
tangents from the chain's closed form instead: every link moves as a rigid body, so a
point ``p`` fixed on link l moves ``dp/dq_c = omega_lc x p + v_lc``, where ``omega_lc``
sums the axes ``a_n`` of column c's joints proximal to the link and ``v_lc`` their
``P_n x a_n`` (eq. 9-12; per-segment prefix sums). The key points' tangents then follow
from the link origins and axes (``kinematics.link_frames``), the 6 head
rows by ``jax.jvp`` of the head on the kinematics with those tangents, and each
clearance row in closed form, ``-sqrt(k_cclr) [clr_goal > d_i] u_i . dP_i/dq`` with
``u_i`` the outward direction ``contact.point_clearance`` returns (the distance's
gradient).

The Table 3 lanes of ``table3_lanes.py`` (256, advanced 30 periods into their plans),
one device, float64, no FMA. Prints the largest difference of the two Jacobians and
residuals, then the wall time per lane of each form and of its pieces (best of
``--repeat``, the two forms interleaved).

    python benchmarks/caging_jacobian.py [--lanes 256] [--repeat 7]
"""

from __future__ import annotations

import argparse
import time

from jaxcr import runtime


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, default=256)
    ap.add_argument("--warm", type=int, default=30, help="periods before measuring")
    ap.add_argument("--repeat", type=int, default=7)
    return ap.parse_args()


ARGS = _args()
RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import table3_lanes  # noqa: E402  (benchmarks/table3_lanes.py)
from jaxcr import caging, contact, fields, kinematics, metrics, vec  # noqa: E402
from jaxcr import target as tg  # noqa: E402


def link_twists(robot, kin):
    """Per link, ``(omega (2S, 3), v (2S, 3))``: a point ``p`` fixed on the link moves
    ``dp/dq_c = omega_c x p + v_c`` (column c = segment j's x or y axes)."""
    n_j, n_s = robot.joints_per_segment, robot.n_segments
    x, y, p = kin.x_axes, kin.y_axes, kin.joints
    bx, by = vec.cross(p, x), vec.cross(p, y)
    zero = jnp.zeros_like(x[0])
    prefix = []  # prefix[j][k]: sums over segment j's first k joints
    for j in range(n_s):
        acc = (zero,) * 4
        rows = [acc]
        for k in range(n_j):
            n = j * n_j + k
            acc = (acc[0] + x[n], acc[1] + y[n], acc[2] + bx[n], acc[3] + by[n])
            rows.append(acc)
        prefix.append(rows)
    out = []
    for s in range(n_s):
        for local in range(n_j + 1):
            omega, v = [], []
            for j in range(n_s):
                k = n_j if j < s else (local if j == s else 0)
                wx, wy, vx, vy = prefix[j][k]
                omega += [wx, wy]
                v += [vx, vy]
            out.append((jnp.stack(omega), jnp.stack(v)))
    return out


def tangents(robot, q, kin):
    """``Kinematics`` of the 2S tangents ``d kin / dq_c`` (leading axis c) for the
    fields the caging residuals read: key points and segment ends."""
    twists = link_twists(robot, kin)
    rot, origins = kinematics.link_frames(robot, q)
    _, offset = robot.key_point_layout()
    blocks = []
    for link, (a, b) in enumerate(robot.key_point_slices()):
        if b > a:
            omega, v = twists[link]
            d_origin = vec.cross(omega, origins[link][None]) + v
            d_axis = vec.cross(omega, rot[link, :, 2][None])
            s = jnp.asarray(offset[a:b])
            blocks.append(d_origin[:, None, :] + s[:, None] * d_axis[:, None, :])
    n_j = robot.joints_per_segment
    ends = []
    for j in range(robot.n_segments):
        omega, v = twists[j * (n_j + 1) + n_j]
        rot, pos = kin.segment_ends[j, :3, :3], kin.segment_ends[j, :3, 3]
        d_rot = jnp.stack([vec.cross(omega, rot[None, :, k]) for k in range(3)], -1)
        d_pos = vec.cross(omega, pos[None]) + v
        top = jnp.concatenate([d_rot, d_pos[..., None]], -1)
        ends.append(jnp.concatenate([top, jnp.zeros_like(top[:, :1, :])], -2))
    zeros = lambda a: jnp.zeros((robot.n_q,) + a.shape, a.dtype)  # noqa: E731
    return kinematics.Kinematics(zeros(kin.joints), zeros(kin.x_axes), zeros(kin.y_axes),
                                 jnp.stack(ends, 1), jnp.concatenate(blocks, 1))


def head(robot, kin, target, params, options):
    """The 6 head rows of ``caging.residuals`` as a function of the kinematics."""
    n_grasp = options.n_grasp
    p_a = kin.segment_end_positions[robot.n_segments - n_grasp]
    w_err = params.k_cerr * (params.k_atto / 2 if options.posture_form == "hinge" else 1.0)
    relu, sq = jax.nn.relu, jnp.sqrt
    return jnp.stack([
        sq(params.k_cgap) * relu(metrics.gap(robot, kin, target, options) - params.gap_goal),
        sq(params.k_cenv) * relu(params.env_goal
                                 - metrics.enveloping_angle(robot, kin, target, n_grasp)),
        sq(w_err) * relu(metrics.axis_error(robot, kin, target, n_grasp) - params.err_goal),
        sq(params.k_coff) * relu(jnp.abs(metrics.plane_offset(robot, kin, target, n_grasp))
                                 - params.off_goal),
        sq(params.k_canchor) * relu(jnp.abs(vec.norm(tg.radial(target, p_a), 1e-12)
                                            - fields.wrap_radius(robot, target, params, n_grasp))
                                    - params.anchor_radial_tol),
        sq(params.k_canchor) * relu(jnp.abs(tg.axial(target, p_a)) - params.anchor_axial_tol),
    ])


def analytic(robot, q, target, params, options):
    """``(J (6 + K, 2S), r (6 + K,))`` of ``caging.residuals`` without obstacles."""
    kin = kinematics.forward(robot, q)
    tan = tangents(robot, q, kin)
    r_head, j_head = jax.vmap(
        lambda t: jax.jvp(lambda k: head(robot, k, target, params, options), (kin,), (t,)),
        out_axes=(None, 0))(tan)
    d, u = contact.point_clearance(robot, target, kin.key_points)
    short = params.clr_goal - d
    scale = jnp.sqrt(params.k_cclr)
    j_clr = jnp.where(short > 0, -scale, 0.0) * vec.dot(u, tan.key_points)  # (2S, K)
    r = jnp.concatenate([r_head, scale * jax.nn.relu(short)])
    return jnp.concatenate([j_head, j_clr], -1).T, r


def forward_mode(robot, q, target, params, options):
    """What ``caging.joint_increment`` takes: ``jax.jacfwd`` with the residuals as aux."""
    def f(x):
        r = caging.residuals(robot, x, target, params, options)
        return r, r
    return jax.jacfwd(f, has_aux=True)(q)


def timed(fn, args):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0


def main() -> None:
    b = ARGS.lanes
    lanes = table3_lanes.advanced(table3_lanes.lanes("enveloping", b), ARGS.warm)
    robot, options, params, targets, pl, state = lanes
    q = state.q
    tgt = table3_lanes.planning_targets(lanes)
    kin = lambda x: kinematics.forward(robot, x)  # noqa: E731
    forms = {
        "jax.jacfwd of caging.residuals": lambda x, t, p: forward_mode(robot, x, t, p, options),
        "analytic (link twists)": lambda x, t, p: analytic(robot, x, t, p, options),
    }
    pieces = {
        "  forward-mode tangents of the 120 key points": lambda x, t, p: jax.jacfwd(
            lambda z: kin(z).key_points)(x),
        "  analytic tangents of the key points and ends": lambda x, t, p: tangents(robot, x, kin(x)),
        "  jax.jacfwd of the 6 head rows (through kinematics)": lambda x, t, p: jax.jacfwd(
            lambda z: head(robot, kin(z), t, p, options))(x),
        "  jax.jvp of the 6 head rows on analytic tangents": lambda x, t, p: jax.vmap(
            lambda tt: jax.jvp(lambda k: head(robot, k, t, p, options), (kin(x),), (tt,)))(
                tangents(robot, x, kin(x))),
        "  caging.residuals (no derivative)": lambda x, t, p: caging.residuals(
            robot, x, t, p, options),
    }
    args = (q, tgt, params)
    (ja, ra), (jb, rb) = (jax.jit(jax.vmap(f))(*args) for f in forms.values())
    scale = float(jnp.max(jnp.abs(ja)))
    print(f"enveloping, {b} lanes, one device, float64, no FMA")
    print(f"residuals: max |difference| {float(jnp.max(jnp.abs(ra - rb))):.1e}; Jacobian: max "
          f"|difference| {float(jnp.max(jnp.abs(ja - jb))):.1e} (its largest entry {scale:.1f})")
    jitted = {name: jax.jit(jax.vmap(f)) for name, f in {**forms, **pieces}.items()}
    for f in jitted.values():  # compiled before any is timed
        jax.block_until_ready(f(*args))
    best = {name: np.inf for name in jitted}
    for _ in range(ARGS.repeat):  # interleaved, so a slow spell of the machine hits all
        for name, f in jitted.items():
            best[name] = min(best[name], timed(f, args))
    print("wall us per lane, best of", ARGS.repeat)
    for name, t in best.items():
        print(f"{name:55s} {t / b * 1e6:7.1f}")
    names = list(forms)
    print(f"analytic / forward mode = {best[names[1]] / best[names[0]]:.2f}")


if __name__ == "__main__":
    main()
