"""The experiment CLI end to end: ``python -m jaxcr.experiment`` in subprocesses.

Failure behaviour: every kind of bad input exits 2 with one ``error: <field>: ...`` line
and creates nothing. Runs: the smoke config writes every file with the documented
columns and metadata; an interrupted run resumed equals an uninterrupted one row for
row; chunk_size does not change any row.

Compiling the planner dominates the cost, so the subprocesses share a persistent JAX
compilation cache (the test session's, else a temp dir for this module), the cold smoke run starts as soon as
the module does and runs beside the (import-bound) failure cases, and every run uses
8-lane batches (2 variants x 4 rounds) except the chunk_size 16 one.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jaxcr import config as cfg
from jaxcr import planner, results, runner, scenarios, storage

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
#: the smoke config as the end-to-end runs use it: 24 rounds in 6 parts of 2 x 4 lanes, with
#: the paper's Table 3 success rate for one variant (the scenario is Table 3's: it applies)
E2E = [str(SMOKE), "--set", "rounds=24", "--set", "chunk_size=4", "--quiet",
       "--set", "paper.with_posture.success_rate=0.978"]
Q_COLS = results.q_columns(4)
RUN_COLUMNS = results.run_columns(4)
TRAJ_COLUMNS = results.trajectory_columns(4)
METADATA_KEYS = {"config", "config_hash", "variants", "jaxcr_version", "jax_version",
                 "jaxlib_version", "backend", "device_count", "dtype", "seed", "git_commit",
                 "git_dirty", "created", "xla_flags", "cpu_fma_disabled"}


# ------------------------------------------------------------------------------ helpers


class Cli:
    """``python -m jaxcr.experiment ARGS`` started in the background."""

    def __init__(self, args, cwd, env, extra_env=None):
        self.args = [sys.executable, "-m", "jaxcr.experiment", *map(str, args)]
        self.proc = subprocess.Popen(
            self.args, cwd=cwd, env={**env, **(extra_env or {})}, text=True,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )
        self._done = None

    def wait(self, timeout: float = 300) -> subprocess.CompletedProcess:
        if self._done is None:
            out, err = self.proc.communicate(timeout=timeout)
            self._done = subprocess.CompletedProcess(self.args, self.proc.returncode, out, err)
        return self._done


def run_cli(args, cwd, env) -> subprocess.CompletedProcess:
    return Cli(args, cwd, env).wait(120)


def snapshot(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def read_runs(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "runs.parquet")


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    cache = tmp_path_factory.mktemp("jax_cache")
    base = {k: v for k, v in os.environ.items() if k != "JAXCR_TEST_CHUNK_DELAY"}
    return {
        **base,
        "JAX_PLATFORMS": "cpu",
        # the session's cache (tests/conftest.py) if there is one, else this module's
        "JAXCR_COMPILATION_CACHE": os.environ.get("JAXCR_COMPILATION_CACHE") or str(cache),
    }


#: the kill test's run: 32 rounds in 2 parts of 16 (2 x 16 lanes), no trajectories,
#: sleeping 1 s after each part; its first part is also the chunk_size 16 evidence
KILLED = [str(SMOKE), "--set", "rounds=32", "--set", "chunk_size=16",
          "--set", "trajectories.rounds=[]", "--quiet"]


class Background:
    """Long runs shared by several tests, each started once, on first use: ``full`` (the
    cold compile) starts with the module; when it is done ``killed`` starts (reusing the
    compiled programs). As soon as its manifest lists a part, a second writer tries to
    ``--resume`` the same folder (``concurrent``), then ``killed`` gets SIGTERM."""

    def __init__(self, root: Path, env: dict):
        self.root, self.env, self.runs, self.killer = root, env, {}, None
        self.specs = {"full": E2E, "killed": KILLED}
        self.concurrent: subprocess.CompletedProcess | None = None

    def out(self, name: str) -> Path:
        return self.root / name

    def start(self, name: str) -> None:
        if name in self.runs:
            return
        extra = {"JAXCR_TEST_CHUNK_DELAY": "60"} if name == "killed" else None
        self.runs[name] = Cli([*self.specs[name], "--out", self.out(name)], self.root,
                              self.env, extra)
        if name == "killed":
            self.killer = threading.Thread(target=self._kill_after_first_part, daemon=True)
            self.killer.start()

    def _kill_after_first_part(self) -> None:
        proc, out = self.runs["killed"].proc, self.out("killed")
        deadline = time.monotonic() + 240
        while proc.poll() is None and time.monotonic() < deadline:
            manifest = storage.read_manifest(out)
            if manifest and storage.finished_parts(manifest):
                self.concurrent = Cli([*KILLED, "--out", out, "--resume"], self.root,
                                      self.env).wait(120)
                proc.send_signal(signal.SIGTERM)
                return
            time.sleep(0.05)

    def result(self, name: str) -> subprocess.CompletedProcess:
        self.start(name)
        res = self.runs[name].wait()
        if name == "full":
            self.start("killed")
        if name == "killed":
            self.killer.join()
        else:
            assert res.returncode == 0, res.stderr[-3000:]
        return res


@pytest.fixture(scope="module")
def bg(tmp_path_factory, env):
    runs = Background(tmp_path_factory.mktemp("runs"), env)
    runs.start("full")  # cold compile: overlaps the failure cases below
    yield runs
    for cli in runs.runs.values():
        if cli.proc.poll() is None:
            cli.proc.kill()
            cli.proc.wait()


# ------------------------------------------------------------------------------ failures

def _bad_yaml(cwd: Path) -> list:
    (cwd / "bad.yaml").write_text("rounds: 8\nscenario: {kind: box, r_tar: 0.12\n")
    return [cwd / "bad.yaml"]


def _out_holds_files(cwd: Path) -> list:
    out = cwd / "results" / "smoke"  # the default --out of smoke.yaml
    out.mkdir(parents=True)
    (out / "runs.parquet").write_bytes(b"someone else's run")
    return [SMOKE, "--set", "rounds=8"]


def _out_holds_other_run(cwd: Path) -> list:
    out = cwd / "results" / "smoke"
    out.mkdir(parents=True)
    storage.write_manifest(out, storage.new_manifest("0" * 64, 4))
    return [SMOKE, "--resume"]


def _out_under_a_file(cwd: Path) -> list:
    (cwd / "file").write_text("a regular file")
    return [SMOKE, "--out", cwd / "file" / "run"]


def _overwrite_foreign_folder(cwd: Path) -> list:
    out = cwd / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("not a jaxcr run")
    return [SMOKE, "--out", out, "--overwrite"]


#: locks held by the test process while the failure cases run (``_out_locked``)
HELD_LOCKS: list[int] = []


def _out_locked(cwd: Path) -> list:
    """Another process (this one) holds the output folder's lock, as a running writer does."""
    import fcntl

    out = cwd / "results" / "smoke"
    out.mkdir(parents=True)
    storage.write_manifest(out, storage.new_manifest(cfg.load(SMOKE).digest, 2))
    fd = os.open(out / storage.LOCK, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    os.write(fd, f"{os.getpid()}\n".encode())
    HELD_LOCKS.append(fd)
    return [SMOKE, "--resume"]


def _alias_bomb(cwd: Path) -> list:
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    (cwd / "bomb.yaml").write_text("rounds: 8\nbombs:\n" + "\n".join("  " + ln for ln in lines)
                                   + "\nparams: {dt: *a8}\n")
    return [cwd / "bomb.yaml"]


def _no_permission(cwd: Path) -> list:
    """A read-only parent folder; as root the case runs as ``nobody`` (``DROP``)."""
    (cwd / "smoke.yaml").write_text(SMOKE.read_text())
    locked = cwd / "readonly"
    locked.mkdir()
    locked.chmod(0o555)
    return [cwd / "smoke.yaml", "--out", locked / "run"]


# id -> (setup(cwd) -> CLI args, texts the single stderr line must contain)
FAILURES = {
    "unknown_key": (lambda d: [SMOKE, "--set", "scenario.r_tarr=0.1"],
                    ("error: scenario.r_tarr: unknown key; did you mean 'r_tar'?",)),
    "wrong_type": (lambda d: [SMOKE, "--set", "rounds=many"],
                   ("error: rounds: expected a valid integer, got 'many'",)),
    "r_tar_out_of_range": (lambda d: [SMOKE, "--set", "scenario.r_tar=0.05"],
                           ("error: scenario.r_tar: expected a radius in grasping.r_tar_range",)),
    "box_min_above_max": (lambda d: [SMOKE, "--set", "scenario.box.x=[0.4,0.2]"],
                          ("error: scenario.box.x: expected min <= max, got [0.4, 0.2]",)),
    "c0_length": (lambda d: [SMOKE, "--set", "c0=[0.1,0.2]"],
                  ("error: c0: expected 8 joint angles (2 per segment), got [0.1, 0.2]",)),
    "c0_joint_limit": (lambda d: [SMOKE, "--set", "c0.3=1.5"],
                       ("error: c0.3: expected |angle| <= q_max = 1.0472 rad, got 1.5",)),
    "rounds_not_positive": (lambda d: [SMOKE, "--set", "rounds=0"],
                            ("error: rounds: expected a value > 0, got 0",)),
    "max_steps_not_positive": (lambda d: [SMOKE, "--set", "options.max_steps=-5"],
                               ("error: options.max_steps: expected a value > 0, got -5",)),
    "unknown_preset": (lambda d: [SMOKE, "--set", "variants.0.preset=best"],
                       ("error: variants.0.preset: expected 'literal'", "got 'best'")),
    "unknown_variant_name": (lambda d: [SMOKE, "--set", "trajectories.variants=[without]"],
                             ("error: trajectories.variants.0: unknown variant 'without'; "
                             "did you mean 'without_posture'?",)),
    "unknown_option_value": (lambda d: [SMOKE, "--set", "options.repulsion_distance=center"],
                             ("error: options.repulsion_distance: expected 'centre', 'axis', "
                             "'surface', 'cylinder', 'sphere' or 'capsule', got 'center'",)),
    "duplicate_variant": (lambda d: [SMOKE, "--set", "variants.1.name=with_posture"],
                          ("error: variants.1.name: duplicate variant name 'with_posture'",)),
    "set_without_equals": (lambda d: [SMOKE, "--set", "rounds"],
                           ("error: --set: expected key.path=value, got 'rounds'",)),
    "set_empty_path": (lambda d: [SMOKE, "--set", "=3"],
                       ("error: --set: expected a non-empty dotted key path, got '=3'",)),
    "set_bad_index": (lambda d: [SMOKE, "--set", "variants.9.params.k_atto=0"],
                      ("error: --set: 'variants.9.params.k_atto=0': index 9 out of range",)),
    "missing_config": (lambda d: [d / "nope.yaml"], ("error: config: cannot read",)),
    "unreadable_config": (lambda d: [d], ("error: config: cannot read",)),  # a directory
    "invalid_yaml": (_bad_yaml, ("bad.yaml: invalid YAML at line 3",)),
    "out_dir_holds_a_run": (_out_holds_files,
                            ("error: --out: results/smoke already holds a run; pass --resume",
                             "--overwrite to replace it")),
    "resume_other_config": (_out_holds_other_run,
                            ("error: --out: results/smoke holds a run of a different config",)),
    "nested_key_suggestion": (lambda d: [SMOKE, "--set", "r_tar=0.16"],
                              ("error: r_tar: unknown key; did you mean 'scenario.r_tar'?",)),
    "out_empty": (lambda d: [SMOKE, "--out", ""],
                  ("error: --out: expected a folder path, got ''",)),
    "out_under_a_file": (_out_under_a_file, ("error: --out: cannot create", "/file/run",
                                             "/file is not a directory")),
    "out_in_proc": (lambda d: [SMOKE, "--out", "/proc/jaxcr_test/run"],
                    ("error: --out: cannot create /proc/jaxcr_test",)),
    "out_no_permission": (_no_permission, ("error: --out: cannot create", "readonly/run",
                                           "no write permission in")),
    "out_locked": (_out_locked, ("error: --out: results/smoke is being written by another "
                                 f"process (pid {os.getpid()})",)),
    "overwrite_foreign_folder": (_overwrite_foreign_folder,
                                 ("error: --out:", "holds files but no readable manifest.json; "
                                  "--overwrite replaces only a jaxcr run folder",)),
    "resume_and_overwrite": (lambda d: [SMOKE, "--resume", "--overwrite"],
                             ("error: argument --overwrite: not allowed with argument --resume",)),
    "dt_beyond_the_joint_range": (lambda d: [SMOKE, "--set", "params.dt=1e9"],
                                  ("error: params.dt: expected a step whose first update moves "
                                   "no joint by more than the joint range 2 q_max = 2.094 rad",
                                   "got 1e+09")),
    "variant_dt_beyond_the_joint_range": (
        lambda d: [SMOKE, "--set", "variants.1.params.dt=0.5"],
        ("error: variants.1.params.dt: expected a step whose first update", "'without_posture'")),
    "rounds_beyond_the_memory_limit": (
        lambda d: [SMOKE, "--set", "rounds=1000000000"],
        ("error: rounds: expected a run that fits limits.memory_gib = 4 GiB, got 1000000000 "
         "rounds x 2 variants", "TiB of memory", "raise limits.memory_gib")),
    "yaml_alias_bomb": (_alias_bomb, ("bomb.yaml: expected YAML of at most 100000 nodes",)),
    "yaml_too_long": (lambda d: [SMOKE, "--set", "name=" + "x" * 1_000_001],
                      ("error: --set name: expected at most 1000000 characters of YAML",)),
    "variant_c0_joint_limit": (lambda d: [SMOKE, "--set", "variants.0.c0=[0,0,0,0,0,0,0,1.5]"],
                               ("error: variants.0.c0.7: expected |angle| <= q_max",)),
    "grid_round_count": (lambda d: [SMOKE, "--set", "scenario.kind=grid"],
                         ("error: rounds: expected 75 (scenario.kind grid has 75 fixed targets)",)),
    "grid_too_many_points": (lambda d: [SMOKE, "--set", "scenario.kind=grid", "--set",
                                        "rounds=null", "--set", "scenario.grid.x=1000", "--set",
                                        "scenario.grid.y=1000"],
                             ("error: scenario.grid: expected at most 100000 grid points",)),
}
#: cases that, run by root, drop to user ``nobody`` (root may write anywhere)
DROP = ("out_no_permission",)


#: cases also run as a plain ``python -m jaxcr.experiment`` (the rest use the fork launcher)
PLAIN = ("unknown_key",)

# Runs each case in its own forked child of one interpreter that has imported the heavy
# dependencies (jax, pydantic, ...) once: the child executes ``jaxcr.experiment`` as
# ``__main__`` with the case's argv, cwd and stdout/stderr files, exactly as ``python -m``
# does, and reports its exit status. Importing jax per case would cost ~2 s each.
LAUNCHER = r"""
import json, os, runpy, sys
import jax, numpy, pandas, pydantic, yaml, tqdm
import jaxcr.config, jaxcr.storage, jaxcr.grasping, jaxcr.planner, jaxcr.scenarios
import jaxcr.runner, jaxcr.results, jaxcr.preflight
codes = []
for case in json.load(open(sys.argv[1])):
    pid = os.fork()
    if pid == 0:
        for fd, name in ((1, "stdout"), (2, "stderr")):
            os.dup2(os.open(case[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
        if case["drop"]:  # as nobody, with the modules imported while still root
            import jaxcr.experiment
            jax.config.update("jax_compilation_cache_dir", None)  # root's cache: not readable
            os.setgroups([]); os.setgid(65534); os.setuid(65534)
        os.chdir(case["cwd"])
        sys.argv = ["jaxcr.experiment", *case["args"]]
        code = 0
        try:
            if case["drop"]:
                sys.exit(jaxcr.experiment.main(case["args"]))
            runpy.run_module("jaxcr.experiment", run_name="__main__", alter_sys=True)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            import traceback; traceback.print_exc(); code = 1
        sys.stdout.flush(); sys.stderr.flush()
        os._exit(code)
    codes.append(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]))
print(json.dumps(codes))
"""


def _launch_all(cases: dict, root: Path, env: dict) -> dict:
    """id -> CompletedProcess of each (args, cwd) case, run by the fork launcher."""
    drop = os.geteuid() == 0
    spec = [{"cwd": str(cwd), "args": [str(a) for a in args],
             "stdout": str(root / f"{name}.out"), "stderr": str(root / f"{name}.err"),
             "drop": drop and name.rsplit("-", 1)[0] in DROP}
            for name, (args, cwd) in cases.items()]
    (root / "cases.json").write_text(json.dumps(spec))
    done = subprocess.run([sys.executable, "-c", LAUNCHER, str(root / "cases.json")],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    codes = json.loads(done.stdout.strip().splitlines()[-1])
    return {
        name: subprocess.CompletedProcess(args, code, (root / f"{name}.out").read_text(),
                                          (root / f"{name}.err").read_text())
        for (name, (args, _)), code in zip(cases.items(), codes)
    }


@pytest.fixture(scope="module")
def failures(tmp_path_factory, env, bg):
    """Run every failure case; returns id -> (result, cwd, files before)."""
    root = tmp_path_factory.mktemp("failures")
    public = Path(tempfile.mkdtemp(prefix="jaxcr-test-"))  # traversable by ``nobody``
    public.chmod(0o755)
    cases, before = {}, {}
    for name, (setup, _) in FAILURES.items():
        for how in ("fork", "plain") if name in PLAIN else ("fork",):
            cwd = (public if name in DROP else root) / f"{name}-{how}"
            cwd.mkdir()
            cwd.chmod(0o755)
            cases[f"{name}-{how}"] = (setup(cwd), cwd)
            before[f"{name}-{how}"] = snapshot(cwd)
    plain = {k: Cli(*cases[k], env) for k in cases if k.endswith("-plain")}
    try:
        results = _launch_all({k: v for k, v in cases.items() if k.endswith("-fork")}, public,
                              env)
        results.update({k: cli.wait(120) for k, cli in plain.items()})
    finally:
        while HELD_LOCKS:
            os.close(HELD_LOCKS.pop())
    yield {k: (results[k], cases[k][1], before[k]) for k in cases}
    shutil.rmtree(public, ignore_errors=True)


@pytest.mark.parametrize("name", [f"{n}-{how}" for n in FAILURES
                                  for how in (("fork", "plain") if n in PLAIN else ("fork",))])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(failures, name):
    res, cwd, before = failures[name]
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith("error: ")
    for part in FAILURES[name.rsplit("-", 1)[0]][1]:
        assert part in lines[0]
    assert res.stdout == ""
    assert snapshot(cwd) == before


# ------------------------------------------------------------------------------ runs


@pytest.mark.slow
def test_smoke_run_writes_every_file(bg):
    res = bg.result("full")
    out = bg.out("full")
    assert "| with_posture | 24 |" in res.stdout and "| without_posture | 24 |" in res.stdout
    files = snapshot(out)
    assert {"manifest.json", "runs.parquet", "trajectories.parquet", "summary.csv",
            "summary.md"} <= files
    assert {f"parts/part-{i:05d}.parquet" for i in range(6)} <= files
    manifest = storage.read_manifest(out)
    assert manifest["complete"] and storage.finished_parts(manifest) == set(range(6))

    runs = read_runs(out)
    assert list(runs.columns) == [c.name for c in RUN_COLUMNS]
    assert len(runs) == 48
    assert list(runs["variant"].unique()) == ["with_posture", "without_posture"]
    assert (runs.groupby("variant")["round"].apply(list) == [list(range(24))] * 2).all()
    for col in RUN_COLUMNS:
        if col.kind == "bool":
            assert runs[col.name].dtype == bool, col
        elif col.kind == "int":
            assert runs[col.name].dtype == np.int64, col
        elif col.kind == "str":
            assert runs[col.name].map(type).eq(str).all(), col
        else:
            assert runs[col.name].dtype == np.float64, col
    assert set(runs["status"]) <= set(planner.STATUS_NAMES)
    assert (runs["success"] == (runs["status"] == "success")).all()
    assert (runs["collision_free"] == (runs["success"] & ~runs["collided"])).all()
    assert (runs["enclosed"] == (runs["enveloping_angle"] > math.pi)).all()
    assert (runs["collided"] == ((runs["swept_clearance"] < 0)
                                 | (runs["self_clearance"] < 0))).all()
    assert (runs["encircled"] == (~runs["collided"] & runs["blocked"])).all()
    assert (runs["swept_clearance"] <= runs["min_clearance"] + 1e-12).all()
    assert (runs["target_length"] == 0.5).all() and (runs["rejected_draws"] == 0).all()
    assert (runs["r_tar"] == 0.12).all() and (runs["steps"] <= 150).all()

    meta = results.read_metadata(out / "runs.parquet")
    assert METADATA_KEYS <= set(meta)
    assert meta["config"]["rounds"] == 24 and meta["config"]["chunk_size"] == 4  # --set
    assert [v["c0"] for v in meta["variants"]] == [list(scenarios.C0_SPATIAL)] * 2
    assert [v["name"] for v in meta["variants"]] == ["with_posture", "without_posture"]
    assert [v["params"]["k_atto"] for v in meta["variants"]] == [2.0, 0.0]
    assert all(v["options"]["n_grasp"] == 3 and v["options"]["max_steps"] == 150
               for v in meta["variants"])
    assert meta["dtype"] == "float64" and meta["backend"] == "cpu" and meta["seed"] == 0
    assert meta["cpu_fma_disabled"] is True

    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["variant"]) == ["with_posture", "without_posture"]
    assert list(summary["rounds"]) == [24, 24]
    ours = runs.groupby("variant", sort=False)["success"].mean().to_numpy()
    np.testing.assert_allclose(summary["success_rate"], ours)
    # the paper's value where the config gives one, and only there
    assert summary["paper_success_rate"].tolist()[0] == 0.978
    assert summary["paper_success_rate"].isna().tolist() == [False, True]
    assert summary[["paper_axis_error", "paper_steps"]].isna().all().all()
    assert (out / "summary.md").read_text().startswith("| variant | rounds | success (ours) |")
    # the strict reader rebuilds the run's variants from the metadata
    res = results.load(out)
    assert res.names == ["with_posture", "without_posture"]
    resolved = cfg.load(SMOKE, ["rounds=24", "chunk_size=4",
                                "paper.with_posture.success_rate=0.978"])
    assert res.variants["with_posture"] == resolved.variants[0]
    pd.testing.assert_frame_equal(res.summary(), summary, check_dtype=False)


@pytest.mark.slow
def test_trajectories_stop_where_the_plan_stopped(bg):
    bg.result("full")
    out = bg.out("full")
    traj = pd.read_parquet(out / "trajectories.parquet")
    runs = read_runs(out).set_index(["variant", "round"])
    assert list(traj.columns) == [c.name for c in TRAJ_COLUMNS]
    assert results.read_metadata(out / "trajectories.parquet")["config_hash"]
    assert sorted(set(zip(traj["variant"], traj["round"]))) == [
        ("with_posture", 0), ("with_posture", 1), ("without_posture", 0), ("without_posture", 1)]
    for (variant, rnd), t in traj.groupby(["variant", "round"]):
        run = runs.loc[(variant, rnd)]
        assert list(t["step"]) == list(range(len(t)))
        assert (t["status"].iloc[:-1] == "running").all()
        assert t["status"].iloc[-1] == run["status"]
        assert t["step"].iloc[-1] == run["steps"]
        np.testing.assert_allclose(t[Q_COLS].iloc[-1].to_numpy(float),
                                   run[Q_COLS].to_numpy(float), rtol=0, atol=1e-9)


def test_round_targets_depend_on_seed_and_round_only(bg):
    resolved = cfg.load(SMOKE, ["rounds=24"])
    seed0 = runner.round_targets(resolved, np.arange(24))
    again = runner.round_targets(resolved, np.arange(24))
    subset = runner.round_targets(resolved, np.array([5, 17]))
    other = runner.round_targets(cfg.load(SMOKE, ["rounds=24", "seed=1"]), np.arange(24))
    np.testing.assert_array_equal(seed0.targets.centre, again.targets.centre)
    np.testing.assert_array_equal(seed0.targets.centre[[5, 17]], subset.targets.centre)
    assert not np.isclose(seed0.targets.centre, other.targets.centre).any()
    assert not np.isclose(seed0.axis_angle, other.axis_angle).any()
    bg.result("full")
    runs = read_runs(bg.out("full"))
    first = runs[runs["variant"] == "with_posture"]
    np.testing.assert_array_equal(first["target_x"], seed0.targets.centre[:, 0])
    np.testing.assert_array_equal(first["axis_angle"], seed0.axis_angle)


def _killed(bg) -> Path:
    bg.result("full")
    res = bg.result("killed")
    assert res.returncode == 128 + signal.SIGTERM, res.stderr[-3000:]
    assert "rerun with --resume" in res.stderr and "Traceback" not in res.stderr
    return bg.out("killed")


@pytest.mark.slow
def test_chunk_size_does_not_change_rows(bg):
    """The killed run's first part (chunk_size 16) equals the same rounds of ``full``
    (chunk_size 4): bitwise, though the rounds ran in batches of 32 lanes, not 8."""
    out = _killed(bg)
    manifest = storage.read_manifest(out)
    big = storage.read_part(out, manifest, 0)
    small = read_runs(bg.out("full"))
    small = small[small["round"] < 16].reset_index(drop=True)
    assert manifest["parts"]["0"]["rows"] == 32
    pd.testing.assert_frame_equal(results.sort_runs(big, ["with_posture", "without_posture"]),
                                  small, check_exact=True)


@pytest.mark.slow
def test_killed_run_resumes_to_the_same_rows(bg, env):
    out = _killed(bg)
    manifest = storage.read_manifest(out)
    assert storage.finished_parts(manifest) == {0} and not manifest["complete"]
    assert not (out / "runs.parquet").exists()  # never a partial join
    entry = manifest["parts"]["0"]
    assert storage.sha256_file(out / entry["file"]) == entry["sha256"]
    assert not list(out.rglob(".tmp-*"))

    resumed = run_cli([*KILLED, "--out", out, "--resume"], bg.root, env)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "| with_posture | 32 |" in resumed.stdout
    assert storage.read_manifest(out)["complete"]
    assert storage.read_manifest(out)["parts"]["0"] == entry  # kept, not recomputed
    # row for row the uninterrupted run's (rounds 0-23 of the resumed part 1 included)
    runs = read_runs(out)
    assert len(runs) == 64
    common = runs[runs["round"] < 24].reset_index(drop=True)
    pd.testing.assert_frame_equal(common, read_runs(bg.out("full")), check_exact=True)


@pytest.mark.slow
def test_a_second_writer_is_refused_while_one_runs(bg):
    """Two writers on one folder: the second ``--resume`` gets a one-line error, exit 2,
    while the first holds the folder's lock (it then resumes to the same rows)."""
    _killed(bg)
    res = bg.concurrent
    assert res is not None and res.returncode == 2, res
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    pid = bg.runs["killed"].proc.pid
    assert lines[0] == (f"error: --out: {bg.out('killed')} is being written by another process "
                        f"(pid {pid}); wait for it to finish or choose another --out")
    assert not (bg.out("killed") / storage.LOCK).exists()  # released on exit


def _copy_of_full(bg, name: str) -> Path:
    bg.result("full")
    out = bg.root / name
    shutil.copytree(bg.out("full"), out)
    return out


@pytest.mark.slow
def test_resume_recomputes_a_corrupt_part_with_a_warning(bg, env):
    out = _copy_of_full(bg, "corrupt")
    part = out / storage.part_name(2)
    part.write_bytes(part.read_bytes()[:-40] + b"x" * 40)  # same size, other bytes
    (out / storage.part_name(4)).unlink()
    res = run_cli([*E2E, "--out", out, "--resume"], bg.root, env)
    assert res.returncode == 0, res.stderr[-3000:]
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert warnings == [
        f"warning: {part}: does not match its sha256 in manifest.json (corrupt or changed); "
        "recomputing part 2",
        f"warning: {out / storage.part_name(4)}: is missing; recomputing part 4"]
    pd.testing.assert_frame_equal(read_runs(out), read_runs(bg.out("full")), check_exact=True)


@pytest.mark.slow
def test_rerun_needs_overwrite_which_swaps_in_a_grid_run_without_paper_values(bg, env):
    """Rerunning a command into its folder is refused; ``--overwrite`` replaces the run
    with another one: a 2 x 2 x 1 grid (4 targets at the box's x-y corners, z mid-box)
    of r_tar = 0.16, where the paper's Table 3 values do not apply, the second variant
    starting from its own C0 and named with a ``|`` (escaped in summary.md)."""
    out = _copy_of_full(bg, "overwrite")
    again = run_cli([*E2E, "--out", out], bg.root, env)
    assert again.returncode == 2 and "--overwrite to replace it" in again.stderr
    own_c0 = [0.0, 0.1, 0.0, 0.1, 0.0, 0.1, 0.0, 0.1]
    args = [*E2E, "--out", out, "--overwrite", "--set", "scenario.kind=grid", "--set",
            "rounds=null", "--set", "scenario.grid={x: 2, y: 2, z: 1, axis_angle: 1}",
            "--set", "scenario.r_tar=0.16", "--set", "variants.1.name=without|posture",
            "--set", f"variants.1.c0={own_c0}"]
    res = run_cli(args, bg.root, env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert not list(bg.root.glob(".overwrite.*"))  # no staging folder left
    assert sorted(p.name for p in (out / "parts").iterdir()) == ["part-00000.parquet"]
    runs = read_runs(out)
    assert len(runs) == 8 and list(runs["round"]) == [0, 1, 2, 3] * 2
    assert (runs["r_tar"] == 0.16).all()
    first = runs[runs["variant"] == "with_posture"]
    np.testing.assert_array_equal(first["target_x"], [0.2, 0.2, 0.4, 0.4])
    np.testing.assert_array_equal(first["target_y"], [-0.2, 0.2, -0.2, 0.2])
    np.testing.assert_array_equal(first["target_z"], [0.35] * 4)
    np.testing.assert_allclose(first["axis_angle"], np.pi / 4)
    assert list(first["label"]) == ["0,0,0,0", "0,1,0,0", "1,0,0,0", "1,1,0,0"]
    traj = pd.read_parquet(out / "trajectories.parquet")
    start = traj[traj["step"] == 0].set_index(["variant", "round"])[Q_COLS]
    np.testing.assert_array_equal(start.loc[("without|posture", 0)], own_c0)
    np.testing.assert_array_equal(start.loc[("with_posture", 0)], scenarios.C0_SPATIAL)
    meta = results.read_metadata(out / "runs.parquet")
    assert [v["c0"] for v in meta["variants"]] == [list(scenarios.C0_SPATIAL), own_c0]
    assert results.load(out).variants["without|posture"].c0 == tuple(own_c0)
    # the paper's Table 3 value (E2E sets one) is not shown for this scenario, and why
    summary = pd.read_csv(out / "summary.csv")
    assert summary["paper_success_rate"].isna().all()
    md = (out / "summary.md").read_text()
    assert "| without\\|posture | 4 |" in md
    assert md.rstrip().endswith("Paper values not shown: this is not the paper's Table 3 "
                                "(scenario.kind: grid, the paper's Table 3 is box).")
    assert all(len(re.split(r"(?<!\\)\|", ln)) == 14 for ln in md.splitlines()
               if ln.startswith("| "))


@pytest.mark.slow
def test_an_interrupted_overwrite_leaves_the_old_run(bg, env):
    out = _copy_of_full(bg, "overwrite_killed")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    cli = Cli([*E2E, "--out", out, "--overwrite", "--set", "seed=3"], bg.root, env,
              {"JAXCR_TEST_CHUNK_DELAY": "60"})
    deadline = time.monotonic() + 240
    while cli.proc.poll() is None and time.monotonic() < deadline:
        staged = [m for p in bg.root.glob(".overwrite_killed.new-*")
                  if (m := storage.read_manifest(p)) and storage.finished_parts(m)]
        if staged:
            cli.proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.05)
    res = cli.wait()
    assert res.returncode == 128 + signal.SIGTERM, res.stderr[-3000:]
    assert f"interrupted: the run in {out} is unchanged" in res.stderr
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert not list(bg.root.glob(".overwrite_killed.*"))
