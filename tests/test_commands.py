"""The ``jaxcr`` console command and what it brings: subcommand dispatch, shipped configs by
name from any folder (and in a wheel), ``--help`` texts, the generated config reference,
and ``--resume --out DIR`` without a config.

The runs are ``configs/smoke.yaml`` cut down (``options.max_steps=30``) and sharing the
test session's compilation cache; the failure cases run in this process (they fail before
JAX is set up, as ``tests/test_experiment_cli.py`` shows).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
import zipfile
from pathlib import Path

import pandas as pd
import pytest
from pydantic import Field

from jaxcr import cli, presets, storage
from jaxcr import main as jaxcr_main
from jaxcr.config import models
from jaxcr.config.reference import Row, reference, rows
from jaxcr.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
#: a two-part smoke run: 8 rounds in parts of 4 (8 lanes each), short plans, no records
SMALL = ["--set", "rounds=8", "--set", "chunk_size=4", "--set", "options.max_steps=30",
         "--set", "trajectories.rounds=[]", "--quiet"]


@pytest.fixture(scope="module")
def env():
    base = {k: v for k, v in os.environ.items() if k != "JAXCR_TEST_CHUNK_DELAY"}
    return {**base, "JAX_PLATFORMS": "cpu", "PYTHONPATH": str(ROOT)}


def run(args, cwd, env, timeout=300, **extra) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *map(str, args)], cwd=cwd, env={**env, **extra},
                          capture_output=True, text=True, timeout=timeout)


def one_error_line(text: str, *parts: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), text
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------------------ dispatch


def test_the_console_command_is_declared_and_resolves():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, _, name = scripts["jaxcr"].partition(":")
    assert (module, name) == ("jaxcr.main", "main") and callable(jaxcr_main.main)
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "configs/*.yaml" in data["package-data"]["jaxcr"]


@pytest.mark.parametrize("name", sorted(jaxcr_main.COMMANDS))
def test_every_subcommand_dispatches_to_its_tools_parser(name, capsys):
    """``jaxcr NAME --help`` is the tool's own help (its parser, named ``jaxcr NAME``);
    ``report`` may not be there yet: then one line and exit 2."""
    if name == "report" and jaxcr_main._entry("report") is None:
        assert jaxcr_main.main(["report", "results/x"]) == 2
        one_error_line(capsys.readouterr().err, "jaxcr report: not available")
        return
    assert jaxcr_main.main([name, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: jaxcr {name}"), out[:200]
    assert "``" not in out and "examples:" in out


@pytest.mark.parametrize("args", [["smoke", "--set", "rounds=0"], ["smoke", "--shard", "9"],
                                  ["smoke", "--resume", "--overwrite"]])
def test_jaxcr_run_is_python_m_jaxcr_experiment(args, capsys):
    """The same parser and checks: the same answer to the same bad command line."""
    from jaxcr import experiment

    def answer(call):
        try:
            code = call()
        except SystemExit as exc:
            code = exc.code
        return code, capsys.readouterr().err

    via_m = answer(lambda: experiment.main(args))
    assert via_m[0] == 2 and via_m[1].startswith("error: ")
    assert answer(lambda: jaxcr_main.main(["run", *args])) == via_m


@pytest.mark.parametrize("argv, part", [(["rnu", "smoke"], "did you mean 'run'?"),
                                        (["frobnicate"], "expected one of run, figures")])
def test_an_unknown_subcommand_is_one_line_and_exit_2(argv, part, capsys):
    assert jaxcr_main.main(argv) == 2
    captured = capsys.readouterr()
    one_error_line(captured.err, f"unknown command {argv[0]!r}", part)
    assert captured.out == ""


def test_no_subcommand_prints_the_overview_and_exits_2(capsys):
    assert jaxcr_main.main([]) == 2
    assert "commands:" in capsys.readouterr().err
    assert jaxcr_main.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("jaxcr ")


# ------------------------------------------------------------------------------ --help


def _help(argv, capsys) -> str:
    assert jaxcr_main.main(argv) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["tune", "--help"]])
def test_help_lists_the_presets_examples_and_the_reference(argv, capsys):
    text = _help(argv, capsys)
    flat = " ".join(text.split())
    assert "``" not in text and "examples:" in text
    for name, line in presets.DESCRIPTIONS.items():
        assert f"{name} {' '.join(line.split())}" in flat, name
    assert "docs/CONFIG.md" in flat and "jaxcr configs --reference" in flat


@pytest.mark.parametrize("module", ["jaxcr.experiment", "jaxcr.figures", "jaxcr.tune",
                                    "jaxcr.export", "jaxcr.main"])
def test_python_m_help_has_no_double_backticks(module, env, tmp_path):
    res = run(["-m", module, "--help"], tmp_path, env, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "``" not in res.stdout and "examples:" in res.stdout


# ------------------------------------------------------------------------------ configs by name


def test_a_config_argument_is_a_path_first_then_a_shipped_name(tmp_path, monkeypatch):
    shipped = cli.shipped_configs()
    assert set(shipped) == {p.stem for p in (ROOT / "configs").glob("*.yaml")}
    assert cli.config_path("table3") == shipped["table3"]
    assert cli.config_path("smoke.yaml") == shipped["smoke"]
    assert shipped["smoke"].read_text() == (ROOT / "configs" / "smoke.yaml").read_text()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "table3.yaml").write_text("rounds: 2\n")
    assert cli.config_path("table3.yaml") == Path("table3.yaml")  # the local file wins
    assert cli.config_path("sub/none.yaml") == Path("sub/none.yaml")  # a path: read says why
    (tmp_path / "smoke").mkdir()  # a run's output folder named like a config: not a config
    assert cli.config_path("smoke") == shipped["smoke"]
    (tmp_path / "mine").mkdir()
    assert cli.config_path("mine") == Path("mine")  # a folder, no such config: read says why
    with pytest.raises(ConfigError, match=r"^config: no file 'tabel3' here and no shipped "
                                          r"config 'tabel3'; did you mean 'table3'"):
        cli.config_path("tabel3")


def test_jaxcr_configs_lists_each_with_its_first_comment(capsys):
    text = _help(["configs"], capsys)
    flat = " ".join(text.split())
    for name, path in cli.shipped_configs().items():
        assert f"{name} {cli.first_comment(path)}" in flat
    smoke = cli.shipped_configs()["smoke"]
    first_line = smoke.read_text().splitlines()[0]
    assert first_line.startswith("# ") and cli.first_comment(smoke).startswith(first_line[2:])


@pytest.mark.parametrize("argv, part", [
    (["run", "table3", "--set", "rounds=0"], "error: rounds: expected a value > 0, got 0"),
    (["run", "table3_enveloping.yaml", "--set", "rounds=0"], "error: rounds: expected a value"),
    (["tune", "tune_smoke", "--set", "tune.iterations=0"], "error: tune.iterations: expected"),
    (["run", "tabel3"], "did you mean 'table3'"),
    (["run", "qqqq"], "jaxcr configs lists them"),
])
def test_shipped_configs_by_name_from_another_folder(argv, part, tmp_path, monkeypatch, capsys):
    """Found by name and read (the error is the config's own, not a missing file) from a
    folder without configs/; nothing is written."""
    monkeypatch.chdir(tmp_path)
    assert jaxcr_main.main(argv) == 2
    one_error_line(capsys.readouterr().err, part)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_run_by_name_from_another_folder_writes_results_there(env, tmp_path):
    res = run(["-m", "jaxcr.experiment", "smoke", "--set", "rounds=4", "--set",
               "options.max_steps=30", "--set", "trajectories.rounds=[]", "--quiet"],
              tmp_path, env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "results" / "smoke" / "runs.parquet").is_file()
    assert len(pd.read_parquet(tmp_path / "results" / "smoke" / "runs.parquet")) == 8


# ------------------------------------------------------------------------------ reference


def test_the_config_reference_page_is_up_to_date():
    """docs/CONFIG.md is ``reference()`` of the models as they are; regenerate it with
    ``python -m jaxcr.main configs --reference > docs/CONFIG.md``."""
    page = (ROOT / "docs" / "CONFIG.md").read_text()
    assert page == reference(), ("docs/CONFIG.md is out of date: python -m jaxcr.main "
                                 "configs --reference > docs/CONFIG.md")


def test_the_reference_lists_every_key_of_the_models():
    page = reference()
    for name in models.Config.model_fields:
        assert f"| `{name}` |" in page
    for name in models.World.model_fields:
        assert f"| `world.{name}` |" in page and f"| `variants[].world.{name}` |" in page
    for name in models.Scenario.model_fields:
        assert f"| `scenario.{name}` |" in page
    assert "| `tune.search[].name` |" in page and "| `paper.<name>.success_rate` |" in page
    assert "| `params.k_atto` | number >= 0 or null | `null`: the preset's value; Params " \
           "default `2.0` | `K_atto` of eq. (32)" in page


def test_the_reference_walks_any_model():
    """A key added to a model shows up with its type, default and description: nothing
    is listed by hand."""
    item = models.create_model("Thing", __base__=models.Strict,
                               size=(models.PosFloat, Field(1.5, description="how big (m)")))
    root = models.create_model("Root", __base__=models.Strict,
                               things=(list[item], []), kind=(models.Literal["a", "b"], "a"))
    found = {r.key: r for _, _, section in rows(root) for r in section}
    assert found["things[].size"] == Row("things[].size", "number > 0", "`1.5`", "how big (m)")
    assert found["kind"].type == "one of `a`, `b`" and found["kind"].default == "`a`"


# ------------------------------------------------------------------------------ --resume alone


def _wait_for_a_part(proc: subprocess.Popen, out: Path, seconds: float = 400) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and proc.poll() is None:
        manifest = storage.read_manifest(out)
        if manifest and storage.finished_parts(manifest):
            return
        time.sleep(0.05)
    raise AssertionError(f"no part finished (rc {proc.poll()}): {proc.stderr.read()[-2000:]}")


#: ``python -m jaxcr.main`` with Ctrl-C raising ``KeyboardInterrupt`` as at a terminal. A
#: process started in the background of a non-interactive shell (``cmd &`` in a script, as
#: CI runners may start pytest) inherits SIGINT *ignored*, and Python then installs no
#: handler, so the Ctrl-C a test sends would do nothing.
AS_AT_A_TERMINAL = ("import runpy, signal;"
                    " signal.signal(signal.SIGINT, signal.default_int_handler);"
                    " runpy.run_module('jaxcr.main', run_name='__main__', alter_sys=True)")


@pytest.mark.slow
def test_resume_from_the_folder_alone_equals_an_uninterrupted_run(env, tmp_path):
    """Interrupted after its first part (Ctrl-C), a run is continued by ``--resume --out
    DIR`` alone -- the config and --set values come from DIR's manifest -- and ends with
    the uninterrupted run's rows; --set values that change the run are refused."""
    full = subprocess.Popen([sys.executable, "-m", "jaxcr.experiment", "smoke", *SMALL,
                             "--out", tmp_path / "full"], cwd=tmp_path, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    cut_out = tmp_path / "cut"
    cut = subprocess.Popen([sys.executable, "-c", AS_AT_A_TERMINAL, "run", "smoke", *SMALL,
                            "--out", cut_out], cwd=tmp_path, text=True,
                           env={**env, "JAXCR_TEST_CHUNK_DELAY": "60"},
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        _wait_for_a_part(cut, cut_out)
        cut.send_signal(signal.SIGINT)
        _, err = cut.communicate(timeout=60)
        assert cut.returncode == 130, err[-2000:]
        manifest = storage.read_manifest(cut_out)
        assert storage.finished_parts(manifest) == {0} and not manifest["complete"]
        assert manifest["metadata"]["config"]["rounds"] == 8  # the config, --set applied
        assert not (cut_out / "runs.parquet").exists()

        other = run(["-m", "jaxcr.experiment", "--resume", "--out", cut_out, "--set",
                     "seed=1"], tmp_path, env)
        assert other.returncode == 2
        one_error_line(other.stderr, "holds a run of a different config")

        resumed = run(["-m", "jaxcr.experiment", "--resume", "--out", cut_out], tmp_path, env)
        assert resumed.returncode == 0, resumed.stderr[-3000:]
        assert "resuming" in resumed.stderr and "1 of 2 parts already done" in resumed.stderr
        _, err = full.communicate(timeout=400)
        assert full.returncode == 0, err[-3000:]
    finally:
        for proc in (full, cut):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    pd.testing.assert_frame_equal(pd.read_parquet(cut_out / "runs.parquet"),
                                  pd.read_parquet(tmp_path / "full" / "runs.parquet"),
                                  check_exact=True)
    assert (cut_out / "summary.csv").read_text() == (tmp_path / "full" / "summary.csv").read_text()


def test_resume_alone_refuses_folders_without_a_config(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert jaxcr_main.main(["run", "--resume"]) == 2
    one_error_line(capsys.readouterr().err, "--resume: expected --out DIR")
    assert jaxcr_main.main(["run", "--resume", "--out", "missing"]) == 2
    one_error_line(capsys.readouterr().err, "--out: missing is not a run folder")
    old = tmp_path / "old"
    storage.write_manifest(old, storage.new_manifest("0" * 64, 2))  # written before metadata
    assert jaxcr_main.main(["run", "--resume", "--out", str(old)]) == 2
    one_error_line(capsys.readouterr().err, "records no config", "give the CONFIG it ran")
    assert jaxcr_main.main(["run"]) == 2
    one_error_line(capsys.readouterr().err, "(or --resume --out DIR, or --merge DIR)")


# ------------------------------------------------------------------------------ the wheel


def _source_copy(dest: Path) -> Path:
    """The files git would commit (tracked and untracked, not ignored), symlinks kept."""
    names = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split("\0")
    for name in filter(None, names):
        src, dst = ROOT / name, dest / name
        if not src.exists() and not src.is_symlink():
            continue  # deleted in the work tree
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            os.symlink(os.readlink(src), dst)
        elif src.is_file():
            shutil.copy2(src, dst)
    return dest


@pytest.mark.slow
def test_the_wheel_ships_the_configs_and_the_command(env, tmp_path):
    """``pip wheel .`` packs every configs/*.yaml as jaxcr/configs/ and the ``jaxcr``
    entry point; installed from it (not editable), configs are found by name from any
    folder."""
    src = _source_copy(tmp_path / "src")
    assert (src / "jaxcr" / "configs").is_symlink()  # committed as a symlink
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                            str(tmp_path / "dist"), str(src)], capture_output=True, text=True,
                           timeout=600)
    if built.returncode != 0 and any(w in built.stderr for w in (
            "NewConnectionError", "Network is unreachable", "Temporary failure in name",
            "No matching distribution found for setuptools")):
        pytest.skip("pip wheel needs the package index for its build backend: "
                    + built.stderr.strip().splitlines()[-1])
    assert built.returncode == 0, built.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("jaxcr-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        assert "jaxcr = jaxcr.main:main" in z.read(entry).decode()
        z.extractall(tmp_path / "site")  # a wheel of pure Python installs by unpacking
    shipped = {f"jaxcr/configs/{p.name}" for p in (ROOT / "configs").glob("*.yaml")}
    assert shipped and shipped <= names
    site = tmp_path / "site"
    away = tmp_path / "elsewhere"
    away.mkdir()
    wenv = {**env, "PYTHONPATH": str(site)}
    where = run(["-c", "import jaxcr, jaxcr.cli as c; print(jaxcr.__file__); "
                       "print(c.config_path('table3'))"], away, wenv)
    assert where.returncode == 0, where.stderr[-2000:]
    module, config = where.stdout.split()
    assert Path(module).is_relative_to(site) and Path(config).is_relative_to(site)
    listed = run(["-m", "jaxcr.main", "configs"], away, wenv)
    assert listed.returncode == 0 and "table3_enveloping" in listed.stdout
    found = run(["-m", "jaxcr.experiment", "table3_enveloping", "--set", "rounds=0"], away, wenv)
    assert found.returncode == 2
    one_error_line(found.stderr, "rounds: expected a value > 0")
    assert list(away.iterdir()) == []
