"""Tune planner parameters with evolution strategies: ``python -m jaxcr.tune CONFIG``.

Usage::

    python -m jaxcr.tune CONFIG [--out DIR] [--set key.path=value ...] [--resume] [--quiet]
                         [--backend ray [--address ADDR]]

A tune config is an experiment config (``jaxcr.config``: scenario, preset, options,
variants, paper) plus a ``tune:`` section::

    tune:
      objective: planner          # planner | paper_match (jaxcr.objectives)
      iterations: 50
      population: 32              # candidates per iteration (antithetic pairs x 2)
      rounds: 256                 # rounds per candidate and variant per iteration
      seed: 100                   # seed of the tuning targets (fresh rounds every iteration)
      learning_rate: 0.05         # Adam on the search mean (u in [0, 1]^D), cosine decay
      learning_rate_decay: 0.1    # ... to this fraction at the last iteration
      sigma: 0.1                  # initial search width (units of u)
      sigma_learning_rate: 0.1
      search:                     # any subset of Params leaves, in [low, high]
        - {name: k_rot, low: 0.2, high: 20, log: true}                  # shared
        - {name: k_atto, low: 0.2, high: 20, variants: [with_posture]}  # one variant
      weights: {encircled: 1.0, collision_free: 0.5, axis_error: 0.1, steps: 0.1}
      evaluation: {seed: 1, rounds: 1000}   # held-out seed of the final evaluation

Iteration ``i`` plans every candidate (plus the current mean, which the history
reports) on the same rounds ``i R .. (i + 1) R - 1`` of ``tune.seed`` (common random
targets within an iteration, fresh targets across iterations) as one batched
``engine.run`` per group of variants sharing ``Options``; PGPE (``jaxcr.es``) estimates
the gradient of the objective from the candidates' losses and Adam applies it.

Output folder (default ``results/<name>/``), every file written atomically::

    manifest.json      config digest; complete when the evaluation is written
    state.json         checkpoint after every iteration (--resume continues from it)
    history.parquet    one row per iteration (HISTORY_COLUMNS + tuned values + metrics)
    learning_curve.png
    tuned.yaml         an experiment config: the base config with the tuned values in its
                       variants' params, seed/rounds of the evaluation
    evaluation/start/, evaluation/tuned/   experiment result folders (held-out seed)
    evaluation.md      start versus tuned, the summaries side by side

``python -m jaxcr.experiment tuned.yaml`` reproduces ``evaluation/tuned`` exactly.
``--backend ray`` plans each iteration's population on a pool of Ray actors
(``RayPopulation``: ``distributed.shards`` actors, or the cluster's CPUs over
``distributed.cpus_per_shard``), each compiling once; the history is the local run's.
Exit status as ``jaxcr.experiment``: 0 done; 2 bad input; 130/143 interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import signal
import sys
import time
from pathlib import Path
from typing import Annotated, Literal

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pandas as pd
import yaml
from matplotlib.figure import Figure
from pydantic import Field

from jaxcr import (cli, distributed, engine, es, objectives, results, runner, runtime,
                   storage)
from jaxcr import config as cfg
from jaxcr import planner as pl
from jaxcr.errors import ConfigError, show, suggest
from jaxcr.params import Params

ParamName = Literal[tuple(f.name for f in dataclasses.fields(Params))]  # type: ignore[valid-type]
STATE = "state.json"
HISTORY = "history.parquet"
TUNED = "tuned.yaml"
CURVE = "learning_curve.png"
EVALUATION = "evaluation"
#: ``history.parquet``'s fixed columns; then ``value/<param>`` per tuned value and
#: ``<metric>/<variant>`` for the current mean's success_rate, collision_free_rate,
#: encircled_rate, axis_error, steps, max_dq on the iteration's targets.
HISTORY_COLUMNS = ("iteration", "objective", "population_min", "population_mean", "wall_s")


# ------------------------------------------------------------------------------ config


class SearchParam(cfg._Model):
    """One searched ``Params`` leaf: ``[low, high]``, in log space if ``log``; shared by
    every variant, or only by ``variants``."""

    name: ParamName
    low: cfg.PosFloat
    high: cfg.PosFloat
    log: bool = True
    variants: list[str] = []


class Evaluation(cfg._Model):
    """The final evaluation of start versus tuned values (a held-out seed)."""

    seed: Annotated[int, Field(ge=0, lt=2**31)] = 1
    rounds: cfg.PosInt = 1000


class Weights(cfg._Model):
    """``objectives.PlannerWeights`` (the ``planner`` objective)."""

    encircled: Annotated[float, Field(ge=0)] = 1.0
    collision_free: Annotated[float, Field(ge=0)] = 0.5
    axis_error: Annotated[float, Field(ge=0)] = 0.1
    steps: Annotated[float, Field(ge=0)] = 0.1
    steps_scale: cfg.PosFloat = 100.0


class Tune(cfg._Model):
    """The ``tune:`` section (module docstring)."""

    objective: Literal["planner", "paper_match"] = "planner"
    iterations: cfg.PosInt = 50
    population: Annotated[int, Field(ge=2)] = 32
    rounds: cfg.PosInt = 256
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 100
    learning_rate: cfg.PosFloat = 0.05
    learning_rate_decay: Annotated[float, Field(ge=0, le=1)] = 0.1
    sigma: cfg.PosFloat = 0.1
    sigma_learning_rate: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.1
    search: Annotated[list[SearchParam], Field(min_length=1)]
    weights: Weights = Weights()
    evaluation: Evaluation = Evaluation()


class TuneConfig(cfg.Config):
    """An experiment config with a ``tune:`` section (``rounds``, unused by the tuning,
    defaults to ``tune.evaluation.rounds``)."""

    tune: Tune

    def model_post_init(self, _context) -> None:
        if self.rounds is None:
            object.__setattr__(self, "rounds", self.tune.evaluation.rounds)


# ------------------------------------------------------------------------------ the space


@dataclasses.dataclass(frozen=True)
class Space:
    """The searched coordinates: ``u in [0, 1]^D`` <-> ``Params`` values per variant.

    Attributes:
      names: ``(D,)`` the searched leaves. keys: ``(D,)`` their history names
        (``k_rot`` or ``k_atto@with_posture``).
      low, high: ``(D,)`` bounds. log: ``(D,)`` log-space interpolation.
      applies: ``(D, V)`` bool, which variants each coordinate sets.
      u0: ``(D,)`` the start values' coordinates.
    """

    names: tuple[str, ...]
    keys: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    log: np.ndarray
    applies: np.ndarray
    u0: np.ndarray

    def values(self, u: np.ndarray) -> np.ndarray:
        """``(..., D)`` Params values of coordinates ``u``."""
        u = np.clip(np.asarray(u, np.float64), 0.0, 1.0)
        lin = self.low + u * (self.high - self.low)
        lg = np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        return np.where(self.log, lg, lin)

    def coordinates(self, values: np.ndarray) -> np.ndarray:
        """Inverse of ``values``."""
        v = np.asarray(values, np.float64)
        lin = (v - self.low) / (self.high - self.low)
        lg = (np.log(v) - np.log(self.low)) / (np.log(self.high) - np.log(self.low))
        return np.where(self.log, lg, lin)

    def params(self, variants, value: np.ndarray) -> list[Params]:
        """Each variant's ``Params`` with the searched values ``(D,)`` applied."""
        out = []
        for j, v in enumerate(variants):
            changes = {n: float(x) for n, x, a in zip(self.names, value, self.applies[:, j]) if a}
            out.append(v.params.replace(**changes))
        return out


