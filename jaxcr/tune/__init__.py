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

The package has one module per job: ``space`` (the ``tune:`` section's models and the
search space), ``loop`` (the population's evaluation through ``runner.plan_lanes``, the
Ray pool, checkpoints and the tune run), ``report`` (the learning curve and the
evaluation table) and ``cli`` (``python -m jaxcr.tune``). This ``__init__`` only gathers
their public names.
"""

from jaxcr.tune.cli import main
from jaxcr.tune.loop import (CURVE, EVALUATION, HISTORY, HISTORY_COLUMNS, OUTCOME_FIELDS,
                             STATE, TUNED, RayPopulation, Tuner, experiment_data, history_row,
                             run, worker)
from jaxcr.tune.report import evaluation_markdown, learning_curve
from jaxcr.tune.space import (Evaluation, SearchParam, Space, Tune, TuneConfig, Weights, check,
                              make_space)

__all__ = ["CURVE", "EVALUATION", "HISTORY", "HISTORY_COLUMNS", "OUTCOME_FIELDS", "STATE",
           "TUNED", "Evaluation", "RayPopulation", "SearchParam", "Space", "Tune",
           "TuneConfig", "Tuner", "Weights", "check", "evaluation_markdown",
           "experiment_data", "history_row", "learning_curve", "main", "make_space", "run",
           "worker"]
