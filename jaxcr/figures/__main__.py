"""``python -m jaxcr.figures RESULTS_DIR [--out DIR] [--pdf] [--animate]`` (also ``jaxcr
figures``): render a result folder.

Errors (a missing folder, no ``runs.parquet``, metadata that does not describe the run)
print one line ``error: ...`` to stderr and exit with 2.
"""

from __future__ import annotations

import argparse
import sys

import matplotlib

from jaxcr import cli, results, runtime
from jaxcr.figures import make_all

matplotlib.use("Agg")


def _parser(prog: str = "python -m jaxcr.figures") -> argparse.ArgumentParser:
    p = cli.Parser(prog=prog, description="Render the figures of a result folder (written by "
                   "jaxcr run / python -m jaxcr.experiment) as PNG files: the ones its "
                   "scenario has (Table 3 with intervals, Figures 9-15, outcome maps, ...).",
                   epilog=cli.epilog(
                       cli.examples((f"{prog} results/table3", "PNGs into results/table3/figures/"),
                                    (f"{prog} results/smoke --out /tmp/f --pdf", "PDFs too"),
                                    (f"{prog} results/smoke --animate",
                                     "GIFs of the recorded plans")),
                       cli.wrap("exit status: 0 done; 2 a missing folder, no runs.parquet, or "
                                "metadata that does not describe the run.")))
    p.add_argument("results_dir", metavar="RESULTS_DIR", help="folder with runs.parquet")
    p.add_argument("--out", help="output folder (default: RESULTS_DIR/figures)")
    p.add_argument("--pdf", action="store_true", help="also write PDF files")
    p.add_argument("--animate", action="store_true",
                   help="also write a GIF of every plan drawn (needs trajectories.parquet)")
    return p


def main(argv: list[str] | None = None, prog: str = "python -m jaxcr.figures") -> int:
    """CLI entry point (``prog``: the name ``--help`` shows); returns the exit status."""
    args = _parser(prog).parse_args(argv)
    try:
        results.check_folder(args.results_dir)
    except results.ResultsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    runtime.configure("float64")
    try:
        paths = make_all(args.results_dir, args.out, pdf=args.pdf, animate=args.animate)
    except results.ResultsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
