"""Result folders: what they hold, how a run's rows and summary are made, and reading one.

One module per job:

* ``schema``: the run-file contract -- file names, every column of ``runs.parquet`` and
  ``trajectories.parquet`` (``COLUMN_DOCS``), the row builders (``outcome_rows``,
  ``trajectory_rows``), and the tables' metadata (``write_table``, ``read_metadata``);
* ``provenance``: the run's description in that metadata (``describe``: config,
  versions, machine, git state);
* ``summary``: ``summary.csv`` / ``summary.md`` (``summarize`` over the one aggregation
  ``jaxcr.aggregate``, ``summary_markdown``, ``paper_note``);
* ``reader``: the strict reader (``load(folder) -> Results``), which rebuilds every
  variant and the config from the metadata or fails with a one-line ``ResultsError``.

This ``__init__`` only gathers their public names: ``jaxcr.results.X`` is the one
spelling callers (the runner, the API, the figures, the notebook) use.
"""

from jaxcr.errors import ResultsError
from jaxcr.results.provenance import describe
from jaxcr.results.reader import (Results, check_folder, config_from_metadata, load,
                                  variants_from_metadata)
from jaxcr.results.schema import (COLUMN_DOCS, KIND_BYTES, METADATA_KEY, RUN_LAYOUT, RUNS,
                                  SUMMARY_CSV, SUMMARY_MD, TRAJECTORIES, TRAJECTORY_LAYOUT,
                                  Column, cable_columns, columns_page, outcome_rows, q_columns,
                                  read_metadata, row_bytes, run_columns, sort_runs,
                                  trajectory_columns, trajectory_rows, write_table)
from jaxcr.results.summary import (hidden_collisions, markdown_cell, moves, paper_note,
                                   summarize, summary_markdown)

__all__ = ["COLUMN_DOCS", "KIND_BYTES", "METADATA_KEY", "RUNS", "RUN_LAYOUT", "SUMMARY_CSV",
           "SUMMARY_MD", "TRAJECTORIES", "TRAJECTORY_LAYOUT", "Column", "Results",
           "ResultsError", "cable_columns", "check_folder", "columns_page",
           "config_from_metadata", "describe",
           "hidden_collisions", "load", "markdown_cell", "moves", "outcome_rows", "paper_note",
           "q_columns", "read_metadata", "row_bytes", "run_columns", "sort_runs", "summarize",
           "summary_markdown", "trajectory_columns", "trajectory_rows",
           "variants_from_metadata", "write_table"]
