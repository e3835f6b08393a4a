"""Config loading, ``--set`` overrides, validation messages and variant resolution (in-process,
no planning)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from jaxcr import config as cfg
from jaxcr import presets, scenarios
from jaxcr.params import CHOICES, PAPER_CHOICES, Options, Params

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"

SMALL = """\
seed: 0
rounds: 8
chunk_size: 4
scenario: {kind: box, r_tar: 0.12}
options: {max_steps: 100}
variants:
  - {name: with_posture, params: {k_atto: 2.0}}
  - {name: without_posture, params: {k_atto: 0.0}}
"""


def write(tmp_path: Path, text: str, name: str = "small.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(path: Path, overrides: list[str] = ()) -> str:
    with pytest.raises(cfg.ConfigError) as info:
        cfg.load(path, list(overrides))
    text = str(info.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_configs_load_and_resolve(path):
    if "tune" in cfg.read_mapping(path):  # a tuner config: jaxcr.tune's model
        from jaxcr.tune import TuneConfig

        resolved = cfg.resolve(cfg.parse(path, model=TuneConfig))
    else:
        resolved = cfg.load(path)
    assert resolved.config.name == path.stem
    assert resolved.variant_names == [v.name for v in resolved.config.variants]
    # r_tar 0.12 and 0.16 (eq. 23)
    assert all(v.options.n_grasp == 3 for v in resolved.variants)
    assert all(v.robot == resolved.robot for v in resolved.variants)


def test_resolved_is_frozen_and_its_digest_is_the_run_identity(tmp_path):
    path = write(tmp_path, SMALL)
    a = cfg.load(path)
    with pytest.raises(Exception):
        a.n_rounds = 3  # frozen
    assert cfg.resolve(a.config).digest == a.digest  # resolving again: the same run
    assert cfg.load(path, ["seed=1"]).digest != a.digest


def test_table3_config_matches_the_paper():
    resolved = cfg.load(CONFIGS / "table3.yaml")
    config = resolved.config
    with_p, without_p = resolved.variants
    assert resolved.n_rounds == 1000 and config.scenario.kind == "box"
    assert resolved.c0 == (0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2)
    assert (with_p.params.k_atto, without_p.params.k_atto) == (2.0, 0.0)
    assert with_p.options == without_p.options  # one engine for both
    assert config.paper["with_posture"].success_rate == 0.978
    assert config.paper["without_posture"].steps == 208.75
    literal = cfg.load(CONFIGS / "table3_literal.yaml").variants[0]
    assert literal.options.repulsion_distance == presets.PRESETS["literal"]["options"]["repulsion_distance"]


def test_fixed_scenarios_default_their_round_count():
    assert cfg.load(CONFIGS / "table2.yaml").n_rounds == 3
    planar = cfg.load(CONFIGS / "planar.yaml")
    assert planar.n_rounds == 3 and planar.config.trajectories.rounds == [0, 1, 2]
    assert planar.c0 == (0.0, -0.2, 0.0, 0.15, 0.0, 0.15, 0.0, 0.2)
    assert cfg.load(CONFIGS / "planar_016.yaml").config.scenario.r_tar == 0.16
    # without c0 the scenario kind's C0
    assert cfg.load(CONFIGS / "planar.yaml", ["c0=null"]).c0 == planar.c0


def _make_sweep():
    spec = importlib.util.spec_from_file_location("make_sweep", ROOT / "experiments" / "make_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sweep_changes_one_choice_at_a_time():
    assert (CONFIGS / "sweep.yaml").read_text() == _make_sweep().sweep_yaml(), (
        "configs/sweep.yaml is stale: python experiments/make_sweep.py > configs/sweep.yaml")
    resolved = cfg.load(CONFIGS / "sweep.yaml")
    by_name = {v.name: v for v in resolved.variants}
    best = by_name["paper_best/with_posture"].options
    numeric = {"dt=2.5e-4": ("dt", 2.5e-4), "dt=1.0e-3": ("dt", 1.0e-3),
               "max_joint_step=0.02": ("max_joint_step", 0.02)}
    expected = {"paper_best", "literal", "physical"} | set(numeric) | {
        f"{f}={v}" for f, vals in PAPER_CHOICES.items() for v in vals if v != getattr(best, f)
    }
    assert {n.split("/")[0] for n in by_name} == expected
    best_params = by_name["paper_best/with_posture"].params
    for name, v in by_name.items():
        head, posture = name.split("/")
        assert v.params.k_atto == (2.0 if posture == "with_posture" else 0.0)
        changed = [f for f in CHOICES if getattr(v.options, f) != getattr(best, f)]
        if head in numeric:
            field, value = numeric[head]
            assert changed == [] and getattr(v.params, field) == value
            assert v.params.replace(**{field: getattr(best_params, field)}).replace(
                k_atto=best_params.k_atto) == best_params
        elif "=" in head:
            field, value = head.split("=")
            assert changed == [field] and getattr(v.options, field) == value
    assert resolved.n_rounds == 1000


def test_resolution_order(tmp_path, monkeypatch):
    """(variant preset, else top-level preset) -> top-level options/params -> variant
    options/params: a variant's preset replaces the top-level one as a whole."""
    monkeypatch.setitem(presets.PRESETS, "literal", {
        "options": {"repulsion_distance": "centre", "posture_form": "torque"},
        "params": {"k_rep": 0.1, "k_rot": 1.5}})
    monkeypatch.setitem(presets.PRESETS, "paper_best", {
        "options": {"repulsion_distance": "cylinder"}, "params": {"k_rot": 3.0}})
    path = write(tmp_path, SMALL.replace(
        "options: {max_steps: 100}", "options: {max_steps: 100, repulsion_distance: axis}"
    ).replace(
        "variants:\n  - {name: with_posture, params: {k_atto: 2.0}}\n"
        "  - {name: without_posture, params: {k_atto: 0.0}}\n",
        "preset: literal\nparams: {k_rep: 0.7}\n"
        "variants:\n"
        "  - {name: top}\n"
        "  - {name: re_preset, preset: paper_best}\n"
        "  - {name: own, preset: paper_best, options: {repulsion_distance: surface},"
        " params: {k_rot: 0.9}}\n",
    ))
    top, re_preset, own = cfg.load(path).variants
    assert top.options.repulsion_distance == "axis"  # top-level options over the preset
    assert top.options.posture_form == "torque" and top.params.k_rot == 1.5  # the preset
    assert top.params.k_rep == 0.7  # top-level params over the preset
    # the variant's preset replaces literal: nothing of literal's is left ...
    assert re_preset.options.posture_form == Options().posture_form
    assert re_preset.params.k_rot == 3.0
    # ... and the top-level overrides still apply over it
    assert re_preset.options.repulsion_distance == "axis" and re_preset.params.k_rep == 0.7
    assert own.options.repulsion_distance == "surface" and own.params.k_rot == 0.9
    assert own.params.dt == Params().dt and own.options.max_steps == 100
    assert own.options.n_grasp == 3


