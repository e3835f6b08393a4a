"""The tune run: a population's evaluation, the Ray pool, checkpoints, the loop.

``Tuner`` plans a population of candidate ``Params`` (``Space``) on an iteration's rounds
through ``runner.plan_lanes`` (the run's own lane batching) and scores it with
``jaxcr.objectives``; ``run`` loops PGPE (``jaxcr.es``) over the iterations with a
checkpoint after each (``--resume``), then evaluates start versus tuned values on the
held-out seed with ``runner.run``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pandas as pd
import yaml

from jaxcr import distributed, es, objectives, results, runner, storage
from jaxcr import config as cfg
from jaxcr.tune.report import evaluation_markdown, learning_curve
from jaxcr.tune.space import Space, TuneConfig, check

STATE = "state.json"
HISTORY = "history.parquet"
TUNED = "tuned.yaml"
CURVE = "learning_curve.png"
EVALUATION = "evaluation"
#: ``history.parquet``'s fixed columns; then ``value/<param>`` per tuned value and
#: ``<metric>/<variant>`` for the current mean's success_rate, collision_free_rate,
#: encircled_rate, axis_error, steps, max_dq on the iteration's targets.
HISTORY_COLUMNS = ("iteration", "objective", "population_min", "population_mean", "wall_s")


#: The per-round outcomes a population's metrics are made of (``Tuner.outcomes``).
OUTCOME_FIELDS = ("success", "collided", "encircled", "axis_error", "steps", "max_dq")


class Tuner:
    """One tune run's fixed parts: the resolved config, the space, the strategy and the
    compiled planners. ``losses(u, iteration)`` evaluates a population."""

    def __init__(self, resolved: cfg.Resolved, space: Space):
        self.resolved, self.space = resolved, space
        tune = resolved.config.tune
        self.tune = tune
        schedule = optax.cosine_decay_schedule(tune.learning_rate, tune.iterations,
                                               alpha=tune.learning_rate_decay)
        self.strategy = es.pgpe(tune.population // 2, sigma_init=tune.sigma,
                                sigma_learning_rate=tune.sigma_learning_rate,
                                optimizer=optax.adam(schedule))
        self.settings = runner.settings(resolved)
        self.paper = np.array([[np.nan if x is None else x for x in (
            resolved.config.paper[n].success_rate, resolved.config.paper[n].axis_error,
            resolved.config.paper[n].steps)] if n in resolved.config.paper else [np.nan] * 3
            for n in resolved.variant_names], np.float64)
        self.weights = objectives.PlannerWeights(**tune.weights.model_dump())

    def rounds(self, iteration: int) -> np.ndarray:
        r = self.tune.rounds
        return np.arange(iteration * r, (iteration + 1) * r, dtype=np.int64)

    def metrics(self, u: np.ndarray, iteration: int) -> objectives.PopulationMetrics:
        """Plan candidates ``u`` ``(M, D)`` on the iteration's rounds; ``(M, V)`` metrics."""
        return self.population(self.outcomes(u, iteration))

    def population(self, out: dict[str, np.ndarray]) -> objectives.PopulationMetrics:
        """``(M, V)`` metrics of ``outcomes`` (``(M, V, R)`` arrays)."""
        return objectives.population_metrics(
            out["success"] > 0, out["collided"] > 0, out["encircled"] > 0,
            out["axis_error"], out["steps"], out["max_dq"])

    def outcomes(self, u: np.ndarray, iteration: int) -> dict[str, np.ndarray]:
        """The per-round outcomes ``OUTCOME_FIELDS`` of candidates ``u`` ``(M, D)`` on the
        iteration's rounds, each ``(M, V, R)``: every (candidate, variant) is one member of
        ``runner.plan_lanes``, candidate-major. Candidates are independent: any split of
        ``u`` over processes gives the same rows (``ActorPool``)."""
        res = self.resolved
        rounds = self.rounds(iteration)
        ts = runner.round_targets(res, rounds, seed=self.tune.seed)
        starts = [runner.start_configurations(res, rounds, v.c0) for v in res.variants]
        values = self.space.values(u)
        members = [dataclasses.replace(v, params=p) for val in values
                   for v, p in zip(res.variants, self.space.params(res.variants, val))]
        planned = runner.plan_lanes(members, runner.round_scenes(res, members, ts),
                                    starts * len(values), res.dtype, self.settings)
        shape = (len(values), len(res.variants), len(rounds))
        return {f: np.stack([np.asarray(getattr(p.outcome, f), np.float64) for p in planned]
                            ).reshape(shape) for f in OUTCOME_FIELDS}

    def loss(self, m: objectives.PopulationMetrics) -> np.ndarray:
        if self.tune.objective == "paper_match":
            return objectives.paper_distance(m, self.paper)
        max_steps = max(v.options.max_steps for v in self.resolved.variants)
        return objectives.planner_loss(m, self.weights, max_steps)


