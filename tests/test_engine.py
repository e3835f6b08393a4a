"""The batch driver (``jaxcr.engine``): batched plans equal one-lane plans, results do not
depend on the slots, the refills or the devices, ``record`` gives ``planner.rollout``'s
records (and ``jaxcr.rollout`` the API's), queue sizes, settings, and the compile
messages (``on_compile``: compiled, or loaded from the persistent compilation cache)."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

import jaxcr
from jaxcr import engine, planner, results, scenarios
from jaxcr.params import Params

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lanes import C0, OPTS, ROBOT, box, lane, plan1  # noqa: E402, F401  (fixtures)

#: 12 lanes in 8 slots (so slots are refilled); every test shares the compiled programs
SETTINGS = engine.Settings(slots=8, chunk_steps=16)


def run(q0, targets, params, settings=SETTINGS, **kw):
    out = engine.run(planner.make(ROBOT, OPTS), q0, targets, params, settings, **kw)
    return out._asdict()


def test_batched_engine_equals_one_target_plans(box, plan1):
    n = len(box.round)
    params = Params(k_atto=np.where(np.arange(n) % 2 == 0, 2.0, 0.0))  # scalars broadcast
    q0 = np.tile(np.asarray(C0), (n, 1))
    out = run(q0, box.targets, params)
    for i in range(n):
        ref = plan1(lane(box.targets, i), lane(params.broadcast(n), i))
        assert out["status"][i] == int(ref.status)
        assert out["steps"][i] == int(ref.steps)
        np.testing.assert_allclose(out["q"][i], ref.q, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(out["axis_error"][i], ref.axis_error, rtol=1e-9, atol=1e-12)




def test_results_do_not_depend_on_slots_or_refills(box):
    n = len(box.round)
    q0 = np.tile(np.asarray(C0), (n, 1))
    # 3 slots refilled every 5 steps, polled every 10, versus 8 slots every 16 steps
    a = run(q0, box.targets, Params(), engine.Settings(slots=3, chunk_steps=5, poll_steps=10))
    b = run(q0, box.targets, Params())
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)




def test_groups_skip_finished_slots_and_change_no_result(box):
    """Slots stepped in groups (``Settings.group``; the running plans packed first, the
    groups behind them skipped) give the same plans bit for bit: 8 slots in groups of 2
    (3 is not a divisor of 8: the largest that is, 2), and 8 slots in groups of 5 -> 4,
    against the 8 slots stepped at once."""
    n = len(box.round)
    q0 = np.tile(np.asarray(C0), (n, 1))
    params = Params(k_atto=np.where(np.arange(n) % 2 == 0, 2.0, 0.0))
    ref = run(q0, box.targets, params, engine.Settings(slots=8, chunk_steps=16, group=8))
    assert len(set(ref["steps"].tolist())) > 3  # plans of many lengths: a tail to skip
    for group in (3, 5):
        out = run(q0, box.targets, params, engine.Settings(slots=8, chunk_steps=16,
                                                            group=group))
        for k in ref:
            np.testing.assert_array_equal(out[k], ref[k], err_msg=f"group {group}: {k}")


def test_group_size_is_the_largest_divisor_of_the_slots():
    assert engine.group_size(64, None) == 64
    assert engine.group_size(64, 32) == 32 and engine.group_size(64, 100) == 64
    assert engine.group_size(8, 3) == 2 and engine.group_size(12, 5) == 4
    assert engine.group_size(7, 4) == 1  # a prime slot count: one lane at a time
    assert engine.default_group("cpu") == engine.DEFAULT_GROUP["cpu"]
    assert engine.default_group("gpu") is None


def test_record_equals_rollout(box):
    """The engine's per-step records are ``planner.rollout``'s, bit for bit, with fewer
    slots than plans (so records of refilled slots go to the right plans), the slots
    stepped one at a time (groups of 1: packed and skipped)."""
    n = 5
    targets = jax.tree.map(lambda a: a[:n], box.targets)
    params = Params(k_atto=np.where(np.arange(n) % 2 == 0, 2.0, 0.0))
    q0 = np.tile(np.asarray(C0), (n, 1))
    pl = planner.make(ROBOT, OPTS)
    out, traj = engine.record(pl, q0, targets, params, engine.Settings(slots=2, chunk_steps=7,
                                                                      group=1))
    ref = jax.jit(jax.vmap(lambda q, t, p: planner.rollout(ROBOT, q, t, p, OPTS)))(
        jnp.asarray(q0), targets, params.broadcast(n))
    for k, a, b in zip(planner.Trajectory._fields, traj, ref):
        np.testing.assert_array_equal(a, np.asarray(b), err_msg=k)
    plain = run(q0, targets, params)
    np.testing.assert_array_equal(out.steps, plain["steps"])




def test_non_finite_lane_stops_alone(box):
    n = len(box.round)
    q0 = np.tile(np.asarray(C0), (n, 1))
    clean = run(q0, box.targets, Params())
    k_rot = np.full(n, Params().k_rot)
    k_rot[3] = np.nan  # inject a NaN into one round's field
    out = run(q0, box.targets, Params(k_rot=k_rot))
    assert out["status"][3] == planner.NON_FINITE
    assert out["steps"][3] == 0 and np.all(np.isfinite(out["q"][3]))
    others = np.arange(n) != 3
    for k in out:
        np.testing.assert_array_equal(out[k][others], clean[k][others], err_msg=k)




def test_queue_sizes_are_powers_of_two_per_device():
    assert engine.queue_size(2000, engine.Settings(slots=256)) == (2048, 256)
    assert engine.queue_size(2000, platform="cpu") == (2048, engine.default_slots("cpu"))
    assert engine.queue_size(500, engine.Settings(slots=256), n_devices=2) == (256, 256)
    assert engine.queue_size(12, engine.Settings(slots=256)) == (16, 16)
    assert engine.queue_size(1, engine.Settings(), n_devices=3) == (1, 1)
    with pytest.raises(ValueError, match="slots: expected an integer >= 1"):
        engine.run(planner.make(ROBOT, OPTS), np.zeros((1, 8)), None, Params(),
                   engine.Settings(slots=0))




def test_params_must_fit_the_lanes(box):
    q0 = np.tile(np.asarray(C0), (len(box.round), 1))
    with pytest.raises(ValueError, match=r"params.k_rot: expected a scalar or shape \(12,\)"):
        run(q0, box.targets, Params(k_rot=np.ones(5)))




def test_engine_on_two_devices_matches_one_bitwise(tmp_path):
    """Plans are dealt over devices (2 fake CPU devices in a subprocess, no FMA as the
    CLI compiles): results bit for bit those of one device."""
    code = textwrap.dedent(
        """
        import jax, numpy as np
        jax.config.update("jax_enable_x64", True)
        from jaxcr import engine, planner, scenarios
        from jaxcr.params import Options, Params
        from jaxcr.robot import Robot
        assert jax.device_count() == 2, jax.devices()
        ts = scenarios.box_targets(0, np.arange(7))
        q0 = np.tile(np.asarray(scenarios.C0_SPATIAL), (7, 1))
        pl = planner.make(Robot(), Options(max_steps=60))
        p = Params(k_atto=np.arange(7) % 2 * 2.0)
        s = engine.Settings(slots=2, chunk_steps=4)
        two = engine.run(pl, q0, ts.targets, p, s)
        one = engine.run(pl, q0, ts.targets, p, s, devices=jax.devices()[:1])
        for k, a, b in zip(one._fields, two, one):
            np.testing.assert_array_equal(a, b, err_msg=k)
        print("OK")
        """
    )
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2 "
               "--xla_cpu_max_isa=AVX", JAXCR_COMPILATION_CACHE="0")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "OK" in res.stdout


def test_settings_are_checked_naming_the_field():
    assert engine.Settings().check() == engine.Settings(None, 8, 1024)
    for bad, name in ((engine.Settings(chunk_steps=0), "chunk_steps"),
                      (engine.Settings(poll_steps=1.5), "poll_steps"),
                      (engine.Settings(slots=True), "slots"),
                      (engine.Settings(group=0), "group")):
        with pytest.raises(ValueError, match=f"^{name}: expected an integer >= 1"):
            bad.check()
    assert engine.default_slots("cpu") == engine.DEFAULT_SLOTS["cpu"]
    assert engine.default_slots("gpu") == engine.DEFAULT_SLOTS_OTHER


def test_tile_repeats_the_lanes_block_wise():
    tree = {"a": np.arange(3), "b": np.arange(6.0).reshape(3, 2)}
    out = engine.tile(tree, 2)
    np.testing.assert_array_equal(out["a"], [0, 1, 2, 0, 1, 2])
    np.testing.assert_array_equal(out["b"], np.concatenate([tree["b"], tree["b"]]))


def test_compiled_programs_are_cached_with_a_bound():
    assert engine._programs.cache_info().maxsize == engine.PROGRAM_CACHE_SIZE
    assert engine.PROGRAM_CACHE_SIZE >= 2 * planner.CACHE_SIZE  # a run and a recording loop
    assert engine._outcome.cache_info().maxsize == planner.CACHE_SIZE


def test_compiling_leaves_no_listener_and_compiles_once():
    from jax._src import monitoring

    before = list(monitoring.get_event_listeners())
    calls = []
    fn = engine._Compiled(jax.jit(lambda x: jnp.cos(x) * 3.0 + 1.0), "test program")
    x = np.linspace(0.0, 1.0, 7)
    np.testing.assert_array_equal(fn(x, on_compile=lambda *a: calls.append(a)),
                                  jax.jit(lambda x: jnp.cos(x) * 3.0 + 1.0)(x))
    fn(x, on_compile=lambda *a: calls.append(a))  # the same signature: no second compile
    assert [c[0] for c in calls] == ["test program"] * 2 and calls[0][1] is None
    seconds, from_cache, tracing, from_store = calls[1][1]
    assert isinstance(from_cache, bool) and 0 <= tracing <= seconds and from_store is False
    assert monitoring.get_event_listeners() == before


def test_prepare_compiles_what_run_then_uses(box, monkeypatch):
    """``engine.prepare`` compiles the loop and the outcome for a call's shapes; ``run``
    with the same shapes (other values) then lowers nothing, and its ``on_compile``
    hears how ``prepare`` got the loop, once."""
    n = len(box.round)
    q0 = np.tile(np.asarray(C0), (n, 1))
    settings = engine.Settings(slots=4, chunk_steps=8)  # a loop no other test compiles
    engine.prepare(planner.make(ROBOT, OPTS), q0, box.targets, Params(), settings)
    lowered = []
    real = engine.warmstart.lower
    monkeypatch.setattr(engine.warmstart, "lower",
                        lambda *a, **k: lowered.append(a[2]) or real(*a, **k))
    told = []
    out = run(q0, box.targets, Params(k_atto=0.5), settings,
              on_compile=lambda *a: told.append(a))
    assert lowered == [] and out["status"].shape == (n,)
    loop = [done for name, done in told if name == "planner loop"]
    assert len(loop) == 2 and loop[0] is None and len(loop[1]) == 4, told
    run(q0, box.targets, Params(), settings, on_compile=lambda *a: told.append(a))
    assert len([name for name, _ in told if name == "planner loop"]) == 2  # told once


def test_cache_hits_count_this_threads_loads_only():
    """A program loaded from the persistent cache by another thread (``prepare`` beside
    the first-step checks) does not make this thread's compile read as a load."""
    import threading

    from jax._src import monitoring

    with engine._cache_hits() as hits:
        other = threading.Thread(target=monitoring.record_event,
                                 args=(engine.CACHE_HIT_EVENT,))
        other.start()
        other.join()
        assert hits == [0]
        monitoring.record_event(engine.CACHE_HIT_EVENT)
    assert hits == [1]