def test_set_overrides(tmp_path):
    path = write(tmp_path, SMALL)
    resolved = cfg.load(path, [
        "rounds=100", "params.dt=1e-3", "variants.0.params.k_atto=0",
        "scenario.box.x=[0.2,0.3]", "robot.q_max=1.0", "params.max_joint_step=.inf",
        "name=other",
    ])
    config = resolved.config
    assert config.rounds == 100 and isinstance(config.rounds, int)
    assert config.params.dt == 1e-3 and isinstance(config.params.dt, float)
    assert config.variants[0].params.k_atto == 0.0
    assert config.scenario.box.x == [0.2, 0.3]
    assert config.name == "other"
    v = resolved.variants[0]
    assert v.robot.q_max == 1.0 and v.params.dt == 1e-3 and math.isinf(v.params.max_joint_step)


def test_name_defaults_to_file_stem_and_hash_tracks_changes(tmp_path):
    path = write(tmp_path, SMALL, "my_run.yaml")
    a, b = cfg.load(path), cfg.load(path)
    assert a.config.name == "my_run"
    assert a.digest == b.digest
    assert a.digest != cfg.load(path, ["seed=1"]).digest
    assert a.digest != cfg.load(path, ["params.k_rep=0.6"]).digest
    assert a.digest == cfg.load(path, ["limits.memory_gib=64"]).digest  # cost, not rows
    assert a.digest == cfg.load(path, ["engine.group=4"]).digest  # which lanes step together


def test_yaml_floats_and_duplicate_keys(tmp_path):
    assert cfg.parse_yaml("a: 1e-3\nb: 2\nc: .inf\nd: -1.5E+2", "x") == {
        "a": 1e-3, "b": 2, "c": math.inf, "d": -150.0}
    assert "duplicate key 'rounds'" in error_of(write(tmp_path, SMALL + "rounds: 3\n"))


