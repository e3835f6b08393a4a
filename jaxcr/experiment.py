"""Run a configured Monte Carlo experiment: ``python -m jaxcr.experiment CONFIG``.

Usage (``jaxcr run`` is the same command, ``jaxcr merge DIR`` the same merge)::

    python -m jaxcr.experiment CONFIG [--out DIR] [--set key.path=value ...]
                                      [--resume | --overwrite] [--quiet]
    python -m jaxcr.experiment --resume --out DIR                           # rerun DIR's config
    python -m jaxcr.experiment CONFIG --shard I/N [--out DIR] [--resume]   # one shard
    python -m jaxcr.experiment --merge DIR                                  # join the shards
    python -m jaxcr.experiment CONFIG --backend ray [--address ADDR]        # shards on Ray

``CONFIG`` is a YAML file or the name of a shipped config (``table3``, ``smoke.yaml``:
``cli.config_path``; ``jaxcr configs`` lists them). ``--resume --out DIR`` without a
``CONFIG`` continues the run DIR holds with the config its manifest (or ``runs.parquet``,
or its shards) recorded; ``--set`` values are then applied to that config, and a result
that is not the run DIR holds is refused, as a ``CONFIG`` of another run is.

The config (``jaxcr.config``) is validated completely before anything is written
(``jaxcr.preflight`` also refuses a first step beyond the joint range and runs estimated
to need more than ``limits.memory_gib``); a bad value prints one line ``error: <field
path>: <what was expected>, got <value>`` to stderr and exits with status 2, and so does
an output folder that cannot be created, is written by another process or holds another
run. ``jaxcr.runner`` does the work: each chunk of ``chunk_size``
rounds becomes a Parquet part listed in ``manifest.json``; at the end the parts are
joined into ``runs.parquet`` and ``summary.csv`` / ``summary.md`` are written
(``jaxcr.results`` for the files, ``jaxcr.storage`` for the layout).

Warnings (a corrupt part recomputed on ``--resume``) are one line ``warning: ...`` each.

``--shard I/N`` (0 <= I < N) computes only the I-th of N blocks of parts into a folder
that other shards (processes, hosts) write at the same time; ``--merge DIR`` checks that
every round is there exactly once from shards of one config and code version and writes
``runs.parquet`` and the summaries, row for row what an unsharded run writes
(``jaxcr.shards``). ``--backend ray`` runs the shards as Ray tasks and merges
(``jaxcr.distributed``).

Exit status: 0 done; 2 bad config, command line or output dir (also a write that fails
during the run: finished parts are kept); 130/143 interrupted (SIGINT/SIGTERM: finished
parts are kept, rerun with ``--resume``; with ``--overwrite`` the old run is unchanged).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import signal
import sys
import time
import warnings
from pathlib import Path

from jaxcr import cli, distributed, preflight, presets, results, runner, runtime, shards, storage
from jaxcr import config as cfg
from jaxcr.errors import UserError


def _epilog(prog: str) -> str:
    merge = "jaxcr merge" if prog.startswith("jaxcr") else f"{prog} --merge"
    return cli.epilog(
        cli.wrap("CONFIG is a YAML file, or the name of a shipped config (with or without "
                 ".yaml; an existing path is read first): 'jaxcr configs' lists them. The "
                 "output folder is results/<name>/ under the current folder unless --out "
                 "says otherwise."),
        cli.presets_section(presets.DESCRIPTIONS),
        cli.examples(
            (f"{prog} table3", "Table 3 -> results/table3/"),
            (f"{prog} smoke --set rounds=4 --out /tmp/smoke", "a small run elsewhere"),
            (f"{prog} my.yaml --set seed=1 --set preset=enveloping", "a file of your own"),
            (f"{prog} --resume --out results/table3", "continue an interrupted run"),
            (f"{prog} table3 --shard 0/4 --out results/t3", "one of 4 shards, then:"),
            (f"{merge} results/t3", "join them"),
        ),
        cli.wrap("exit status: 0 done; 2 bad config, command line or output folder; 130/143 "
                 "interrupted (finished parts are kept: rerun with --resume)."),
        cli.wrap(cli.CONFIG_REFERENCE),
    )


def _parser(prog: str = "python -m jaxcr.experiment") -> argparse.ArgumentParser:
    p = cli.Parser(prog=prog, epilog=_epilog(prog),
                   description="Run a configured Monte Carlo experiment into a folder of "
                               "Parquet results (runs.parquet, summary.csv, summary.md).")
    p.add_argument("config", nargs="?", metavar="CONFIG",
                   help="YAML config file or shipped config name (omit with --resume "
                        "--out DIR: the folder's own config)")
    p.add_argument("--out", help="output directory (default: results/<name>/)")
    p.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a config value, YAML syntax (repeatable)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="continue the run in --out (without CONFIG: with its stored config)")
    mode.add_argument("--overwrite", action="store_true",
                      help="replace the run in --out (swapped in only when the new one is done)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--shard", metavar="I/N", help="compute only shard I of N (0-based)")
    p.add_argument("--merge", metavar="DIR", help="merge the finished shards in DIR")
    cli.add_backend_arguments(p, "where the shards run (default: this process)")
    return p


def merge_parser(prog: str = "jaxcr merge") -> argparse.ArgumentParser:
    """The merge's own command line (``jaxcr merge DIR``; ``python -m jaxcr.experiment
    --merge DIR`` is the same)."""
    p = cli.Parser(prog=prog, description="Merge the finished shards of a run (--shard I/N) "
                   "into one result folder: row for row what an unsharded run writes.",
                   epilog=cli.epilog(cli.examples(
                       ("jaxcr run table3 --shard 0/2 --out results/t3", "on one host"),
                       ("jaxcr run table3 --shard 1/2 --out results/t3", "on another"),
                       (f"{prog} results/t3", "when both are done")),
                       cli.wrap("exit status: 0 merged; 2 a shard missing or unfinished, "
                                "mixed configs or code versions, a damaged part, a round "
                                "missing or present twice.")))
    p.add_argument("merge", metavar="DIR", help="the folder the shards wrote")
    return p


def _check_mode(args: argparse.Namespace) -> None:
    """The command line's combinations (``ConfigError`` naming the flag)."""
    if args.merge is not None:
        if args.config is not None or args.shard or args.backend != "local":
            raise cfg.ConfigError("--merge", "expected --merge DIR alone (no CONFIG, --shard "
                                  "or --backend)")
        return
    if args.config is None and not args.resume:
        raise cfg.ConfigError("config", "expected a config file or shipped config name "
                              "(or --resume --out DIR, or --merge DIR)")
    if args.config is None and args.out is None:
        raise cfg.ConfigError("--resume", "expected --out DIR with --resume and no CONFIG "
                              "(the folder whose config to rerun)")
    if args.shard and args.backend == "ray":
        raise cfg.ConfigError("--shard", "expected --shard or --backend ray, not both")
    if args.overwrite and (args.shard or args.backend == "ray"):
        raise cfg.ConfigError("--overwrite", "not with --shard or --backend ray (shards "
                              "resume; remove the folder to start again)")
    if args.address and args.backend != "ray":
        raise cfg.ConfigError("--address", "expected with --backend ray")


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one line ``warning: <message>`` on stderr."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def stored_config(out_dir: str | Path, overrides: list[str] = ()) -> cfg.Config:
    """The config of the run folder ``out_dir`` (``--resume --out DIR`` without CONFIG), with
    ``overrides`` (``--set``) applied: from its manifest (``storage.new_manifest`` keeps the
    run's metadata), else its ``runs.parquet``, else its shards' manifests. ``OutDirError``
    (one line) if the folder is missing or records no config."""
    out = Path(out_dir)
    if not out.is_dir():
        raise storage.OutDirError(f"--out: {out} is not a run folder (it does not exist); "
                                  "--resume without CONFIG continues the run a folder holds")
    found = [(storage.MANIFEST, (storage.read_manifest(out) or {}).get("metadata"))]
    if (out / results.RUNS).is_file():
        with contextlib.suppress(results.ResultsError):
            found.append((results.RUNS, results.read_metadata(out / results.RUNS)))
    for shard, m in sorted(storage.shard_manifests(out).items()):
        found.append((str(storage.manifest_path(out, shard).relative_to(out)), m.get("metadata")))
    for where, meta in found:
        if isinstance(meta, dict) and isinstance(meta.get("config"), dict):
            try:  # as recorded (another jaxcr version may have written it)
                cfg.validate_data(copy.deepcopy(meta["config"]))
            except cfg.ConfigError as exc:
                raise storage.OutDirError(f"--out: {out / where}: its config: {exc}") from None
            return cfg.validate_data(cfg.apply_overrides(copy.deepcopy(meta["config"]),
                                                         list(overrides)))
    raise storage.OutDirError(f"--out: {out} records no config (no {storage.MANIFEST} with the "
                              f"run's metadata, {results.RUNS} or shard manifest); give the "
                              "CONFIG it ran")


