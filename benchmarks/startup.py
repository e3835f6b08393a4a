"""Start-up cost: the Table 3 CLI run cold (fresh compilation cache) and warm, side by side.

    python benchmarks/startup.py [--config configs/table3.yaml] [--repeat 3] [--suite]
    python benchmarks/startup.py --against /path/to/other/checkout [--repeat 2]

Each repeat runs ``python -m jaxcr.experiment CONFIG --quiet`` in fresh processes: once
with ``JAXCR_COMPILATION_CACHE`` pointing at an empty folder (cold: everything is traced
and compiles), once more on the same folder (warm: every program's traced form is read
from ``jaxcr.warmstart``'s store beside the cache and its compiled form loads from the
cache), once more with ``JAXCR_WARM_START=0`` (warm, but traced again as before issue
21), and once with the cache off. Prints wall time (median and range) and the CPU time of
each. ``--suite`` also times ``python -m pytest`` on a fresh cache folder and again on
the same folder (``tests/conftest.py`` reads ``JAXCR_TEST_CACHE``) and prints pytest's
summary line.

``--against CHECKOUT`` compares two commits side by side instead: each repeat runs the
CLI cold then warm (the same fresh cache folder) with ``CHECKOUT``'s jaxcr and then with
this one's, interleaved, and prints both and their ratios (a worktree of the other
commit: ``git worktree add /tmp/old <rev>``).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from jaxcr import warmstart

ROOT = Path(__file__).resolve().parents[1]


def timed(cmd: list[str], env: dict, check: bool = True,
          cwd: Path = ROOT) -> tuple[float, float, str]:
    """Wall and CPU (user + system of the child) seconds of ``cmd``, and its last line."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if check and res.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = res.stdout.strip().splitlines()
    return wall, cpu, lines[-1] if lines else ""


def show(name: str, runs: list[tuple[float, float, str]], last: bool = False) -> None:
    if not runs:
        return
    w = np.array([r[0] for r in runs])
    c = np.array([r[1] for r in runs])
    print(f"{name:23s}: wall {np.median(w):6.1f} s [{w.min():.1f}-{w.max():.1f}], "
          f"cpu {np.median(c):6.1f} s" + (f"  ({runs[-1][2]})" if last else ""), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/table3.yaml")
    ap.add_argument("--repeat", type=int, default=3, help="CLI repeats (0: none)")
    ap.add_argument("--suite", action="store_true", help="also time the test suite")
    ap.add_argument("--against", type=Path, help="another checkout to compare side by side")
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}", flush=True)
    if args.against is not None:
        return against(args.against.resolve(), args.config, args.repeat)
    warm, traced = "warm (cache filled)", "warm, traced again"
    res: dict[str, list] = {"cold (fresh cache)": [], warm: [], traced: [], "no cache": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            cache = Path(tmp) / f"cache{i}"
            cli = [sys.executable, "-m", "jaxcr.experiment", args.config, "--quiet"]
            for j, (name, folder) in enumerate((("cold (fresh cache)", cache), (warm, cache),
                                                (traced, cache), ("no cache", "0"))):
                env = dict(os.environ, JAXCR_COMPILATION_CACHE=str(folder))
                if name == traced:  # the compiled programs cached, the traced ones not read
                    env[warmstart.ENV] = "0"
                out = Path(tmp) / f"out{i}-{j}"
                res[name].append(timed(cli + ["--out", str(out)], env))
        for name, runs in res.items():
            show(name, runs)
        if args.suite:
            cache = Path(tmp) / "suite-cache"
            env = dict(os.environ, JAXCR_TEST_CACHE=str(cache))
            cmd = [sys.executable, "-m", "pytest", "-q", "-o", "addopts=", "-p", "no:cacheprovider"]
            show("test suite, fresh cache", [timed(cmd, env, check=False)], last=True)
            show("test suite, warm cache", [timed(cmd, env, check=False)], last=True)


def against(other: Path, config: str, repeat: int) -> None:
    """Cold and warm CLI runs of ``other``'s jaxcr and this one's, interleaved."""
    if not (other / "jaxcr" / "__init__.py").exists():
        sys.exit(f"--against: expected a jaxcr checkout, got {other}")
    sides = {f"{other.name} (other)": other, "this checkout": ROOT}
    res: dict[tuple[str, str], list] = {(s, k): [] for s in sides for k in ("cold", "warm")}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(max(1, repeat)):
            for side, root in sides.items():
                cache = Path(tmp) / f"cache-{i}-{root.name}"
                for kind in ("cold", "warm"):
                    env = dict(os.environ, JAXCR_COMPILATION_CACHE=str(cache),
                               PYTHONPATH=str(root))
                    cli = [sys.executable, "-m", "jaxcr.experiment", str(ROOT / config),
                           "--quiet", "--overwrite", "--out", str(Path(tmp) / "out")]
                    res[(side, kind)].append(timed(cli, env, cwd=root))
    print(config)
    for (side, kind), runs in res.items():
        show(f"{side}, {kind}", runs)
    for kind in ("cold", "warm"):
        a, b = (np.array([r[0] for r in res[(s, kind)]]) for s in sides)
        print(f"{kind}: other / this = {np.median(a) / np.median(b):.2f}x (medians; per "
              f"repeat {', '.join(f'{x / y:.2f}' for x, y in zip(a, b))})")


if __name__ == "__main__":
    main()
