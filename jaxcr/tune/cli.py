"""``python -m jaxcr.tune CONFIG``: the tuner's command line (the package docstring)."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from jaxcr import cli, presets, runtime, storage
from jaxcr import config as cfg
from jaxcr.errors import UserError
from jaxcr.tune.loop import RayPopulation, run
from jaxcr.tune.space import TuneConfig, check


def _epilog(prog: str) -> str:
    return cli.epilog(
        cli.wrap("CONFIG is a tune config: an experiment config (jaxcr run) plus a tune: "
                 "section (objective, iterations, population, rounds, search: the Params "
                 "leaves and their ranges, weights, evaluation). It is a YAML file or the "
                 "name of a shipped one (tune_smoke, tune_enveloping, ...: jaxcr configs "
                 "lists them; an existing path is read first). The output folder is "
                 "results/<name>/ unless --out says otherwise: history.parquet, the "
                 "learning curve, tuned.yaml (an experiment config with the tuned values) "
                 "and the held-out evaluation of the start and the tuned values."),
        cli.presets_section(presets.DESCRIPTIONS),
        cli.examples((f"{prog} tune_smoke --out /tmp/tune", "2 iterations, seconds"),
                     (f"{prog} tune_enveloping", "-> results/tune_enveloping/"),
                     (f"{prog} tune_enveloping --resume", "continue from the last iteration"),
                     ("jaxcr run results/tune_enveloping/tuned.yaml",
                      "reproduce its tuned evaluation")),
        cli.wrap("exit status: 0 done; 2 bad input; 130/143 interrupted (the last finished "
                 "iteration is kept: rerun with --resume)."),
        cli.wrap(cli.CONFIG_REFERENCE))


def _parser(prog: str = "python -m jaxcr.tune") -> argparse.ArgumentParser:
    p = cli.Parser(prog=prog, epilog=_epilog(prog),
                   description="Tune planner parameters with evolution strategies (PGPE, "
                               "batched through the experiment's own lane batching).")
    p.add_argument("config", metavar="CONFIG",
                   help="YAML tune config or shipped name (configs/tune_*.yaml)")
    p.add_argument("--out", help="output directory (default: results/<name>/)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value, YAML syntax (repeatable)")
    p.add_argument("--resume", action="store_true", help="continue the tune run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    cli.add_backend_arguments(p, "where each iteration's population is planned "
                              "(default: here)")
    return p


def main(argv: list[str] | None = None, prog: str = "python -m jaxcr.tune") -> int:
    """CLI entry point (``prog``: the name ``--help`` shows); returns the exit status."""
    args = _parser(prog).parse_args(argv)
    try:
        config = cfg.parse(cli.config_path(args.config), args.set, model=TuneConfig)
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