_COMPILE = textwrap.dedent(
    """
    import sys
    from jax._src import monitoring
    before = list(monitoring.get_event_listeners())
    import jax, jax.numpy as jnp, numpy as np
    from jaxcr import engine, runner, runtime
    assert monitoring.get_event_listeners() == before, "a listener registered at import"
    runtime.enable_compilation_cache(sys.argv[1])
    fn = engine._Compiled(jax.jit(lambda x: jnp.sin(x) * 2.0 - x), "test program")
    fn(np.arange(5.0), on_compile=runner.compile_reporter(True))
    assert monitoring.get_event_listeners() == before, "a listener left registered"
    """
)


def test_compile_messages_say_compiled_then_loaded_from_the_cache(tmp_path):
    """The CLI's compile lines (``runner.compile_reporter``, from ``on_compile``): a fresh
    persistent cache compiles, a second process loads the program from it."""
    env = dict(os.environ, JAXCR_COMPILATION_CACHE=str(tmp_path / "cache"))
    lines = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", _COMPILE, str(tmp_path / "cache")],
                             env=env, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr[-2000:]
        lines.append(res.stderr)
    assert "compiling the test program ..." in lines[0]
    assert "test program: compiled in " in lines[0] and "loaded from" not in lines[0]
    assert "test program: loaded from the compilation cache in " in lines[1]
    assert "s of it tracing)" in lines[1]


