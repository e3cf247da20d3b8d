"""Dry simulations against the dry-limit theory: the paper's Fig. 2 and its error table.

For each lens area, Evolver runs at a grid of driving velocities up to a fraction of the
theory's critical velocity; the steady height, driving pressure and turning angle are
compared with :func:`evolver_wrap.theory.steady_lens`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from . import theory
from .files import write_table
from .scene import DEFAULT_SCENE, Scene, parse_override
from .sweep import Point, run_points

#: Coarse numerics for a smoke check (the paper's explicit scheme, segments twice the
#: paper's, dt at the stability limit).
QUICK_NUMERICS = {"numerics.preset": "paper", "numerics.segment_min": 0.01,
                  "numerics.segment_max": 0.03, "numerics.dt": 2e-5, "numerics.t_max": 3.0}


def velocity_grid(area: float, n: int, fraction: float) -> np.ndarray:
    vc = theory.critical_velocity(area).velocity
    return np.round(np.linspace(fraction * vc / n, fraction * vc, n), 4)


def theory_row(area: float, v: float) -> dict[str, float]:
    th = theory.steady_lens(area, v)
    return {"height_theory": th.height, "drive_pressure_theory": th.drive_pressure,
            "phi_theory": th.phi}


def validation_points(areas: Sequence[float], out: Path, n_velocities: int, fraction: float,
                      numerics: Sequence[str] = (), quick: bool = False,
                      base: Scene = DEFAULT_SCENE) -> tuple[list[Point], list[dict[str, float]]]:
    """The runs of :func:`validate` (points and their area and velocity), not run."""
    overrides = dict(QUICK_NUMERICS) if quick else {}
    overrides.update(dict(parse_override(o) for o in numerics))
    points, meta = [], []
    for area in areas:
        for v in velocity_grid(area, n_velocities, fraction):
            scene = base.with_overrides({**overrides, "lens.area": area,
                                         "drive.velocity": float(v)})
            points.append(Point(scene, Path(out) / f"A{area:g}_V{v:g}"))
            meta.append({"area": area, "velocity": float(v)})
    return points, meta


def validate(areas: Sequence[float] = (0.205,), out: Path = Path("runs/validate"),
             n_velocities: int = 8, fraction: float = 0.9, numerics: Sequence[str] = (),
             workers: int | None = None, quick: bool = False,
             base: Scene = DEFAULT_SCENE) -> pd.DataFrame:
    """Run the grid, write ``validation.csv`` and ``fig2.png`` in ``out``; return the table."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    points, meta = validation_points(areas, out, n_velocities, fraction, numerics, quick, base)
    results = run_points(points, workers=workers, label="validate")
    rows = []
    for m, res in zip(meta, results, strict=True):
        row = {**m, "status": res.get("status"), "t_end": res.get("t_end"),
               "height": res.get("height"), "drive_pressure": res.get("drive_pressure"),
               "phi": res.get("phi"), "lens_area_drift": res.get("lens_area_drift"),
               "wall_s": res.get("wall_s"), "cpu_s": res.get("cpu_s"),
               "run_dir": res.get("run_dir")}
        row.update(theory_row(m["area"], m["velocity"]))
        for k in ("height", "drive_pressure", "phi"):
            if row[k] is not None:
                row[f"{k}_rel_err"] = row[k] / row[f"{k}_theory"] - 1
        rows.append(row)
    table = pd.DataFrame(rows)
    write_table(out / "validation.csv", table)
    plot_fig2(table, out / "fig2.png")
    return table


def plot_fig2(table: pd.DataFrame, path: Path) -> Path:
    """Paper Fig. 2: (a) h vs P_d, (b) phi vs P_d, (c) P_d vs V_d; theory curves, sim points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for i, (area, group) in enumerate(table.groupby("area")):
        c = f"C{i}"
        vc = theory.critical_velocity(area)
        vs = np.linspace(0, vc.velocity, 120)
        curve = [theory.steady_lens(area, v) for v in vs]
        pd_, h, ph = (np.array([getattr(s, k) for s in curve])
                      for k in ("drive_pressure", "height", "phi"))
        axes[0].plot(pd_, h, color=c, label=f"theory A_b={area:g}")
        axes[1].plot(pd_, ph, color=c)
        axes[2].plot(vs, pd_, color=c)
        ok = group[group["status"] == "steady"]
        axes[0].plot(ok["drive_pressure"], ok["height"], "o", color=c, mfc="none",
                     label=f"Evolver A_b={area:g}")
        axes[1].plot(ok["drive_pressure"], ok["phi"], "o", color=c, mfc="none")
        axes[2].plot(ok["velocity"], ok["drive_pressure"], "o", color=c, mfc="none")
        for ax in axes[:2]:
            ax.axvline(vc.drive_pressure, color=c, ls=":", lw=0.8)
        axes[2].axvline(vc.velocity, color=c, ls=":", lw=0.8)
    labels = [("driving pressure P_d", "lens height h", "(a)"),
              ("driving pressure P_d", "turning angle phi (rad)", "(b)"),
              ("driving velocity V_d", "driving pressure P_d", "(c)")]
    for ax, (xl, yl, tag) in zip(axes, labels, strict=True):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(tag, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Dry lens: steady states, Evolver against the dry-limit theory "
                 "(dotted: critical point)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