def worker(config_data: dict) -> Tuner:
    """A ``Tuner`` in a Ray worker process (``ActorPool``), set up as a shard task is
    (``distributed.worker_config``)."""
    resolved = distributed.worker_config(config_data, model=TuneConfig)
    return Tuner(resolved, check(resolved))


class RayPopulation:
    """The population of every iteration planned by a pool of Ray actors (``--backend
    ray``): the candidates are split into one contiguous chunk per actor, each actor
    plans its chunk with its own compiled ``Tuner``, and the chunks are joined in order,
    so the metrics are those of the local run (tested bitwise)."""

    def __init__(self, resolved: cfg.Resolved, address: str | None = None):
        d = resolved.config.distributed
        ray = distributed.connect(address)
        cpus = ray.cluster_resources().get("CPU", 1.0)
        n = d.shards if d.shards is not None else int(cpus // d.cpus_per_shard)
        self.n = max(1, min(n, resolved.config.tune.population + 1))
        self.pool = distributed.ActorPool(ray, worker, (resolved.config.model_dump(mode="python"),),
                                          self.n, d.cpus_per_shard, d.gpus_per_shard)

    def outcomes(self, u: np.ndarray, iteration: int) -> dict[str, np.ndarray]:
        chunks = [c for c in np.array_split(u, self.n) if len(c)]
        parts = self.pool.map("outcomes", chunks, iteration)
        return {f: np.concatenate([p[f] for p in parts]) for f in OUTCOME_FIELDS}

    def close(self) -> None:
        self.pool.close()


# ------------------------------------------------------------------------------ checkpoints


def _save_state(out: Path, state: es.State, iteration: int, history: list[dict]) -> None:
    leaves = [np.asarray(x).tolist() for x in jax.tree.leaves(state)]
    storage.atomic_write_text(out / STATE, json.dumps(
        {"iteration": iteration, "leaves": leaves, "history": history}))


def _load_state(out: Path, template: es.State) -> tuple[es.State, int, list[dict]] | None:
    try:
        data = json.loads((out / STATE).read_text())
    except (OSError, ValueError):
        return None
    ref, treedef = jax.tree.flatten(template)
    leaves = [jnp.asarray(np.asarray(x, np.asarray(r).dtype)) for x, r in zip(data["leaves"], ref)]
    return jax.tree.unflatten(treedef, leaves), int(data["iteration"]), list(data["history"])


# ------------------------------------------------------------------------------ outputs


def history_row(tuner: Tuner, iteration: int, losses: np.ndarray,
                m: objectives.PopulationMetrics, value: np.ndarray, wall: float) -> dict:
    """One ``history.parquet`` row: the current mean (member 0) and the population."""
    row = {"iteration": iteration, "objective": float(losses[0]),
           "population_min": float(losses[1:].min()),
           "population_mean": float(losses[1:].mean()), "wall_s": wall}
    row.update({f"value/{k}": float(x) for k, x in zip(tuner.space.keys, value)})
    for j, name in enumerate(tuner.resolved.variant_names):
        for metric in objectives.PopulationMetrics._fields:
            row[f"{metric}/{name}"] = float(getattr(m, metric)[0, j])
    return row


def experiment_data(resolved: cfg.Resolved, space: Space, value: np.ndarray | None,
                    name: str) -> dict:
    """The experiment config (a dict ``jaxcr.config`` accepts) of the evaluation: the tune
    config without ``tune``, on the held-out seed and rounds, with ``value`` (the searched
    coordinates' values) set in the variants' params (``None``: the start values)."""
    config = resolved.config
    data = config.model_dump(mode="python", exclude_none=True, exclude={"tune"})
    data.update(name=name, seed=config.tune.evaluation.seed,
                rounds=config.tune.evaluation.rounds)
    if value is not None:
        for j, v in enumerate(data["variants"]):
            params = v.setdefault("params", {})
            for n, x, a in zip(space.names, value, space.applies[:, j]):
                if a:
                    params[n] = float(x)
    return data


# ------------------------------------------------------------------------------ run


def run(resolved: cfg.Resolved, out_dir: str | Path, resume: bool = False,
        progress: bool = True, population: RayPopulation | None = None) -> pd.DataFrame:
    """Tune (or, with ``resume``, continue) into ``out_dir``; returns the history.
    ``population``: plan the candidates there (Ray) instead of in this process."""
    space = check(resolved)
    out = Path(out_dir)
    storage.check_out_dir(out, resolved.digest, resume)
    out.mkdir(parents=True, exist_ok=True)
    manifest = storage.read_manifest(out) if resume else None
    if manifest is None:
        manifest = storage.new_manifest(resolved.digest, resolved.config.tune.iterations)
        storage.write_manifest(out, manifest)
    tuner = Tuner(resolved, space)
    tune = resolved.config.tune
    state = tuner.strategy.init(jnp.asarray(space.u0))
    start, history = 0, []
    loaded = _load_state(out, state) if resume else None
    if loaded is not None:
        state, start, history = loaded
    key = jax.random.PRNGKey(tune.seed)
    for it in range(start, tune.iterations):
        t0 = time.perf_counter()
        cands, eps = tuner.strategy.ask(state, jax.random.fold_in(key, it))
        u = np.concatenate([np.asarray(state.mean)[None], np.asarray(cands)])
        m = (tuner.metrics(u, it) if population is None
             else tuner.population(population.outcomes(u, it)))
        losses = tuner.loss(m)
        state = tuner.strategy.tell(state, eps, jnp.asarray(losses[1:]))
        history.append(history_row(tuner, it, losses, m, space.values(u[0]),
                                   time.perf_counter() - t0))
        _save_state(out, state, it + 1, history)
        if progress:
            print(f"iteration {it + 1}/{tune.iterations}: objective {losses[0]:.4f} "
                  f"(population best {losses[1:].min():.4f}), {history[-1]['wall_s']:.1f} s",
                  file=sys.stderr, flush=True)
    hist = pd.DataFrame(history)
    meta = {"config": resolved.config.model_dump(mode="python"), "config_hash": resolved.digest,
            "search": list(space.keys)}
    results.write_table(out / HISTORY, hist, meta)
    fig = learning_curve(hist, space.keys, f"{resolved.config.name}: {tune.objective}")
    fig.savefig(out / CURVE, metadata={"Software": None})
    tuned_value = space.values(np.asarray(state.mean))
    summaries = {}
    for label, value in (("start", None), ("tuned", tuned_value)):
        data = experiment_data(resolved, space, value, f"{resolved.config.name}_{label}")
        ev = cfg.resolve(cfg.validate_data(data))
        if label == "tuned":
            storage.atomic_write_text(out / TUNED, "# tuned by python -m jaxcr.tune "
                                      f"(config digest {resolved.digest[:12]})\n"
                                      + yaml.safe_dump(data, sort_keys=False))
        folder = out / EVALUATION / label
        runner.run(ev, folder, resume=resume and folder.exists(), progress=False)
        summaries[label] = results.load(folder).summary()
    storage.atomic_write_text(out / "evaluation.md",
                              evaluation_markdown(summaries["start"], summaries["tuned"]))
    manifest["complete"] = True
    storage.write_manifest(out, manifest)
    return hist
