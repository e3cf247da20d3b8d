"""The consumer of Evolver's output while a run goes: every protocol line (protocol.py)
into the run directory's tables (time series, bubbles, films in long form), the status, the
steady windows, the detachment, and the progress bar."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import protocol
from .evolver import output_error
from .rundir import (
    BUBBLE_COLUMNS,
    BUBBLES_FILE,
    FILM_COLUMNS,
    FILMS_FILE,
    TIMESERIES_FILE,
)
from .tables import CsvTable, film_names
from .topology import Topology


class LineConsumer:
    """Evolver's output lines, parsed by the protocol and handed to ``_on_<tag>`` (the kinds
    a consumer has no handler for pass by); a failed write names the time series."""

    def __call__(self, line: str) -> None:
        try:
            self.consume(line)
        except OSError as exc:
            raise output_error(exc, TIMESERIES_FILE) from exc

    def consume(self, line: str) -> None:
        rec = protocol.parse(line)
        if rec is None:
            return
        handler = getattr(self, f"_on_{rec.tag.lower()}", None)
        if handler is not None:
            handler(rec)


class OutputStream(LineConsumer):
    """Consumes Evolver's output lines: time-series rows, bubble rows and film lengths to
    CSV, status, steady windows, detachment, progress."""

    def __init__(self, out: Path, topology: Topology | None, t_max: float,
                 progress: Callable[[float], None] | None, append: bool = False):
        self.ts = CsvTable(out / TIMESERIES_FILE, append)
        self.bubbles = CsvTable(out / BUBBLES_FILE, append, BUBBLE_COLUMNS)
        self.films = CsvTable(out / FILMS_FILE, append, FILM_COLUMNS)
        self.film_names = [f.name for f in topology.films] if topology else []
        self.window_names = ([o.name for o in topology.observables if o.steady] if topology
                             else ["height", "phi", "drive_pressure"])
        self.status = "failed"
        self.reason = "no STATUS line from Evolver"
        self.steps = 0
        self.steps_rejected = 0
        self.windows: list[dict[str, Any]] = []
        self.t = 0.0
        self.t_max = t_max
        self.progress = progress
        self.detach: dict[str, Any] | None = None
        self.dumps: list[tuple[float, str]] = []

    @property
    def columns(self) -> list[str] | None:
        return self.ts.columns

    @property
    def rows_dropped(self) -> int:
        """Rows no table could take (their width was not the header's)."""
        return self.ts.dropped + self.bubbles.dropped + self.films.dropped

    # ------------------------------------------------------------------ one per line kind
    def _on_ts(self, rec: protocol.Record) -> None:
        if self.ts.row(rec.items):
            self.t = float(rec.items[0])
            if self.progress:
                self.progress(self.t)

    def _on_header(self, rec: protocol.Record) -> None:
        if self.ts.columns is None:
            self.ts.header(rec.items)

    def _on_bubble(self, rec: protocol.Record) -> None:
        self.bubbles.row([rec[c] for c in BUBBLE_COLUMNS])

    def _on_filmheader(self, rec: protocol.Record) -> None:
        self.film_names = list(rec.items)

    def _on_films(self, rec: protocol.Record) -> None:
        t = rec["t"]
        names = film_names(self.film_names, len(rec.items))
        self.films.rows([[t, name, length] for name, length in zip(names, rec.items,
                                                                   strict=True)])

    def _on_status(self, rec: protocol.Record) -> None:
        self.status, self.reason = rec["status"], rec["reason"]

    def _on_window(self, rec: protocol.Record) -> None:
        names, f = self.window_names, rec.items
        if len(f) == 2 * len(names):
            means = dict(zip(names, f[:len(names)], strict=True))
            changes = dict(zip(names, f[len(names):], strict=True))
            self.windows.append({"t": rec["t"], **means, "changes": changes})

    def _on_steps(self, rec: protocol.Record) -> None:
        self.steps, self.steps_rejected = rec["steps"], rec["rejected"]

    def _on_detach(self, rec: protocol.Record) -> None:
        self.detach = dict(rec.values)

    def _on_dump(self, rec: protocol.Record) -> None:
        self.dumps.append((rec["t"], rec["file"]))

    def close(self) -> None:
        for table in (self.ts, self.bubbles, self.films):
            table.close()
