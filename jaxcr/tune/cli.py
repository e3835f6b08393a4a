"""``python -m jaxcr.tune CONFIG``: the tuner's command line (the package docstring)."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from pathlib import Path

from jaxcr import cli, runtime, storage
from jaxcr import config as cfg
from jaxcr.errors import UserError
from jaxcr.tune.loop import RayPopulation, run
from jaxcr.tune.space import TuneConfig, check


def _parser() -> argparse.ArgumentParser:
    doc = importlib.import_module("jaxcr.tune").__doc__  # the package's usage
    p = cli.Parser(prog="python -m jaxcr.tune", description=doc.split("\n\n")[0])
    p.add_argument("config", help="YAML tune config (see configs/tune_*.yaml)")
    p.add_argument("--out", help="output directory (default: results/<name>/)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value, YAML syntax (repeatable)")
    p.add_argument("--resume", action="store_true", help="continue the tune run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    cli.add_backend_arguments(p, "where each iteration's population is planned "
                              "(default: here)")
    return p


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        config = cfg.parse(args.config, args.set, model=TuneConfig)
        runtime.configure_engine(config.precision, config.engine)
        resolved = cfg.resolve(config)
        check(resolved)
        out = Path(args.out) if args.out else Path("results") / config.name
        storage.check_out_dir(out, resolved.digest, args.resume)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, cli.raise_interrupted)
    t0 = time.perf_counter()
    population = None
    try:
        if args.backend == "ray":
            population = RayPopulation(resolved, args.address)
        hist = run(resolved, out, resume=args.resume, progress=not args.quiet,
                   population=population)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (cli.Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, cli.Interrupted) else signal.SIGINT
        print(f"interrupted: the last finished iteration is kept in {out}; rerun with "
              "--resume to continue", file=sys.stderr, flush=True)
        return 128 + int(signum)
    finally:
        if population is not None:
            population.close()
    print((out / "evaluation.md").read_text(), end="")
    print(f"{len(hist)} iterations in {time.perf_counter() - t0:.1f} s -> {out}")
    return 0