def _api_lanes():
    ts = scenarios.box_targets(0, np.arange(2))
    return np.asarray(ts.targets.centre), np.asarray(ts.axis_angle)


@pytest.mark.parametrize("preset", [
    "paper_best",  # jaxcr.plan's default: the programs of tests/test_api.py's rollout
    pytest.param("literal", marks=pytest.mark.slow),
    pytest.param("physical", marks=pytest.mark.slow),
    pytest.param("enveloping", marks=pytest.mark.slow),
])
def test_api_rollout_is_plan_with_planner_rollout_records(preset):
    """``jaxcr.rollout`` records through ``engine.record``: its runs are ``jaxcr.plan``'s
    and its trajectory rows those of ``planner.rollout`` (vmapped), bit for bit."""
    centre, angle = _api_lanes()
    r = jaxcr.rollout(centre, angle, preset=preset)
    p = jaxcr.plan(centre, angle, preset=preset)
    pd.testing.assert_frame_equal(r.runs, p.runs, check_exact=True)
    n = len(r.runs)
    q0 = np.tile(np.asarray(r.c0), (n, 1))
    ref = jax.jit(jax.vmap(lambda q, t, pars: planner.rollout(r.robot, q, t, pars, r.options)))(
        q0, r.targets, r.params)
    ref = planner.Trajectory(*(np.asarray(x) for x in ref))
    want = pd.concat([
        results.trajectory_rows(preset, i, planner.Trajectory(*(x[i] for x in ref)),
                                r.runs["status"].iloc[i], r.robot.n_segments)
        for i in range(n)], ignore_index=True)
    pd.testing.assert_frame_equal(r.trajectories, want, check_exact=True)
    assert len(r.trajectories) == int(r.runs["steps"].sum()) + n
