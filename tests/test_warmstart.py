"""jaxcr.warmstart: traced programs kept on disk and read back instead of traced."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import engine, planner, presets, scenarios, warmstart
from jaxcr.params import Options, Params
from jaxcr.robot import Robot


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setattr(warmstart, "folder", lambda: tmp_path)
    return tmp_path


def _fn(calls):
    def f(x, tree):
        calls.append(1)  # runs once per trace
        return {"sum": x + tree["a"], "scaled": (x * tree["k"],)}
    return f


ARGS = (jnp.arange(3.0), {"a": jnp.ones(3), "k": jnp.asarray(2.0)})


def test_a_program_is_read_back_instead_of_traced(store):
    calls = []
    lowered, _, hit = warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    assert not hit and len(calls) == 1 and len(list(store.glob("*.jaxexport"))) == 1
    first = lowered.compile()(*ARGS)
    lowered, _, hit = warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    assert hit and len(calls) == 1  # read, not traced
    second = lowered.compile()(*ARGS)
    assert jax.tree.structure(first) == jax.tree.structure(second)
    for a, b in zip(jax.tree.leaves(first), jax.tree.leaves(second)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(second["scaled"][0], [0.0, 2.0, 4.0])


def test_other_settings_shapes_or_sources_are_other_programs(store, monkeypatch):
    calls = []
    warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 2))  # other settings
    longer = (jnp.arange(4.0), {"a": jnp.ones(4), "k": jnp.asarray(2.0)})
    warmstart.lower(_fn(calls), longer, "test fn", ("settings", 1))  # other shapes
    warmstart.source_digest()  # (cached) then a changed source tree:
    monkeypatch.setattr(warmstart, "source_digest", lambda: "another version")
    warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    assert len(calls) == 4 and len(list(store.glob("*.jaxexport"))) == 4


def test_without_settings_or_store_nothing_is_kept(store, monkeypatch):
    calls = []
    warmstart.lower(_fn(calls), ARGS, "test fn", None)
    warmstart.lower(_fn(calls), ARGS, "test fn", None)
    assert len(calls) == 2 and not list(store.glob("*"))
    monkeypatch.setattr(warmstart, "folder", lambda: None)
    warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    assert len(calls) == 3 and not list(store.glob("*"))


def test_the_store_is_off_with_the_compilation_cache_or_the_variable(monkeypatch, tmp_path):
    monkeypatch.setattr(warmstart, "_cache_dir", lambda: str(tmp_path / "xla"))
    monkeypatch.delenv(warmstart.ENV, raising=False)
    assert warmstart.folder() == tmp_path / ("xla" + warmstart.SUFFIX)
    monkeypatch.setenv(warmstart.ENV, "0")
    assert warmstart.folder() is None
    monkeypatch.delenv(warmstart.ENV)
    monkeypatch.setattr(warmstart, "_cache_dir", lambda: None)
    assert warmstart.folder() is None


@pytest.mark.parametrize("damage", [b"", b"not a pickle", None])
def test_a_damaged_file_is_traced_again_and_replaced(store, damage):
    calls = []
    warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    (path,) = store.glob("*.jaxexport")
    blob = path.read_bytes()
    path.write_bytes(blob[: len(blob) // 2] if damage is None else damage)  # cut or junk
    lowered, _, hit = warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))
    assert not hit and len(calls) == 2
    np.testing.assert_array_equal(lowered.compile()(*ARGS)["sum"], [1.0, 2.0, 3.0])
    assert warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", 1))[2]  # rewritten
    assert not list(store.glob(".tmp-*"))  # no temporary file left behind


def test_unpicklable_settings_are_not_kept(store):
    calls = []
    warmstart.lower(_fn(calls), ARGS, "test fn", (lambda: 0,))
    assert len(calls) == 1 and not list(store.glob("*.jaxexport"))


def test_the_store_keeps_the_newest_files(store, monkeypatch):
    monkeypatch.setattr(warmstart, "MAX_FILES", 2)
    calls = []
    for i in range(4):
        warmstart.lower(_fn(calls), ARGS, "test fn", ("settings", i))
    assert len(list(store.glob("*.jaxexport"))) == 2


def test_the_planner_loop_is_read_back_with_the_same_plans(store, monkeypatch):
    """engine.run in a process that has not traced the planner (its program caches
    cleared) reads the traced loop from the store, and plans bitwise the same."""
    robot, p = Robot(), presets.preset("paper_best")
    plan = planner.make(robot, Options(n_grasp=2, **{**p["options"], "max_steps": 20}))
    targets = scenarios.box_targets(0, np.arange(4), r_tar=0.12, dtype=np.float64).targets
    q0 = np.tile(scenarios.C0_SPATIAL, (4, 1))
    params = Params(**p["params"])
    first = engine.run(plan, q0, targets, params)
    assert {f.name.split("-")[0] for f in store.glob("*.jaxexport")} == {"planner", "outcome"}
    engine._programs.cache_clear()
    engine._outcome.cache_clear()
    traced = []
    real = warmstart._export
    monkeypatch.setattr(warmstart, "_export", lambda *a: traced.append(1) or real(*a))
    again = engine.run(plan, q0, targets, params)
    assert not traced
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
