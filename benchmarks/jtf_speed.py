"""``sum_i F_i^T J_i`` over the 120 key points (eq. 34): three forms side by side in one run.

    python benchmarks/jtf_speed.py [--batch 2000] [--repeat 20] [--period paper_best,enveloping]
    python benchmarks/jtf_speed.py --cli CONFIG [experiment options]  # the CLI with ``per_link``

Times, jitted and vmapped over a batch of random configurations (float64, no FMA, one
device, as the CLI compiles):

* ``kinematics.key_point_jacobian_transpose`` (the moments ``P_i x F_i`` of the 120 key
  points and their distal sums);
* a cheaper form with other rounding (``per_link``: two cross products of two sums per
  link), measured in issue 21's seventh session and not adopted;
* the explicit ``einsum`` over ``kinematics.key_point_jacobians`` (K x 3 x 8 per
  configuration).

``--period`` then times each preset's whole planning period (``Lane.step`` of the Table 3
lanes, ``table3_lanes.py``, 256 lanes 30 periods into their plans) traced once with each
of the first two forms, the two interleaved ``--repeat`` times, and prints the median of
the per-pair ratios: what the cheaper form is worth inside the fused step.

``--cli`` runs ``python -m jaxcr.experiment`` with the rest of the command line, the
candidate put in place of ``kinematics.key_point_jacobian_transpose`` before anything is
traced (and the warm start off, ``JAXCR_WARM_START=0``: its stored programs are keyed by
jaxcr's sources, which do not see the swap), so ``experiments/compare_runs.py A B``
measures the candidate's agreement with the plans of the current form, round by round.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from jaxcr import runtime

CLI = sys.argv[1:2] == ["--cli"]


def _args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--period", default="", help="presets whose whole period to time")
    return ap.parse_args()


if CLI:  # the experiment configures the runtime itself
    os.environ["JAXCR_WARM_START"] = "0"
else:
    ARGS = _args()
    RT = runtime.configure("float64", cpu_fma=False, compilation_cache=False, cpu_devices=1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxcr import kinematics, vec  # noqa: E402
from jaxcr.robot import Robot  # noqa: E402


def per_link(robot, q, forces, kin=None):
    """The candidate (ours, not adopted: docs/SPEED.md, "Seventh session"): the key points
    of link l lie at ``P_i = o_l + s_i z_l``, so their moment about the origin is two
    cross products of two sums per link, ``o_l x sum_i F_i + z_l x sum_i s_i F_i``; joint
    n reads the suffix sums of the links distal to it. Fixed-order adds throughout. The
    link frames come from ``kinematics.link_frames`` (the chain again, unless XLA merges
    it with the caller's ``forward``)."""
    kin = kinematics.forward(robot, q) if kin is None else kin
    rot, origins = kinematics.link_frames(robot, q)
    axes = rot[..., :, 2]
    _, offset = robot.key_point_layout()
    zero = jnp.zeros_like(forces[..., 0, :])
    f_link, s_link = [], []  # per link: sum_i F_i and sum_i s_i F_i
    for a, b in robot.key_point_slices():
        f_sum, s_sum = zero, zero
        for i in range(a, b):
            f_i = forces[..., i, :]
            f_sum = f_i if i == a else f_sum + f_i
            s_sum = float(offset[i]) * f_i if i == a else s_sum + float(offset[i]) * f_i
        f_link.append(f_sum)
        s_link.append(s_sum)
    f_link = jnp.stack(f_link, axis=-2)
    moments = vec.cross(origins, f_link) + vec.cross(axes, jnp.stack(s_link, axis=-2))
    acc_f, acc_m, suffix = zero, zero, {}
    for link in range(f_link.shape[-2] - 1, -1, -1):
        acc_f = acc_f + f_link[..., link, :]
        acc_m = acc_m + moments[..., link, :]
        suffix[link] = (acc_f, acc_m)
    n_j = robot.joints_per_segment
    first = [s * (n_j + 1) + k + 1 for s in range(robot.n_segments) for k in range(n_j)]
    total_f = jnp.stack([suffix[link][0] for link in first], axis=-2)
    moment = jnp.stack([suffix[link][1] for link in first], axis=-2)
    moment = moment - vec.cross(kin.joints, total_f)
    gx = vec.dot(kin.x_axes, moment)[..., None, :]
    gy = vec.dot(kin.y_axes, moment)[..., None, :]
    return kinematics._couple(robot, gx, gy)[..., 0, :]


def bench(fn, *args, repeat: int) -> float:
    jax.block_until_ready(fn(*args))
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def period(preset: str, repeat: int) -> None:
    import table3_lanes  # noqa: PLC0415  (benchmarks/table3_lanes.py)

    b = 256
    _, _, params, targets, pl, state = table3_lanes.advanced(table3_lanes.lanes(preset, b), 30)
    current = kinematics.key_point_jacobian_transpose

    def traced_with(form):  # the planner reads the module's function when it is traced
        kinematics.key_point_jacobian_transpose = form
        try:
            f = jax.jit(jax.vmap(lambda s, t, p: pl.lane.step(s, t, p)[0]))
            jax.block_until_ready(f(state, targets, params))
        finally:
            kinematics.key_point_jacobian_transpose = current
        return f

    old, new = traced_with(current), traced_with(per_link)
    t_new, t_old = [], []
    for _ in range(repeat):
        for f, t in ((old, t_old), (new, t_new)):
            t0 = time.perf_counter()
            jax.block_until_ready(f(state, targets, params))
            t.append(time.perf_counter() - t0)
    ratio = np.asarray(t_old) / np.asarray(t_new)
    print(f"{preset} period ({b} lanes): current {min(t_old) / b * 1e6:.2f} us/lane, per link "
          f"{min(t_new) / b * 1e6:.2f} us/lane (best of {repeat}); per-pair ratio median "
          f"{np.median(ratio):.3f} [quartiles {np.percentile(ratio, 25):.3f}-"
          f"{np.percentile(ratio, 75):.3f}]")


def main() -> None:
    robot = Robot()
    rng = np.random.default_rng(0)
    q = jnp.asarray(rng.uniform(-1, 1, (ARGS.batch, robot.n_q)))
    f = jnp.asarray(rng.normal(size=(ARGS.batch, robot.n_key_points, 3)))
    forms = {
        "current (per point)": jax.jit(jax.vmap(
            lambda q, f: kinematics.key_point_jacobian_transpose(robot, q, f))),
        "per link (candidate)": jax.jit(jax.vmap(lambda q, f: per_link(robot, q, f))),
        "120 Jacobians": jax.jit(jax.vmap(
            lambda q, f: jnp.einsum("ki,kij->j", f, kinematics.key_point_jacobians(robot, q)))),
        "forward kinematics alone": jax.jit(jax.vmap(
            lambda q, f: kinematics.forward(robot, q).key_points)),
    }
    ref = forms["120 Jacobians"](q, f)
    print(f"batch {ARGS.batch}, float64, no FMA; best of {ARGS.repeat}, with the forward kinematics")
    for name, fn in forms.items():
        t = bench(fn, q, f, repeat=ARGS.repeat)
        err = "" if "alone" in name else \
            f"  max |difference| from 120 Jacobians {float(jnp.max(jnp.abs(fn(q, f) - ref))):.1e}"
        print(f"{name:26s}: {t / ARGS.batch * 1e6:6.2f} us/lane{err}")
    for preset in filter(None, ARGS.period.split(",")):
        period(preset, max(ARGS.repeat, 20))


def cli(argv: list[str]) -> int:
    from jaxcr import experiment  # noqa: PLC0415

    kinematics.key_point_jacobian_transpose = per_link
    return experiment.main(argv, prog="python benchmarks/jtf_speed.py --cli")


if __name__ == "__main__":
    sys.exit(cli(sys.argv[2:])) if CLI else main()