@pytest.mark.parametrize(
    "overrides, expected",
    [
        (["roundz=3"], "roundz: unknown key; did you mean 'rounds'?"),
        (["scenario.r_tarr=0.1"], "scenario.r_tarr: unknown key; did you mean 'r_tar'?"),
        (["variants.0.params.k_attoo=1"], "variants.0.params.k_attoo: unknown key; did you mean 'k_atto'?"),
        (["options.n_grasp=2"], "options.n_grasp: not settable"),
        (["rounds=abc"], "rounds: expected a valid integer, got 'abc'"),
        (["rounds=1.5"], "rounds: expected a valid integer, got 1.5"),
        (["rounds=0"], "rounds: expected a value > 0, got 0"),
        (["chunk_size=-1"], "chunk_size: expected a value > 0, got -1"),
        (["options.max_steps=0"], "options.max_steps: expected a value > 0, got 0"),
        (["params.k_atto=-1"], "params.k_atto: expected a value >= 0.0, got -1"),
        (["params.dt=0"], "params.dt: expected a value > 0.0, got 0"),
        (["params.dt=.inf"], "params.dt: expected a finite number, got inf"),
        (["scenario.r_tar=0.05"], "scenario.r_tar: expected a radius in grasping.r_tar_range"),
        (["scenario.r_tar=0.3"], "scenario.r_tar: expected a radius that leaves a delivery segment"),
        (["scenario.box.x=[0.4,0.2]"], "scenario.box.x: expected min <= max, got [0.4, 0.2]"),
        (["scenario.box.z=[0.4]"], "scenario.box.z: expected a list of at least 2 items, got [0.4]"),
        (["scenario.axis_angle=[1.0,0.5]"], "scenario.axis_angle: expected min <= max"),
        (["c0=[0,0]"], "c0: expected 8 joint angles"),
        (["c0=[0,0,1.2,0,0,0,0,0]"], "c0.2: expected |angle| <= q_max = 1.0472 rad, got 1.2"),
        (["preset=paper_bets"], "preset: expected 'literal'"),
        (["variants.1.preset=x"], "variants.1.preset: expected 'literal'"),
        (["options.posture_form=flipped"],
         "options.posture_form: expected 'printed', 'negated', 'torque', 'potential' or 'hinge'"),
        (["variants.1.name=with_posture"], "variants.1.name: duplicate variant name 'with_posture'"),
        (["trajectories.variants=[with_postur]"], "trajectories.variants.0: unknown variant 'with_postur'; did you mean 'with_posture'?"),
        (["trajectories.rounds=[8]"], "trajectories.rounds.0: expected a round in [0, 8), got 8"),
        (["paper.withposture.steps=3"], "paper.withposture: unknown variant 'withposture'; did you mean 'with_posture'?"),
        (["precision=float16"], "precision: expected 'auto', 'float32' or 'float64', got 'float16'"),
        (["variants=[]"], "variants: expected a list of at least 1 items, got []"),
        (["rounds"], "--set: expected key.path=value, got 'rounds'"),
        (["=3"], "--set: expected a non-empty dotted key path, got '=3'"),
        (["scenario..r_tar=3"], "--set: expected a non-empty dotted key path"),
        (["variants.2.name=x"], "--set: 'variants.2.name=x': index 2 out of range (variants has 2 items)"),
        (["variants.first.name=x"], "expected a list index after variants, got 'first'"),
        (["rounds.x=3"], "--set: 'rounds.x=3': rounds is not a mapping or list"),
        (["scenario.box.x=[0.2, 0.4"], "--set scenario.box.x: invalid YAML"),
    ],
)
def test_errors_are_one_line_with_the_field(tmp_path, overrides, expected):
    assert expected in error_of(write(tmp_path, SMALL), overrides)


def test_file_errors(tmp_path):
    assert error_of(tmp_path / "nope.yaml").startswith("config: cannot read")
    assert error_of(tmp_path).startswith("config: cannot read")  # a directory
    assert "invalid YAML at line 3, column 5: expected ',' or ']'" in error_of(write(tmp_path, "rounds: 3\nseed: [1, 2\nname: x\n"))
    assert "expected a mapping at the top level" in error_of(write(tmp_path, "- 1\n- 2\n"))
    table2 = CONFIGS / "table2.yaml"
    assert "rounds: expected 3 (scenario.kind table2" in error_of(table2, ["rounds=5"])
    assert "rounds: expected a positive integer" in error_of(write(tmp_path, "seed: 1\n"))


def test_trajectory_recording_is_bounded():
    rounds = list(range(cfg.MAX_TRAJECTORY_ROUNDS + 1))
    with pytest.raises(Exception, match="at most 256"):
        cfg.load(CONFIGS / "smoke.yaml", [f"trajectories.rounds={rounds}"])


# ------------------------------------------------------------------------------ issue 12


def test_yaml_is_bounded_in_size_and_alias_expansion(tmp_path):
    """A "billion laughs" document is refused before it is built (linear time), yet a
    few aliases (shared variant settings) are fine."""
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    bomb = "\n".join(lines) + "\n"
    with pytest.raises(cfg.ConfigError, match="expected YAML of at most 100000 nodes"):
        cfg.parse_yaml(bomb, "x")
    with pytest.raises(cfg.ConfigError, match="expected at most 1000000 characters"):
        cfg.parse_yaml("a: " + "1" * cfg.MAX_YAML_CHARS, "x")
    shared = SMALL.replace("variants:\n", "common: &common {k_rep: 0.6}\nvariants:\n")
    shared = shared.replace("params: {k_atto: 2.0}", "params: *common")
    assert "common: unknown key" in error_of(write(tmp_path, shared))  # parsed, then validated
    assert cfg.parse_yaml("a: &x [1, 2]\nb: *x\n", "x") == {"a": [1, 2], "b": [1, 2]}


