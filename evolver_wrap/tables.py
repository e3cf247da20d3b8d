"""CSV tables written row by row as a run streams (appended to on a resume).

A row whose width differs from the table's header is not written; it is counted, and the
run's stream reports the count (``rows_dropped`` in summary.json), so that no row is lost
without a word. The films' table is in long form (``t, film, length``): a T1 that adds or
frees a film slot changes the number of rows per report, never the width of a row.
"""

from __future__ import annotations

import csv
from pathlib import Path


class CsvTable:
    """A CSV file written row by row (appended to on a resume, keeping its header)."""

    def __init__(self, path: Path, append: bool, columns: list[str] | None = None):
        self.path = path
        self.columns = columns
        self.dropped = 0  #: rows refused for their width
        if append and path.exists() and path.stat().st_size > 0:
            with open(path) as fh:
                self.columns = fh.readline().strip().split(",")
            self.header_written = True
        else:
            append = False
            self.header_written = False
        self.file = open(path, "a" if append else "w", newline="")  # noqa: SIM115
        self.writer = csv.writer(self.file)

    def header(self, columns: list[str]) -> None:
        if not self.header_written:
            self.columns = columns
            self.writer.writerow(columns)
            self.header_written = True

    def row(self, fields: list[object]) -> bool:
        """Write one row; False (and counted in ``dropped``) if its width is not the
        header's."""
        if not self.columns or len(fields) != len(self.columns):
            self.dropped += 1
            return False
        if not self.header_written:
            self.header(self.columns)
        self.writer.writerow(fields)
        self.file.flush()
        return True

    def rows(self, rows: list[list[object]]) -> None:
        for r in rows:
            self.row(r)

    def close(self) -> None:
        try:
            self.file.close()
        except OSError:  # its last flush failed too: already reported by the first one
            pass


def film_names(names: list[str], n: int) -> list[str]:
    """Names of film slots 1..n: the topology's (or FILMHEADER's) names, ``film_<id>``
    for slots a T1 added."""
    return [names[i] if i < len(names) else f"film_{i + 1}" for i in range(n)]
