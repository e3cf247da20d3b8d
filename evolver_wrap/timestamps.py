"""Timestamps of the run records (UTC, ISO 8601, to the second)."""

from __future__ import annotations

import datetime as _dt


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
