"""The paper's figures, each from one call: runs (cached), a CSV of what is drawn, a PNG.

``reproduce(["fig3"], out)`` writes ``out/fig3/fig3.png`` and ``out/fig3/fig3.csv``; the runs
live under ``out/runs/`` and are shared between figures (same scene = same run). ``quick``
uses coarse numerics and short runs: a smoke check, not the paper's accuracy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from .dump import film_polylines  # noqa: E402
from .files import write_table  # noqa: E402
from .run import Run  # noqa: E402
from .scene import DEFAULT_SCENE, Scene  # noqa: E402
from .sweep import Point, run_points  # noqa: E402

#: The paper's standard wet case: A_b 0.205, A_PB/A_b 0.01, theta 0.18, V_d 2.
WET = {"plateau_borders.area_ratio": 0.01, "plateau_borders.contact_angle": 0.18}
STANDARD_WET = DEFAULT_SCENE.with_overrides(WET)
QUICK = {"numerics.preset": "paper", "numerics.segment_min": 0.01,
         "numerics.segment_max": 0.03, "numerics.dt": 2e-5,
         "numerics.t_max": 0.15, "numerics.dump_interval": 0.05}
#: Time-series figures run this long at most (the paper's Figs. 4-6 show the approach).
SERIES_T_MAX = 2.5


def _scene(overrides: dict[str, Any], quick: bool, t_max: float | None = None) -> Scene:
    o = dict(overrides)
    if t_max is not None:
        o["numerics.t_max"] = t_max
    if quick:
        o.update(QUICK)
    base = DEFAULT_SCENE
    if o.get("plateau_borders.area_ratio", 0) == 0:
        o = {k: v for k, v in o.items() if not k.startswith("plateau_borders.")}
    return base.with_overrides(o)


def run_name(scene: Scene) -> str:
    """A readable directory name that is the same for the same scene in every figure."""
    wet = (f"pb{scene.plateau_borders.area_ratio:g}_th{scene.plateau_borders.contact_angle:g}"
           if scene.wet else "dry")
    v = scene.drive.velocity if scene.drive else 0.0
    return f"A{scene.lens.area:g}_{wet}_V{v:g}-{scene.hash()[:8]}"


def _run_cases(cases: dict[str, dict[str, Any]], out: Path, quick: bool, workers: int | None,
               t_max: float | None) -> dict[str, Run]:
    runs_dir = out / ("runs-quick" if quick else "runs")
    scenes = {name: _scene(o, quick, t_max) for name, o in cases.items()}
    points = {name: Point(sc, runs_dir / run_name(sc)) for name, sc in scenes.items()}
    results = run_points(list(points.values()), workers=workers, label="runs")
    runs = {}
    for (name, p), res in zip(points.items(), results, strict=True):
        if res.get("status") == "failed":
            raise RuntimeError(f"{name}: run failed ({res.get('reason')}); see {p.out}")
        runs[name] = Run(p.out)
    return runs


def _label_panels(axes: Sequence[plt.Axes], xlabel: str, ylabels: Sequence[str]) -> None:
    """Axis labels, (a)/(b) tags and a light grid on a row of panels."""
    for ax, ylabel, tag in zip(axes, ylabels, "abcdef", strict=False):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"({tag})", loc="left")
        ax.grid(alpha=0.3)


def _series_figure(runs: dict[str, Run], path: Path, title: str,
                   height_of: Callable[[Run, pd.DataFrame], pd.Series] | None = None,
                   height_label: str = "lens height h") -> pd.DataFrame:
    rows = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, (name, r) in enumerate(runs.items()):
        ts = r.timeseries
        h = height_of(r, ts) if height_of else ts["height"]
        axes[0].plot(ts["t"], h, color=f"C{i}", label=name, lw=1.2)
        axes[1].plot(ts["t"], ts["phi"], color=f"C{i}", label=name, lw=1.2)
        rows.append(pd.DataFrame({"case": name, "t": ts["t"], "height": ts["height"],
                                  "height_plotted": h, "phi": ts["phi"],
                                  "drive_pressure": ts["drive_pressure"]}))
    _label_panels(axes, "t", (height_label, "rotation angle phi (rad)"))
    axes[1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return pd.concat(rows, ignore_index=True)


def fig3(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Initial and steady shapes, dry (black) against wet (blue), A_b 0.205, V_d 2."""
    runs = _run_cases({"dry": {}, "wet": WET}, out, quick, workers, SERIES_T_MAX)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    rows = []
    for ax, which, tag in zip(axes, ("initial", "final"), "ab", strict=True):
        for name, color in (("dry", "k"), ("wet", "C0")):
            r = runs[name]
            dumps = r.dumps()
            t, p = dumps[0] if which == "initial" else dumps[-1]
            d = r.geometry(t)
            v = d.vertices
            x_ref = float(v.loc[v["vkind"] == 1, "x"].mean())
            for film, pts in film_polylines(d).items():
                ax.plot(pts[:, 0] - x_ref, pts[:, 1], color=color, lw=1.1,
                        label=name if film == 1 else None)
                rows.append(pd.DataFrame({"case": name, "shape": which, "t": t, "curve": film,
                                          "x": pts[:, 0] - x_ref, "y": pts[:, 1]}))
        ax.axhline(0, color="0.4", lw=3)
        ax.axhline(1, color="0.4", lw=3)
        ax.set_aspect("equal")
        ax.set_xlim(-0.7, 0.7)
        ax.set_title(f"({tag}) {'initial shape' if which == 'initial' else 'steady state'}",
                     loc="left")
        ax.legend(fontsize=8)
    fig.suptitle("Lens A_b = 0.205; wet: A_PB/A_b = 0.01, theta = 0.18; V_d = 2 "
                 "(x relative to the junction)")
    fig.tight_layout()
    return _save(out, "fig3", fig, pd.concat(rows, ignore_index=True))


