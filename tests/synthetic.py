"""A small synthetic result folder written through ``jaxcr.results`` (tests' fixture data)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from jaxcr import config as cfg
from jaxcr import planner, results, scenarios
from jaxcr.target import Target

#: Table 3 of the paper, (success rate, axis error, steps) per method.
PAPER = {"with_posture": (0.978, 0.16029, 113.16), "without_posture": (0.726, 0.51197, 208.75)}


def write_results(folder: Path, variants=("paper_best/with_posture", "without_posture"),
                  n_rounds: int = 8, max_steps: int = 40, traj_rounds=(0, 1),
                  seed: int = 0) -> Path:
    """A small synthetic result folder, written through ``jaxcr.results`` as
    ``jaxcr.experiment`` writes one (same builders, metadata and summary).

    Outcomes are drawn from a seeded generator (every status and collision case occurs);
    trajectories move linearly from the spatial C0 to each round's final configuration.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    extra = np.random.default_rng(seed + 1)  # the columns added later, so rng's draws stay
    resolved = cfg.resolve(cfg.validate_data({
        "name": "synthetic", "seed": seed, "rounds": n_rounds,
        "options": {"max_steps": max_steps}, "c0": list(scenarios.C0_SPATIAL),
        "variants": [{"name": v, "params": {"k_atto": 2.0 if "with" in v else 0.0}}
                     for v in variants],
        "paper": {v: dict(zip(("success_rate", "axis_error", "steps"), PAPER[v.split("/")[-1]]))
                  for v in variants if v.split("/")[-1] in PAPER},
    }))
    robot = resolved.robot
    c0 = np.array(resolved.c0)
    pos = rng.uniform([0.2, -0.2, 0.3], [0.4, 0.2, 0.4], (n_rounds, 3))
    angle = rng.uniform(math.pi / 6, math.pi / 3, n_rounds)
    ts = scenarios.TargetSet(
        targets=Target(pos, scenarios.axis_from_angle(angle), np.full(n_rounds, 0.12),
                       np.full(n_rounds, 0.5)),
        round=np.arange(n_rounds), axis_angle=angle, label=np.full(n_rounds, "", object),
        rejected=extra.integers(0, 3, n_rounds))
    rows, trajs = [], []
    for k, name in enumerate(variants):
        status = np.array([planner.SUCCESS, planner.STEP_LIMIT] * (n_rounds // 2)
                          + [planner.SUCCESS] * (n_rounds % 2))
        status[-1] = planner.NON_FINITE if k == 0 else status[-1]
        success = status == planner.SUCCESS
        steps = np.where(success, rng.integers(5, max_steps, n_rounds), max_steps)
        steps[status == planner.NON_FINITE] = 3
        collided = np.zeros(n_rounds, bool)
        collided[np.flatnonzero(success)[:1]] = True
        blocked = success & (extra.random(n_rounds) < 0.7)
        q_final = np.clip(c0 + rng.normal(0, 0.4, (n_rounds, robot.n_q)), -robot.q_max, robot.q_max)
        out = planner.Outcome(
            status=status, steps=steps, success=success,
            axis_error=rng.uniform(0.05, 0.6, n_rounds), final_gap=rng.uniform(0.1, 0.4, n_rounds),
            min_clearance=np.where(collided, -0.01, rng.uniform(0.001, 0.05, n_rounds)),
            collided=collided, hit_limit=rng.random(n_rounds) < 0.3,
            max_dq=rng.uniform(0.001, 0.01, n_rounds),
            enveloping_angle=rng.uniform(2.0, 4.0, n_rounds),
            plane_offset=rng.normal(0, 0.02, n_rounds),
            start_clearance=rng.uniform(-0.01, 0.05, n_rounds),
            exit_clearance=rng.uniform(0.0, 0.05, n_rounds),
            backtracks=np.zeros(n_rounds, np.int64), stalls=np.zeros(n_rounds, np.int64),
            swept_clearance=np.where(collided, -0.01, extra.uniform(0.0, 0.04, n_rounds)),
            self_clearance=extra.uniform(0.0, 0.1, n_rounds),
            opening=extra.uniform(0.0, 0.4, n_rounds), blocked=blocked,
            axial_escape=np.ones(n_rounds, bool), encircled=blocked & ~collided,
            time_to_encircle=np.where(success, 0.1 * steps, np.nan),
            held=success & blocked & ~collided,
            relative_speed=extra.uniform(0.0, 0.1, n_rounds),
            base_attitude_change=np.zeros(n_rounds), base_displacement=np.zeros(n_rounds),
            momentum_residual=np.zeros(n_rounds),
            max_cable_speed=extra.uniform(0.0, 0.01, n_rounds),
            q=q_final)
        rows.append(results.outcome_rows(seed, name, ts, out, robot.n_segments))
        for r in traj_rounds:
            n = int(steps[r]) + 1
            s = np.linspace(0.0, 1.0, n)[:, None]
            q = (1 - s) * c0 + s * q_final[r]
            rec = planner.Trajectory(  # as planner.rollout records: the stop repeats the end
                q=np.concatenate([q, q[-1:]]),
                status=np.array([planner.RUNNING] * n + [int(status[r])]),
                gap=np.linspace(0.8, 0.2, n + 1), clearance=np.linspace(0.1, 0.01, n + 1),
                f_rot=rng.uniform(0, 2, n + 1), f_attp=rng.uniform(0, 2, n + 1),
                f_atto=rng.uniform(0, 2, n + 1), f_rep=rng.uniform(0, 2, n + 1),
                time=0.1 * np.arange(n + 1),
                centre=np.tile(np.asarray(ts.targets.centre)[r], (n + 1, 1)),
                axis=np.tile(np.asarray(ts.targets.axis)[r], (n + 1, 1)),
                base_position=np.zeros((n + 1, 3)),
                base_quaternion=np.tile([1.0, 0.0, 0.0, 0.0], (n + 1, 1)),
                cables=np.full((n + 1, robot.n_segments, 3), robot.disk_spacing))
            trajs.append(results.trajectory_rows(name, r, rec, "unused", robot.n_segments))
    runs = pd.concat(rows, ignore_index=True)
    meta = results.describe(resolved)
    results.write_table(folder / results.RUNS, runs, meta)
    if trajs:
        results.write_table(folder / results.TRAJECTORIES, pd.concat(trajs, ignore_index=True),
                            meta)
    summary = results.summarize(runs, resolved.variant_names, resolved.config.paper)
    summary.to_csv(folder / results.SUMMARY_CSV, index=False)
    return folder
