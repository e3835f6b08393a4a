"""``python -m jaxcr.report RESULTS_DIR [RESULTS_DIR ...] [--out PATH]`` (also ``jaxcr
report``): one self-contained HTML page per result folder and, with several, a comparison
page.

One folder: its page goes to ``--out`` (default ``RESULTS_DIR/report.html``). Several:
each folder's page to ``RESULTS_DIR/report.html`` and the comparison page, linking them, to
``--out`` (required then). Every folder and every output path is checked before anything
is written, and every page is written atomically (a temp file, then a rename), so a bad
input leaves no file. Errors print one line ``error: ...`` naming the argument and exit
with 2.
"""

from __future__ import annotations

import argparse
import sys

from jaxcr import cli
from jaxcr.errors import UserError

PROG = "python -m jaxcr.report"


def _parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = cli.Parser(
        prog=prog,
        description="Write a result folder's report page: one self-contained HTML file "
                    "(opens offline from file://, no server) with the summary and its 95 % "
                    "intervals, the outcome map (click a round to open its 3-D plan with a "
                    "step slider and play button) and the folder's figures. With several "
                    "folders, also a comparison page of their summaries. See docs/REPORT.md.",
        epilog=cli.epilog(
            cli.examples((f"{prog} results/table3", "-> results/table3/report.html"),
                         (f"{prog} results/smoke --out smoke.html", "the page elsewhere"),
                         (f"{prog} results/table3 results/table3_literal --out cmp.html",
                          "each page, and a comparison page")),
            cli.wrap("exit status: 0 done; 2 a missing folder, a folder that is not a result "
                     "folder, or an output path that cannot be written (nothing is written "
                     "then).")))
    p.add_argument("results_dir", metavar="RESULTS_DIR", nargs="+",
                   help="result folder(s) with runs.parquet (python -m jaxcr.experiment)")
    p.add_argument("--out", metavar="PATH",
                   help="one folder: its page (default RESULTS_DIR/report.html); several "
                        "folders: the comparison page (required), each folder's page going "
                        "to RESULTS_DIR/report.html")
    return p


def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    """CLI entry point (``prog``: the name ``--help`` shows); returns the exit status."""
    args = _parser(prog).parse_args(argv)
    folders = list(args.results_dir)
    if len(folders) > 1 and args.out is None:
        print("error: --out: required with several RESULTS_DIR folders (the comparison "
              "page's file, e.g. --out compare.html)", file=sys.stderr)
        return 2
    try:
        from pathlib import Path

        from jaxcr import report, results, runtime

        for f in folders:  # cheap checks first: nothing heavy is loaded for a typo
            results.check_folder(f)
        several = len(folders) > 1
        pages = [report.default_out(f) if several or args.out is None else Path(args.out)
                 for f in folders]
        whats = ["RESULTS_DIR" if several or args.out is None else "--out"] * len(folders)
        for p, what in zip(pages, whats):
            report.check_out(p, what)
        if several:
            report.check_out(args.out)
            resolved = {Path(p).resolve() for p in pages}
            if Path(args.out).resolve() in resolved or len(resolved) < len(pages):
                print("error: --out: the comparison page would overwrite a folder's page "
                      f"({report.PAGE_NAME} of a RESULTS_DIR), or a folder is given twice",
                      file=sys.stderr)
                return 2
        runtime.configure("float64")
        loaded = [results.load(f) for f in folders]
        texts = [report.build_report(res) for res in loaded]
        comparison = None
        if several:
            entries = [(str(f), res, report.page_link(p, Path(args.out).parent))
                       for f, res, p in zip(folders, loaded, pages)]
            comparison = report.build_comparison(entries)
        written = [report.write_html(p, t, what) for p, t, what in zip(pages, texts, whats)]
        if comparison is not None:
            written.append(report.write_html(args.out, comparison))
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for text in texts:
        for note in text.notes:
            print(f"note: {note}", file=sys.stderr)
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