def fig4(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Height and rotation angle against time for A_PB/A_b 0.005, 0.01, 0.02 and dry."""
    cases = {"dry": {}}
    for ratio in (0.005, 0.01, 0.02):
        cases[f"A_PB/A_b = {ratio:g}"] = {"plateau_borders.area_ratio": ratio,
                                         "plateau_borders.contact_angle": 0.18}
    runs = _run_cases(cases, out, quick, workers, SERIES_T_MAX)
    return _series(out, "fig4", runs, "A_b = 0.205, theta = 0.18, V_d = 2")


def fig5(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Effect of the contact angle (0.11-0.43), A_PB/A_b 0.01, V_d 2."""
    cases = {f"theta = {th:g}": {"plateau_borders.area_ratio": 0.01,
                                 "plateau_borders.contact_angle": th}
             for th in (0.11, 0.18, 0.27, 0.35, 0.43)}
    runs = _run_cases(cases, out, quick, workers, SERIES_T_MAX)
    return _series(out, "fig5", runs, "A_b = 0.205, A_PB/A_b = 0.01, V_d = 2")


def fig6(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Effect of lens size, A_PB/A_b 0.02, theta 0.18, V_d 2; height relative to size."""
    cases = {f"A_b = {a:g}": {"lens.area": a, "plateau_borders.area_ratio": 0.02,
                              "plateau_borders.contact_angle": 0.18}
             for a in (0.074, 0.131, 0.205, 0.295)}
    runs = _run_cases(cases, out, quick, workers, SERIES_T_MAX)
    return _series(out, "fig6", runs, "A_PB/A_b = 0.02, theta = 0.18, V_d = 2",
                   height_of=lambda r, ts: ts["height"] / math.sqrt(r.scene.lens.area),
                   height_label="relative height h / sqrt(A_b)")


def fig2(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Dry steady states against the dry-limit theory (see :mod:`evolver_wrap.validate`)."""
    from .validate import validate

    d = out / "fig2"
    validate(out=d, quick=quick, workers=workers, n_velocities=4 if quick else 8)
    return [d / "fig2.png", d / "validation.csv"]


def _series(out: Path, name: str, runs: dict[str, Run], title: str, **kw: Any) -> list[Path]:
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    table = _series_figure(runs, d / f"{name}.png", title, **kw)
    write_table(d / f"{name}.csv", table)
    return [d / f"{name}.png", d / f"{name}.csv"]


def _save(out: Path, name: str, fig: plt.Figure, table: pd.DataFrame) -> list[Path]:
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    fig.savefig(d / f"{name}.png", dpi=130)
    plt.close(fig)
    write_table(d / f"{name}.csv", table)
    return [d / f"{name}.png", d / f"{name}.csv"]


AREAS = (0.074, 0.131, 0.205, 0.295)


def fig7(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Steady height and rotation angle against V_d for four lens sizes (A_PB/A_b 0.01,
    theta 0.18); runs that detach are marked, not drawn as steady states."""
    from .sweep import sweep

    d = out / "fig7"
    areas = AREAS[1:3] if quick else AREAS
    velocities = [1.0, 2.0] if quick else [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    extra = {**QUICK, "numerics.t_max": 1.0} if quick else {"numerics.t_max": 6.0}
    base = DEFAULT_SCENE.with_overrides({**WET, **extra})
    table = sweep(base, {"lens.area": list(areas), "drive.velocity": velocities},
                  d / ("sweep-quick" if quick else "sweep"), workers=workers)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, (area, g) in enumerate(table.groupby("lens.area")):
        g = g.sort_values("drive.velocity")
        ok = g[g["status"] == "steady"]
        for ax, col in zip(axes, ("height", "phi"), strict=True):
            ax.plot(ok["drive.velocity"], ok[col], "o-", color=f"C{i}", label=f"A_b={area:g}")
            det = g[g["status"] == "detached"]
            ax.plot(det["drive.velocity"], [ax.get_ylim()[0]] * len(det), "x", color=f"C{i}")
    _label_panels(axes, "driving velocity V_d",
                  ("steady lens height h", "steady rotation angle phi (rad)"))
    axes[0].legend(fontsize=8)
    fig.suptitle("Steady states, A_PB/A_b = 0.01, theta = 0.18 (x: detached)")
    fig.tight_layout()
    return _save(out, "fig7", fig, table)


def fig8(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Critical driving velocity against lens size, dry and A_PB/A_b 0.005, 0.01, 0.02."""
    from .critical import critical_velocity_search

    d = out / "fig8"
    # quick: one lens, dry and one wet ratio, a 10 % bracket at the default numerics
    areas = AREAS[2:3] if quick else AREAS
    ratios = (0.0, 0.01) if quick else (0.0, 0.005, 0.01, 0.02)
    tol = 0.1 if quick else 0.02
    extra = {"numerics.t_max": 3.0} if quick else {"numerics.t_max": 6.0}
    rows = []
    for ratio in ratios:
        for area in areas:
            o = {**extra, "lens.area": area}
            if ratio > 0:
                o.update({"plateau_borders.area_ratio": ratio,
                          "plateau_borders.contact_angle": 0.18})
            scene = DEFAULT_SCENE.with_overrides(o)
            res = critical_velocity_search(scene, tol=tol, workers=workers,
                                           out=d / ("runs-quick" if quick else "runs")
                                           / f"ratio{ratio:g}_A{area:g}", progress=False)
            rows.append({"area_ratio": ratio, "area": area, "critical_velocity": res.velocity,
                         "v_lo": res.v_lo, "v_hi": res.v_hi, "converged": res.converged,
                         "theory_dry": res.theory_velocity})
    table = pd.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for i, (ratio, g) in enumerate(table.groupby("area_ratio")):
        ax.errorbar(g["area"], g["critical_velocity"],
                    yerr=[g["critical_velocity"] - g["v_lo"], g["v_hi"] - g["critical_velocity"]],
                    fmt="o-", color=f"C{i}", label="dry" if ratio == 0 else f"A_PB/A_b={ratio:g}")
    dry = table[table["area_ratio"] == 0]
    ax.plot(dry["area"], dry["theory_dry"], "k--", lw=0.8, label="dry theory")
    ax.set_xlabel("lens area A_b")
    ax.set_ylabel("critical driving velocity V_d^max")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(out, "fig8", fig, table)


FIGURES: dict[str, Callable[..., list[Path]]] = {
    "fig2": fig2, "fig3": fig3, "fig4": fig4, "fig5": fig5, "fig6": fig6, "fig7": fig7,
    "fig8": fig8,
}


def reproduce(names: Sequence[str], out: str | Path = "runs/paper", quick: bool = False,
              workers: int | None = None) -> list[Path]:
    """Reproduce the named figures (``all`` for every one); returns the files written."""
    out = Path(out)
    if "all" in names:
        names = list(FIGURES)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}; allowed: {sorted(FIGURES)} or all")
    written: list[Path] = []
    for n in names:
        written += FIGURES[n](out, quick=quick, workers=workers)
    return written


__all__ = ["FIGURES", "STANDARD_WET", "reproduce"]