def test_grid_scenario_counts_its_points(tmp_path):
    path = write(tmp_path, SMALL.replace("rounds: 8\n", "").replace(
        "scenario: {kind: box, r_tar: 0.12}",
        "scenario: {kind: grid, r_tar: 0.12, grid: {x: 3, y: 2, z: 2, axis_angle: 2}}"))
    resolved = cfg.load(path)
    assert resolved.n_rounds == 3 * 2 * 2 * 2 and resolved.c0 == scenarios.C0_SPATIAL
    assert "rounds: expected 24 (scenario.kind grid has 24 fixed targets)" in error_of(
        path, ["rounds=8"])
    assert "scenario.grid.x: expected a value > 0, got 0" in error_of(path, ["scenario.grid.x=0"])


def test_a_variant_may_start_from_its_own_c0(tmp_path):
    own = [0.0, 0.1, 0.0, 0.1, 0.0, 0.1, 0.0, 0.1]
    resolved = cfg.load(write(tmp_path, SMALL), [f"variants.1.c0={own}"])
    assert resolved.variants[0].c0 == resolved.c0 == scenarios.C0_SPATIAL
    assert resolved.variants[1].c0 == tuple(own)
    assert resolved.variants[1].to_dict()["c0"] == own
    assert resolved.digest != cfg.load(write(tmp_path, SMALL)).digest
    path = write(tmp_path, SMALL)
    assert "variants.1.c0: expected 8 joint angles" in error_of(path, ["variants.1.c0=[0.1]"])
    assert "variants.0.c0.2: expected |angle| <= q_max" in error_of(
        path, ["variants.0.c0=[0,0,2,0,0,0,0,0]"])


def test_paper_values_apply_only_to_table3s_scenario():
    table3 = cfg.load(CONFIGS / "table3.yaml")
    assert cfg.paper_applies(table3.config, table3.robot) == (True, "")
    assert table3.paper == table3.config.paper
    for overrides, why in [
        (["scenario.r_tar=0.16"], "scenario.r_tar: 0.16, the paper's Table 3 has 0.12"),
        (["scenario.kind=grid", "rounds=null"], "scenario.kind: grid"),
        (["scenario.box.x=[0.2,0.3]"], "scenario.box.x: [0.2, 0.3]"),
        (["scenario.axis_angle=[0.5,1.0]"], "scenario.axis_angle"),
        (["robot.q_max=1.0"], "robot: differs from the paper's robot"),
        (["c0=null", "variants.1.c0=[0,0,0,0,0,0,0,0]"], "variants.1.c0: differs"),
        (["c0_perturbation=0.01"], "c0_perturbation: the paper's rounds all start at C0"),
    ]:
        other = cfg.load(CONFIGS / "table3.yaml", overrides)
        applies, reason = cfg.paper_applies(other.config, other.robot)
        assert not applies and why in reason, (overrides, reason)
        assert other.paper == {}
    # the target length is not in the paper; preset, params and rounds are what is compared
    same = cfg.load(CONFIGS / "table3.yaml", ["scenario.target_length=1.0", "preset=literal",
                                              "rounds=10", "params.dt=1e-3"])
    assert same.paper == same.config.paper


def test_invalid_starts_resample_is_for_box_only(tmp_path):
    path = write(tmp_path, SMALL)
    keep = cfg.load(path)
    assert keep.config.scenario.invalid_starts == "keep"
    assert cfg.load(path, ["scenario.invalid_starts=keep"]).digest == keep.digest
    resample = cfg.load(path, ["scenario.invalid_starts=resample"])
    assert resample.digest != keep.digest
    for kind in ("table2", "planar", "grid"):
        text = error_of(path, ["rounds=null", f"scenario.kind={kind}",
                               "scenario.invalid_starts=resample"])
        assert text.startswith("scenario.invalid_starts: expected keep for scenario.kind "
                               f"{kind}"), text
    assert "scenario.invalid_starts: expected 'keep' or 'resample', got 'drop'" in error_of(
        path, ["scenario.invalid_starts=drop"])
    table3 = CONFIGS / "table3.yaml"
    assert cfg.paper_applies(cfg.load(table3).config, cfg.load(table3).robot)[0]
    why = cfg.paper_applies(cfg.load(table3, ["scenario.invalid_starts=resample"]).config,
                            keep.robot)[1]
    assert why.startswith("scenario.invalid_starts: resample")