def prepare(args: argparse.Namespace) -> tuple[cfg.Resolved, Path]:
    """Everything that can be wrong with the input, checked before any file is written:
    parse, set JAX up (before the first array), resolve, the output folder's path and
    state, then the preflight checks (first step, memory estimate)."""
    _check_mode(args)
    if args.config is None:
        config = stored_config(args.out, args.set)
    else:
        config = cfg.parse(cli.config_path(args.config), args.set)
    runtime.configure_engine(config.precision, config.engine)
    resolved = cfg.resolve(config)
    out = Path(args.out) if args.out is not None else Path("results") / config.name
    if args.shard:
        shards.check_shard_dir(out, resolved.digest, shards.parse_shard(args.shard), args.resume)
    elif args.backend == "ray":
        if storage.holds_files(out) and not args.resume:
            raise storage.OutDirError(f"--out: {out} already holds files; pass --resume to "
                                      "continue its shards, or choose another --out")
        if (out / storage.MANIFEST).exists():
            raise storage.OutDirError(f"--out: {out} holds an unsharded or merged run")
    else:
        storage.check_out_dir(args.out if args.out is not None else out, resolved.digest,
                              args.resume, args.overwrite)
    # the first part's programs compile beside the first-step check's own
    preflight.check(resolved, compile_run=not (args.shard or args.resume
                                               or args.backend == "ray"))
    return resolved, out


