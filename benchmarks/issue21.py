"""Every figure issue 21 asks for, in one run: each benchmark in its own process, in turn.

    python benchmarks/issue21.py [--repeat 2] [--quick]

1. ``enveloping_speed.py --groups 64,32``: Table 3 after compilation for ``paper_best``
   and ``enveloping``, the enveloping plan-step in paper plan-steps;
2. ``moving_target.py``: what a tumbling target, a hold and a free-floating base cost
   per plan-step against the hovering target;
3. ``startup.py`` on ``configs/table3_enveloping.yaml`` and ``configs/table3.yaml``: the
   CLI cold (fresh compilation cache) and warm;
4. ``python -m jaxcr.tune`` on ``tune_enveloping.yaml`` (population 32 x 256) and
   ``tune_paper_best.yaml``: the seconds of each iteration (the first one compiles);
5. ``planner_speed.py``: the engine against one-at-a-time plans and a Python loop;
6. where JAX's default backend is a GPU, ``gpu.py --rounds 10000,100000,1000000``
   (plans per second); on a CPU it says so and skips it.

``--quick`` runs every step at a size for checking the script (100 rounds, the smoke
config for the CLI, a population of 4 x 16, 2 iterations), not for its numbers. Each
child's output is printed as it ran, warnings left out; the machine should be otherwise
idle (the load average is printed first).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"


def steps(args) -> list[tuple[str, list[str]]]:
    quick = args.quick
    rep = str(1 if quick else args.repeat)
    py = sys.executable
    cli = ["configs/smoke.yaml"] if quick else ["configs/table3_enveloping.yaml",
                                               "configs/table3.yaml"]
    def sets(**kv):
        return [a for k, v in kv.items() for a in ("--set", f"tune.{k}={v}")]

    if quick:
        tunes = {"configs/tune_enveloping.yaml": sets(population=4, rounds=16, iterations=2),
                 "configs/tune_paper_best.yaml": sets(population=4, rounds=16, iterations=2)}
    else:  # enveloping at paper_best's population (its config's is 16 x 128)
        tunes = {"configs/tune_enveloping.yaml": sets(population=32, rounds=256, iterations=3),
                 "configs/tune_paper_best.yaml": sets(iterations=3)}
    evaluation = ["--set", f"tune.evaluation.rounds={4 if quick else 10}"]
    out = [
        ("1. enveloping vs paper_best per plan-step (Table 3)",
         [py, str(BENCH / "enveloping_speed.py"), "--repeat", rep, "--groups", "64,32"]
         + (["--rounds", "100", "--part", "100"] if quick else [])),
        ("2. tumbling, hold and free-base overheads",
         [py, str(BENCH / "moving_target.py"), "--repeat", rep]
         + (["--rounds", "32", "--lanes", "16", "--periods", "4"] if quick else [])),
    ]
    for config in cli:
        out.append((f"3. the CLI cold and warm: {config}",
                    [py, str(BENCH / "startup.py"), "--config", config, "--repeat", "1"]))
    for preset in ("enveloping", "paper_best"):
        out.append((f"3. the step as a program: {preset}",
                    [py, str(BENCH / "program_size.py"), "--preset", preset]))
    for config, extra in tunes.items():
        out.append((f"4. tuner iterations: {config}",
                    [py, "-m", "jaxcr.tune", config, *extra, *evaluation, "--out",
                     "{tmp}/" + Path(config).stem]))
    out.append(("5. the engine against one-at-a-time plans and a Python loop",
                [py, str(BENCH / "planner_speed.py")]
                + (["--rounds", "50", "--part", "50", "--single", "10", "--python", "4",
                   "--repeat", "1"] if quick else [])))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="small sizes: checks the script")
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}", flush=True)
    t_all = time.perf_counter()
    failed = []
    with tempfile.TemporaryDirectory(prefix="jaxcr-issue21-") as tmp:
        for title, cmd in steps(args):
            cmd = [c.replace("{tmp}", tmp) for c in cmd]
            shown = " ".join(Path(c).name if c.startswith(str(ROOT)) else c for c in cmd)
            print(f"\n== {title}\n$ {shown}", flush=True)
            t0 = time.perf_counter()
            res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            lines = (res.stdout + res.stderr).splitlines()
            keep = [ln for ln in lines if ln.strip() and "Warning" not in ln
                    and not ln.startswith("  warnings.warn")]
            if "jaxcr.tune" in cmd:  # only the per-iteration lines
                keep = [ln for ln in keep if ln.startswith("iteration")] or keep[-5:]
            print("\n".join(keep), flush=True)
            print(f"({time.perf_counter() - t0:.0f} s, exit status {res.returncode})", flush=True)
            if res.returncode != 0:
                failed.append(title)
        print("\n== 6. GPU plans per second", flush=True)
        import jax

        if jax.default_backend() == "gpu":
            rounds = "1000,10000" if args.quick else "10000,100000,1000000"
            res = subprocess.run([sys.executable, str(BENCH / "gpu.py"), "--rounds", rounds],
                                 cwd=ROOT, capture_output=True, text=True)
            print(res.stdout.strip(), flush=True)
            if res.returncode != 0:
                failed.append("6. gpu")
        else:
            print(f"no GPU (JAX's default backend is {jax.default_backend()}): skipped")
    print(f"\nall in {time.perf_counter() - t_all:.0f} s"
          + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
