"""The encirclement ceiling of a Table 3 target set, and a planner's encircled rate against it.

    python experiments/ceiling.py --seed 0 --n 200               # the targets of box_targets
    python experiments/ceiling.py --seed 0 --n 200 --resample    # ... of invalid_starts: resample
    python experiments/ceiling.py --planner results/table3_enveloping --n 1000

For every target ``jaxcr.ceiling.search`` looks for ANY configuration within the joint
limits that encircles it (``metrics.encircled`` at that configuration: clear of the
solid target and of itself, the sideways escape blocked): Adam from 32 starts on a
smooth penalty, no planner. Every certificate is re-checked by ``ceiling.verify``. The
fraction found bounds from above every planner's encircled rate.

Each certificate is then tested for reachability from C0 (``reachability.reachable``): the
joint-space straight line C0 -> certificate, certified collision-free piece by piece
(``contact.swept_clearance`` and the self-clearance, bisected until certified). That
test is only *sufficient*: "reachable" proves a collision-free path; the others are
"not certified by a straight path". A C0 that overlaps the target is never reachable.

Targets: ``scenarios.box_targets(seed, range(n), r_tar)``, or with ``--resample``
``scenarios.box_targets`` with C0 as ``starts`` (``scenario.invalid_starts: resample``: every
target clear of the arm at C0). With ``--planner`` (a result folder of
``jaxcr.experiment``) the targets and the start configurations are those of the run,
rebuilt from its metadata (``runner.round_targets``: seed, r_tar, invalid_starts, C0
and its perturbation), checked against its rows; the report adds the planner's encircled
rate (its ``encircled`` column), how it splits over the certified / reachable targets,
whether its own encircled final configurations verify as certificates, and a map
(``ceiling_map_<tag>.png``). Writes ``ceiling_<tag>.npz`` and the printed report
(``.md``) into ``--out`` (default ``results/ceiling``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _rate(k: int, n: int) -> str:
    """``k/n = p% [lo, hi]`` with the Wilson interval (``k/0`` for ``n = 0``)."""
    from jaxcr import aggregate

    if n == 0:
        return f"{k}/0"
    lo, hi = aggregate.wilson_interval(k, n)
    return f"{k}/{n} = {k / n:.1%} [{lo:.1%}, {hi:.1%}]"


def planner_rows(runs, variant: str, rounds: np.ndarray, centres: np.ndarray):
    """The rows of ``variant`` for ``rounds`` (in that order) of a ``runs.parquet`` frame,
    or an error message: every round present, with an ``encircled`` value and the target
    centre ``centres (R, 3)``."""
    if variant not in set(runs.variant):
        return None, f"no variant {variant!r} (has {sorted(set(runs.variant))})"
    if "encircled" not in runs.columns:
        return None, "no 'encircled' column (written before the encircled outcome?)"
    d = runs[runs.variant == variant].set_index("round").reindex(rounds)
    if d.encircled.isna().any():
        return None, f"does not hold every round 0..{len(rounds) - 1}"
    if not np.allclose(d[["target_x", "target_y", "target_z"]].to_numpy(float), centres):
        return None, "its targets differ from the ones drawn here (seed, r_tar, --resample?)"
    return d, None


def compare(encircled: np.ndarray, certified: np.ndarray, reachable: np.ndarray,
            start_overlap: np.ndarray, finals_certified: np.ndarray | None = None) -> list[str]:
    """Report lines: the planner's encircled rate against the ceiling's flags (all
    ``(R,)`` bool; ``finals_certified``: the planner's final configurations verified as
    certificates, or ``None``)."""
    enc = np.asarray(encircled, bool)
    n = enc.size
    lines = [f"- planner encircled: {_rate(int(enc.sum()), n)}",
             f"  - of the {int(certified.sum())} targets with a certificate: "
             f"{int((enc & certified).sum())}; of the {int(reachable.sum())} reachable by the "
             f"straight line: {int((enc & reachable).sum())}",
             f"  - certified but not encircled: {int((certified & ~enc).sum())} (reachable by "
             f"the straight line: {int((reachable & ~enc).sum())})",
             f"  - encircled without a straight-line-reachable certificate: "
             f"{int((enc & ~reachable).sum())} (the straight test is only sufficient)",
             f"  - encircled though C0 overlaps the target: {int((enc & start_overlap).sum())}"
             " (must be 0)"]
    if finals_certified is not None:
        fin = np.asarray(finals_certified, bool)
        lines += [f"  - its encircled final configurations that verify as certificates: "
                  f"{int((fin & enc).sum())}/{int(enc.sum())}; encircled where the search found "
                  f"no certificate: {int((enc & ~certified).sum())}"]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=None, help="default 0, or the run's")
    ap.add_argument("--n", type=int, default=1000, help="targets (rounds 0..n-1)")
    ap.add_argument("--r-tar", type=float, default=None, help="default 0.12, or the run's")
    ap.add_argument("--resample", action="store_true",
                    help="draw the targets as scenario.invalid_starts: resample does "
                         "(scenarios.box_targets with C0 as starts); with --planner the run decides")
    ap.add_argument("--planner", help="result folder of a planner run on the same targets")
    ap.add_argument("--variant", default="with_posture", help="its variant to compare")
    ap.add_argument("--lanes", type=int, default=3200, help="(target, start) lanes per batch")
    ap.add_argument("--iters", type=int, default=None, help="Adam iterations (default 200)")
    ap.add_argument("--out", default="results/ceiling")
    a = ap.parse_args()
    if a.n < 1:
        sys.exit("error: --n: expected an integer >= 1")

    from jaxcr import runtime

    runtime.configure("float64")
    from jaxcr import ceiling, reachability, scenarios
    from jaxcr.robot import Robot

    rounds = np.arange(a.n)
    robot, runs, variant_c0 = Robot(), None, scenarios.C0_SPATIAL
    if a.planner:
        import pandas as pd

        from jaxcr import config, results, runner

        path = Path(a.planner) / "runs.parquet"
        try:
            meta = results.read_metadata(path)
            resolved = config.resolve(results.config_from_metadata(meta, str(path)))
            variants = {v.name: v for v in resolved.variants}
            if a.variant not in variants:
                sys.exit(f"error: --variant: {a.planner} has no variant {a.variant!r} "
                         f"(has {sorted(variants)})")
            if a.seed is not None and a.seed != resolved.config.seed:
                sys.exit(f"error: --seed {a.seed}: {a.planner} was run with seed "
                         f"{resolved.config.seed}")
            if a.r_tar is not None and a.r_tar != resolved.config.scenario.r_tar:
                sys.exit(f"error: --r-tar {a.r_tar}: {a.planner} was run with r_tar "
                         f"{resolved.config.scenario.r_tar}")
            ts = runner.round_targets(resolved, rounds)
            c0 = runner.start_configurations(resolved, rounds, variants[a.variant].c0)
            robot = variants[a.variant].robot
            seed, r_tar = resolved.config.seed, float(resolved.config.scenario.r_tar)
            how = (f"as the run drew them (invalid_starts: "
                   f"{scenarios.invalid_starts(resolved.config.scenario)})")
        except (OSError, ValueError) as exc:  # ResultsError, ConfigError are ValueErrors
            sys.exit(f"error: --planner: cannot rebuild the run's targets from {path}: {exc}")
        runs = pd.read_parquet(path)
    else:
        seed = 0 if a.seed is None else a.seed
        r_tar = 0.12 if a.r_tar is None else a.r_tar
        c0 = np.tile(np.asarray(variant_c0, np.float64), (a.n, 1))
        if a.resample:
            ts = scenarios.box_targets(seed, rounds, r_tar=r_tar, robot=robot, starts=c0)
            how = "box_targets with C0 (invalid_starts: resample)"
        else:
            ts = scenarios.box_targets(seed, rounds, r_tar=r_tar)
            how = "box_targets (invalid_starts: keep)"

    cfg = ceiling.Config() if a.iters is None else ceiling.Config(iters=a.iters)
    res = ceiling.search(robot, ts.targets, cfg, lanes=a.lanes, c0=c0)
    q = res["q"]
    check = ceiling.verify(robot, ts.targets, q)
    certified, reachable = res["certified"], res["reachable"]
    assert np.array_equal(check["certified"], certified), "a certificate did not verify"
    start_c = scenarios.start_clearance(robot, ts.targets, c0)
    start_overlap = start_c < 0
    assert not (reachable & start_overlap).any(), "reachable from a C0 in the target"

    n = a.n
    status = res["reach_status"]
    lines = [f"# Encirclement ceiling, seed {seed}, r_tar {r_tar} m, {n} targets",
             "",
             f"- targets: {how}; resampled rounds: {int((ts.rejected > 0).sum())}",
             f"- with a certificate (metrics.encircled at a configuration within the limits; "
             f"{res['n_starts']} starts x {cfg.iters} Adam steps, verified): "
             f"{_rate(int(certified.sum()), n)} ({res['seconds']:.0f} s)",
             f"- reachable from C0 by the straight line (certified collision-free, sufficient "
             f"test): {_rate(int(reachable.sum()), n)} ({res['reach_seconds']:.0f} s); "
             f"of the certified: not certified because the line collides "
             f"{int((status == reachability.COLLIDES).sum())} ({int((certified & start_overlap).sum())}"
             f" of them: C0 overlaps the target), undecided "
             f"{int((status == reachability.UNDECIDED).sum())}",
             f"- C0 overlaps the target at the start: {_rate(int(start_overlap.sum()), n)} "
             "(never reachable)"]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    tag = f"s{seed}_r{r_tar:g}" + ("_resample" if (a.resample and not a.planner) else "")
    save = dict(round=ts.round, centre=np.asarray(ts.targets.centre), axis_angle=ts.axis_angle,
                certified=certified, reachable=reachable, q=q, start_clearance=start_c,
                reach_status=np.asarray(status, str), opening=check["opening"],
                clearance=check["clearance"], self_clearance=check["self_clearance"])
    if runs is not None:
        from jaxcr import results

        d, problem = planner_rows(runs, a.variant, ts.round, np.asarray(ts.targets.centre))
        if problem:
            sys.exit(f"error: --planner: {a.planner} ({a.variant}): {problem}")
        enc = d.encircled.to_numpy(bool)
        cols = results.q_columns(robot.n_segments)
        finals = None
        if all(c in d.columns for c in cols):
            finals = ceiling.verify(robot, ts.targets, d[cols].to_numpy(float))["certified"]
            save["planner_final_certified"] = finals
        lines.append(f"- planner: {a.planner}, variant {a.variant}")
        lines += compare(enc, certified, reachable, start_overlap, finals)
        save["planner_encircled"] = enc
        _map(out / f"ceiling_map_{tag}.png", ts, start_overlap, enc, certified, reachable)
        lines.append(f"- map: {out / f'ceiling_map_{tag}.png'}")
    np.savez(out / f"ceiling_{tag}.npz", **save)
    text = "\n".join(lines) + "\n"
    (out / f"ceiling_{tag}.md").write_text(text)
    print(text, end="")


def _map(path: Path, ts, start_overlap, encircled, certified, reachable) -> None:
    """Targets in the box (x-y and x-z) and by axis angle: encircled by the planner, not
    encircled with a reachable certificate, with an unreachable one, C0 overlapping, and
    no certificate at all."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = np.asarray(ts.targets.centre)
    groups = [("encircled", encircled, "tab:green", "."),
              ("missed, reachable certificate", ~encircled & reachable, "tab:orange", "o"),
              ("missed, certificate not reachable by a line",
               ~encircled & certified & ~reachable & ~start_overlap, "tab:purple", "^"),
              ("C0 overlaps the target", start_overlap, "tab:red", "x"),
              ("no certificate", ~certified, "k", "s")]
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for name, m, col, mk in groups:
        if not m.any():
            continue
        ax[0].scatter(c[m, 0], c[m, 1], s=10, c=col, marker=mk, label=f"{name} ({m.sum()})")
        ax[1].scatter(c[m, 0], c[m, 2], s=10, c=col, marker=mk)
        ax[2].scatter(np.degrees(ts.axis_angle[m]), c[m, 2], s=10, c=col, marker=mk)
    ax[0].set(xlabel="x (m)", ylabel="y (m)", title="target centres, top view")
    ax[1].set(xlabel="x (m)", ylabel="z (m)", title="side view")
    ax[2].set(xlabel="axis angle (deg)", ylabel="z (m)", title="by axis angle")
    ax[0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