def _merge(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    try:
        config = shards.stored_config(args.merge)  # before any array: the shards' precision
        runtime.configure_engine(config.precision, config.engine)
        runs = shards.merge(args.merge)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.merge)
    print((out / "summary.md").read_text(), end="")
    print(f"{len(runs)} runs merged in {time.perf_counter() - t0:.1f} s -> {out}")
    return 0


def merge_main(argv: list[str] | None = None, prog: str = "jaxcr merge") -> int:
    """``jaxcr merge DIR``: the merge alone; returns the exit status."""
    return _merge(merge_parser(prog).parse_args(argv))


def main(argv: list[str] | None = None, prog: str = "python -m jaxcr.experiment") -> int:
    """CLI entry point (``prog``: the name ``--help`` shows); returns the exit status."""
    args = _parser(prog).parse_args(argv)
    if args.merge is not None and args.config is None and not args.shard:
        return _merge(args)
    warnings.showwarning = _show_warning
    try:
        resolved, out = prepare(args)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: nothing was written", file=sys.stderr, flush=True)
        return 128 + int(signal.SIGINT)
    signal.signal(signal.SIGTERM, cli.raise_interrupted)
    replacing = args.overwrite and storage.read_manifest(out) is not None
    t0 = time.perf_counter()
    try:
        if args.shard:
            shard = shards.parse_shard(args.shard)
            merge = "jaxcr merge" if prog.startswith("jaxcr") else f"{prog} --merge"
            n = shards.run_shard(resolved, out, shard, resume=args.resume,
                                 progress=not args.quiet)
            print(f"shard {shard.label}: {n} parts in {time.perf_counter() - t0:.1f} s -> "
                  f"{out}; when every shard is done: {merge} {out}")
            return 0
        if args.backend == "ray":
            runs = distributed.run(resolved, out, args.address, progress=not args.quiet)
        else:
            runs = runner.run(resolved, out, resume=args.resume, progress=not args.quiet,
                              overwrite=args.overwrite)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = exc.filename or out
        print(f"error: --out: cannot write {where}: {exc.strerror or exc}; finished parts "
              "are kept (--resume)", file=sys.stderr)
        return 2
    except (cli.Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, cli.Interrupted) else signal.SIGINT
        kept = (f"the run in {out} is unchanged" if replacing else
                f"finished parts are kept in {out}; rerun with --resume to continue")
        print(f"interrupted: {kept}", file=sys.stderr, flush=True)
        return 128 + int(signum)
    elapsed = time.perf_counter() - t0
    print((out / "summary.md").read_text(), end="")
    print(f"{len(runs)} runs ({resolved.n_rounds} rounds x {len(resolved.variants)} variants) "
          f"in {elapsed:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