def make_space(resolved: cfg.Resolved) -> Space:
    """The ``Space`` of ``tune.search`` (``ConfigError`` on a bad entry)."""
    tune = resolved.config.tune
    names_v = resolved.variant_names
    names, keys, lows, highs, logs, applies, starts = [], [], [], [], [], [], []
    for i, sp in enumerate(tune.search):
        where = f"tune.search.{i}"
        for k, vn in enumerate(sp.variants):
            if vn not in names_v:
                raise ConfigError(f"{where}.variants.{k}",
                                  f"unknown variant {vn!r}{suggest(vn, names_v)}")
        if not sp.low < sp.high:
            raise ConfigError(where, f"expected low < high, got [{sp.low}, {sp.high}]")
        mask = np.array([not sp.variants or n in sp.variants for n in names_v])
        key = sp.name if not sp.variants else f"{sp.name}@{'+'.join(sp.variants)}"
        if key in keys:
            raise ConfigError(where, f"duplicate search entry {key!r}")
        for j in np.flatnonzero(mask):
            for other in range(len(names)):
                if names[other] == sp.name and applies[other][j]:
                    raise ConfigError(where, f"{sp.name} of variant {names_v[j]!r} is searched "
                                      f"twice (also tune.search.{other})")
        start = {float(getattr(resolved.variants[j].params, sp.name)) for j in np.flatnonzero(mask)}
        if len(start) != 1:
            raise ConfigError(where, f"expected one start value of {sp.name} for the variants it "
                              f"sets, got {sorted(start)}")
        x0 = start.pop()
        if not sp.low <= x0 <= sp.high:
            raise ConfigError(where, f"expected the start value {sp.name} = {x0} within "
                              f"[{sp.low}, {sp.high}]")
        names.append(sp.name)
        keys.append(key)
        lows.append(sp.low)
        highs.append(sp.high)
        logs.append(sp.log)
        applies.append(mask)
        starts.append(x0)
    space = Space(tuple(names), tuple(keys), np.array(lows), np.array(highs), np.array(logs),
                  np.array(applies), np.zeros(len(names)))
    return dataclasses.replace(space, u0=space.coordinates(np.array(starts)))


