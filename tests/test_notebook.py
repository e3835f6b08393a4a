"""experiments/analysis.ipynb: committed without outputs, and it runs top to bottom on a
small result folder (its eq. 37-39 check passes, figures are displayed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import write_results  # noqa: E402  (the synthetic result folder)

NOTEBOOK = Path(__file__).resolve().parents[1] / "experiments" / "analysis.ipynb"


def test_notebook_has_no_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    assert nb.nbformat == 4
    assert nb.metadata["kernelspec"]["name"] == "python3"
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


README = NOTEBOOK.parents[1] / "README.md"


def readme_command() -> str:
    """The README's headless notebook command, as written there."""
    lines = [ln for ln in README.read_text().splitlines()
             if ln.startswith("JAXCR_RESULTS=") and "nbconvert" in ln]
    assert len(lines) == 1, lines
    return lines[0]


def test_notebook_executes_as_the_readme_says(tmp_path):
    """The README's headless command, typed as written in a repository folder (here a copy
    of the notebook beside a small ``results/table3``), with ``JAXCR_COMPARE`` set to a
    second folder as the README suggests."""
    pytest.importorskip("nbconvert")
    root = tmp_path / "repo"
    (root / "experiments").mkdir(parents=True)
    (root / "experiments" / NOTEBOOK.name).write_bytes(NOTEBOOK.read_bytes())
    write_results(root / "results" / "table3")
    other = write_results(tmp_path / "b", seed=1, n_rounds=6)
    bindir = str(Path(sys.executable).parent)  # jupyter beside this Python
    env = {**os.environ, "PATH": bindir + os.pathsep + os.environ.get("PATH", ""),
           "PWD": str(root), "JAXCR_COMPARE": str(other)}
    env.pop("JAXCR_RESULTS", None)
    done = subprocess.run(["bash", "-c", readme_command()], cwd=root, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    out = root / "experiments" / "analysis.out.ipynb"
    nb = nbformat.read(out, as_version=4)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "summary.csv matches eq. (37)-(39)" in text
    assert f"results: {(root / 'results' / 'table3').resolve()}" in text
    assert "B-A" in "".join(str(o.get("data", {})) for o in outputs)  # compared A with B
    pngs = [o for o in outputs if o.output_type == "display_data" and "image/png" in o.data]
    assert len(pngs) >= 4  # Table 3, outcomes, Figure 9, a motion figure


def test_the_executed_copy_is_ignored_by_git():
    """The README's command writes ``experiments/analysis.out.ipynb``: git ignores it."""
    if not (NOTEBOOK.parents[1] / ".git").exists():
        pytest.skip("not a git checkout")
    done = subprocess.run(["git", "check-ignore", "-q", "experiments/analysis.out.ipynb"],
                          cwd=NOTEBOOK.parents[1])
    assert done.returncode == 0


def test_a_missing_folder_names_the_variable(tmp_path):
    """A ``JAXCR_RESULTS`` that is not there fails naming the variable, not RESULTS_DIR."""
    pytest.importorskip("nbconvert")
    env = {**os.environ, "JAXCR_RESULTS": "no/such/folder", "PWD": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-m", "jupyter", "nbconvert", "--to", "notebook", "--execute",
         str(NOTEBOOK), "--output", str(tmp_path / "x.ipynb")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode != 0
    raised = [ln for ln in done.stderr.splitlines() if "FileNotFoundError" in ln]
    assert raised and "JAXCR_RESULTS: no/such/folder not found" in raised[-1]


def test_notebook_detects_a_wrong_summary(tmp_path, monkeypatch):
    """The eq. (37)-(39) check fails on a summary.csv that does not match runs.parquet.

    Runs the notebook's cells up to the check in this process (no kernel start-up).
    """
    results = write_results(tmp_path / "a", traj_rounds=())
    summary = results / "summary.csv"
    text = summary.read_text()
    row = "paper_best/with_posture,8,4,0.5,"  # variant, rounds, successes, success_rate
    assert row in text
    summary.write_text(text.replace(row, "paper_best/with_posture,8,4,0.6,"))
    monkeypatch.setenv("JAXCR_RESULTS", str(results))
    monkeypatch.chdir(NOTEBOOK.parent)
    nb = nbformat.read(NOTEBOOK, as_version=4)
    check = next(i for i, c in enumerate(nb.cells) if "def recompute" in c.source)
    namespace: dict = {}
    with pytest.raises(AssertionError, match="success_rate"):
        for cell in nb.cells[:check + 1]:
            if cell.cell_type == "code":
                source = "\n".join(ln for ln in cell.source.splitlines() if not ln.startswith("%"))
                exec(compile(source, f"<cell {cell.get('id', '?')}>", "exec"), namespace)
    assert "recompute" in namespace  # it failed in the check, not before
