"""Pictures of runs: film shapes from the dumps, with the walls, and the time series."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .dump import Dump, film_polylines, parse_dump  # noqa: E402
from .run import Run  # noqa: E402

FILM_NAMES = {1: "spanning film", 2: "upstream lens film", 3: "downstream lens film"}


def draw_films(ax: plt.Axes, dump: Dump, *, color: str = "k", label: str | None = None,
               shift_x: float = 0.0, lw: float = 1.2) -> None:
    """Draw every film of a dump (edges with film > 0), x shifted by ``shift_x``."""
    first = True
    for _, pts in sorted(film_polylines(dump, by="film").items()):
        pts = np.asarray(pts)
        ax.plot(pts[:, 0] + shift_x, pts[:, 1], color=color, lw=lw,
                label=label if first else None)
        first = False


def junction_x(dump: Dump) -> float:
    v = dump.vertices
    return float(v.loc[v["vkind"] == 1, "x"].mean())


def plot_shapes(run: Run, path: Path | None = None, times: Sequence[float] | None = None,
                *, centre: bool = True) -> Path:
    """Film shapes at the given times (default: initial and final), walls drawn.

    With ``centre`` each shape is shifted so its junction is at x=0, so shapes far apart
    along the channel can be compared.
    """
    dumps = run.dumps()
    if not dumps:
        raise FileNotFoundError(f"{run.path}: no dumps to draw")
    if times is None:
        chosen = [dumps[0], dumps[-1]] if len(dumps) > 1 else dumps
    else:
        chosen = [min(dumps, key=lambda tp, t=t: abs(tp[0] - t)) for t in times]
    width = run.scene.channel.width
    fig, ax = plt.subplots(figsize=(6, 4.2))
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(chosen)))
    for (t, p), c in zip(chosen, colors, strict=False):
        d = parse_dump(p)
        draw_films(ax, d, color=c, label=f"t = {t:.3g}",
                   shift_x=-junction_x(d) if centre else 0.0)
    ax.axhline(0, color="0.3", lw=3)
    ax.axhline(width, color="0.3", lw=3)
    ax.set_aspect("equal")
    ax.set_xlim(-0.8 * width, 0.8 * width)
    ax.set_ylim(-0.05 * width, 1.05 * width)
    ax.set_xlabel("x - x_junction" if centre else "x")
    ax.set_ylabel("y")
    sc = run.scene
    title = f"Lens A_b = {sc.lens.area:g}"
    if sc.wet:
        title += (f", A_PB/A_b = {sc.plateau_borders.area_ratio:g}, "
                  f"theta = {sc.plateau_borders.contact_angle:g}")
    title += f", V_d = {sc.drive.velocity:g}" if sc.drive else " (static)"
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    path = path or run.path / "shapes.png"
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_timeseries(run: Run, path: Path | None = None) -> Path:
    """Height, turning angle and driving pressure against time."""
    ts = run.timeseries
    if ts.empty:
        raise ValueError(f"{run.path}: empty time series")
    fig, axes = plt.subplots(3, 1, figsize=(6, 6.5), sharex=True)
    panels = [("height", "height h"), ("phi", "turning angle phi (rad)"),
              ("drive_pressure", "driving pressure P_d")]
    for ax, (col, lab) in zip(axes, panels, strict=True):
        ax.plot(ts["t"], ts[col], lw=1)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t")
    s = run.summary
    axes[0].set_title(f"status: {s.get('status', '?')}, t_end = {s.get('t_end', 0):.3g}")
    fig.tight_layout()
    path = path or run.path / "timeseries.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_run(run: Run, times: Sequence[float] | None = None) -> list[Path]:
    """Every standard picture of a run; returns the files written."""
    out = [plot_shapes(run, times=times)]
    if not run.timeseries.empty and len(run.timeseries) > 1:
        out.append(plot_timeseries(run))
    return out