def check(resolved: cfg.Resolved) -> Space:
    """Tune-specific cross-field checks; returns the search space."""
    config = resolved.config
    tune = config.tune
    if config.scenario.kind != "box":
        raise ConfigError("scenario.kind", "expected 'box' for tuning (fresh random targets "
                          f"every iteration), got {config.scenario.kind!r}")
    if tune.population % 2:
        raise ConfigError("tune.population", f"expected an even number (antithetic pairs), "
                          f"got {tune.population}")
    if tune.evaluation.seed == tune.seed:
        raise ConfigError("tune.evaluation.seed", f"expected a seed other than tune.seed "
                          f"(held out from tuning), got {tune.evaluation.seed}")
    if tune.objective == "paper_match":
        missing = [n for n in resolved.variant_names if n not in config.paper]
        if missing:
            raise ConfigError("paper", f"expected the paper's numbers for every variant of "
                              f"objective paper_match, missing {show(missing)}")
    return make_space(resolved)


# ------------------------------------------------------------------------------ evaluation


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
        self.groups = runner.group_variants(resolved.variants)
        self.settings = engine.settings(resolved.config.engine)
        self.paper = np.array([[np.nan if x is None else x for x in (
            resolved.config.paper[n].success_rate, resolved.config.paper[n].axis_error,
            resolved.config.paper[n].steps)] if n in resolved.config.paper else [np.nan] * 3
            for n in resolved.variant_names], np.float64)
        w = tune.weights
        self.weights = objectives.PlannerWeights(w.encircled, w.collision_free, w.axis_error,
                                                 w.steps, w.steps_scale)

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
        iteration's rounds, each ``(M, V, R)``. Candidates are independent: any split of
        ``u`` over processes gives the same rows (``ActorPool``)."""
        res = self.resolved
        rounds = self.rounds(iteration)
        ts = runner.round_targets(res, rounds, seed=self.tune.seed)
        q0 = runner.start_configurations(res, rounds)
        values = self.space.values(u)
        n_m, n_r, n_v = len(values), len(rounds), len(res.variants)
        per_member = [self.space.params(res.variants, val) for val in values]
        out = {f: np.zeros((n_m, n_v, n_r)) for f in OUTCOME_FIELDS}
        for group in self.groups:
            lanes_p = [per_member[m][j] for m in range(n_m) for j in group]
            k = len(lanes_p)
            v0 = res.variants[group[0]]
            o = engine.run(pl.make(v0.robot, v0.options), np.tile(q0, (k, 1)),
                           engine.tile(ts.targets, k),
                           Params.stack(lanes_p, n_r, res.dtype), self.settings)
            for f in OUTCOME_FIELDS:
                arr = np.asarray(getattr(o, f), np.float64).reshape(n_m, len(group), n_r)
                out[f][:, group, :] = arr
        return out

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


def evaluation_markdown(start: pd.DataFrame, tuned: pd.DataFrame) -> str:
    """Start versus tuned summaries (``results.summarize``) with their 95 % intervals."""
    def rate(r, k):
        return f"{r[k]:.1%} [{r[k + '_lo']:.1%}, {r[k + '_hi']:.1%}]"

    def mean(r, k, spec):
        return "–" if math.isnan(r[k]) else f"{r[k]:{spec}} ± {r[k + '_ci']:{spec}}"

    lines = ["| variant | params | success | collision-free | encircled | axis error | steps |",
             "|---|---|---|---|---|---|---|"]
    for (_, a), (_, b) in zip(start.iterrows(), tuned.iterrows()):
        for label, r in (("start", a), ("tuned", b)):
            lines.append(f"| {r['variant']} | {label} | {rate(r, 'success_rate')} | "
                         f"{rate(r, 'collision_free_rate')} | {rate(r, 'encircled_rate')} | "
                         f"{mean(r, 'axis_error', '.4f')} | {mean(r, 'steps', '.1f')} |")
    return "\n".join(lines) + "\n"


def learning_curve(history: pd.DataFrame, keys: tuple[str, ...], title: str) -> Figure:
    """(a) the objective of the mean and the population per iteration; (b) the tuned
    values (log scale)."""
    fig = Figure(figsize=(11.0, 4.2), dpi=120, layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2)
    it = history["iteration"].to_numpy()
    ax_a.plot(it, history["objective"], "k-", lw=1.6, label="current mean")
    ax_a.plot(it, history["population_mean"], color="tab:blue", lw=1.0, label="population mean")
    ax_a.plot(it, history["population_min"], color="tab:green", lw=1.0, label="population best")
    ax_a.set_xlabel("iteration")
    ax_a.set_ylabel("objective (lower is better)")
    ax_a.grid(alpha=0.3)
    ax_a.legend(fontsize=8)
    ax_a.set_title("(a) objective on each iteration's targets", fontsize=10)
    for k in keys:
        ax_b.plot(it, history[f"value/{k}"], lw=1.3, label=k)
    ax_b.set_yscale("log")
    ax_b.set_xlabel("iteration")
    ax_b.set_ylabel("value")
    ax_b.grid(alpha=0.3, which="both")
    ax_b.legend(fontsize=8)
    ax_b.set_title("(b) tuned values (the search mean)", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return fig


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


# ------------------------------------------------------------------------------ CLI


def _parser() -> argparse.ArgumentParser:
    p = cli.Parser(prog="python -m jaxcr.tune", description=__doc__.split("\n\n")[0])
    p.add_argument("config", help="YAML tune config (see configs/tune_*.yaml)")
    p.add_argument("--out", help="output directory (default: results/<name>/)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value, YAML syntax (repeatable)")
    p.add_argument("--resume", action="store_true", help="continue the tune run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    cli.add_backend_arguments(p, "where each iteration's population is planned "
                              "(default: here)")
    return p


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        config = cfg.parse(args.config, args.set, model=TuneConfig)
        runtime.configure_engine(config.precision, config.engine)
        resolved = cfg.resolve(config)
        check(resolved)
        out = Path(args.out) if args.out else Path("results") / config.name
        storage.check_out_dir(out, resolved.digest, args.resume)
    except (ConfigError, storage.OutDirError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, cli.raise_interrupted)
    t0 = time.perf_counter()
    population = None
    try:
        if args.backend == "ray":
            population = RayPopulation(resolved, args.address)
        hist = run(resolved, out, resume=args.resume, progress=not args.quiet,
                   population=population)
    except distributed.BackendError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (cli.Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, cli.Interrupted) else signal.SIGINT
        print(f"interrupted: the last finished iteration is kept in {out}; rerun with "
              "--resume to continue", file=sys.stderr, flush=True)
        return 128 + int(signum)
    finally:
        if population is not None:
            population.close()
    print((out / "evaluation.md").read_text(), end="")
    print(f"{len(hist)} iterations in {time.perf_counter() - t0:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
