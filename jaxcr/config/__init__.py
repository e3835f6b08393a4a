"""Experiment configuration: YAML file -> validated ``Config`` -> one frozen ``Resolved``.

A config file describes one experiment (docs in ``configs/*.yaml``)::

    name: table3            # default: the file's stem; output dir default results/<name>/
    seed: 0
    rounds: 1000            # rounds per variant; table2/planar: leave out (= their 3 targets)
    precision: auto         # float32 | float64 | auto (float64 on CPU, float32 on GPUs)
    chunk_size: 250         # rounds per Parquet part
    world: {period: 0.1, hold: 0.0, tumble_rate: 0.0, nutation: 90.0, drift_speed: 0.0,
            density: 2700.0, lookahead: 0.0}   # time and target motion (ours; deg/s, m/s)
    scenario: {kind: box, r_tar: 0.12, target_length: 0.5,
               box: {x: [0.2, 0.4], y: [-0.2, 0.2], z: [0.3, 0.4]},
               axis_angle: [0.5236, 1.0472], delivery_bends: [-0.2, 0.0, 0.2],
               grid: {x: 5, y: 5, z: 3, axis_angle: 1},   # grid: points per axis
               invalid_starts: keep}   # keep | resample (box: redraw targets on the arm)
    c0: [...]               # start configuration (default: the paper's C0 for the scenario)
    c0_perturbation: 0.0    # rad: each round starts at c0 + U(-w, w) per joint (robustness)
    robot: {}               # overrides of Robot's numeric fields
    preset: paper_best      # a name in jaxcr.presets.PRESETS
    options: {}             # overrides of Options (n_grasp is computed, not set)
    params: {}              # overrides of Params
    variants: [{name, preset?, options?, params?, c0?, world?}, ...]
    engine: {slots: null, chunk_steps: 8, group: null, cpu_devices: null, compilation_cache: true,
             compilation_cache_dir: null, cpu_fma: false}
    trajectories: {rounds: [], variants: []}   # rounds to record per step; [] variants = all
    limits: {memory_gib: 4.0}   # refuse runs estimated to need more (jaxcr.preflight)
    distributed: {shards: null, cpus_per_shard: 1, gpus_per_shard: 0, retries: 2}  # --backend ray
    paper: {variant_name: {success_rate, axis_error, steps}}   # the paper's Table 3
    obstacles: [{kind: sphere, centre: [x, y, z], radius: r},        # ours: static, base
                {kind: capsule, start: [...], end: [...], radius: r},  # frame, m (default
                {kind: box, centre: [...], half_extents: [hx, hy, hz],  # none)
                 rotation: [rx, ry, rz]}]   # rotation vector, rad (default axis-aligned)

``paper`` holds the paper's Table 3 numbers; they are shown beside ours only when the run
plans the paper's Table 3 scenario (``paper_applies``): otherwise the comparison would be
between different experiments.

Every variant is resolved in this order: its own ``preset`` if it names one, else the
top-level ``preset`` (a variant's preset replaces the top-level one: it is a whole reading)
-> top-level ``options``/``params`` -> the variant's ``options``/``params`` (and its
``world`` over the top-level ``world``);
its start configuration is its own ``c0``, else the top-level ``c0``, else the scenario
kind's C0.

Two stages: ``parse`` reads the file and type-checks it (pydantic, no jax arrays);
``resolve`` checks across fields (ranges, names, joint limits, ``r_tar``) and builds the
one frozen ``Resolved`` -- config, robot, every variant's ``Robot``/``Options``/``Params``,
round count, start configuration and digest -- that the runner, the metadata and
``--resume`` all use. ``load`` does both. (The command-line tools call
``runtime.configure`` between the two, before the first array exists.)

Every error is a ``errors.ConfigError`` whose text is one line ``path: what was
expected, got value``; nothing here touches the file system except reading the config.

The package has one module per job: ``yamlfile`` (the hardened YAML reader),
``models`` (the pydantic models of a config file, ``--set`` and ``parse``) and
``resolve`` (the cross-field checks and the one ``Resolved``). This ``__init__`` only
gathers their public names, so ``jaxcr.config.X`` is the one spelling callers use.
"""

from jaxcr.config.models import (MAX_GRID_POINTS, MAX_TRAJECTORY_ROUNDS, Box, Config,
                                 Distributed, Engine, Finite, Grid, Limits, OptionsOverrides,
                                 PaperRef, ParamsOverrides, PosFloat, PosInt, PresetName,
                                 Range, RobotOverrides, Scenario, Strict, Trajectories,
                                 Variant, World, WorldOverrides, apply_overrides, parse,
                                 validate_data, variant_c0)
from jaxcr.config.resolve import (LATER_DEFAULTS, Resolved, ResolvedVariant, load,
                                  paper_applies, paper_values, resolve)
from jaxcr.config.yamlfile import MAX_YAML_CHARS, MAX_YAML_NODES, parse_yaml, read_mapping
from jaxcr.config.reference import reference
from jaxcr.errors import ConfigError

__all__ = ["LATER_DEFAULTS", "MAX_GRID_POINTS", "MAX_TRAJECTORY_ROUNDS", "MAX_YAML_CHARS", "MAX_YAML_NODES",
           "Box", "Config", "ConfigError", "Distributed", "Engine", "Finite", "Grid", "Limits",
           "OptionsOverrides", "PaperRef", "ParamsOverrides", "PosFloat", "PosInt",
           "PresetName", "Range", "RobotOverrides", "Resolved", "ResolvedVariant", "Scenario",
           "Strict", "Trajectories", "Variant", "World", "WorldOverrides", "apply_overrides", "load", "paper_applies",
           "paper_values", "parse", "parse_yaml", "read_mapping", "reference", "resolve",
           "validate_data",
           "variant_c0"]
