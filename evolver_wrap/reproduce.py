"""The paper's figures, each from one call: runs (cached), a CSV of what is drawn, a PNG.

``reproduce(["fig3"], out)`` writes ``out/fig3/fig3.png`` and ``out/fig3/fig3.csv``; the runs
live under ``out/runs/`` and are shared between figures (same scene = same run). ``quick``
uses coarse numerics and short runs: a smoke check, not the paper's accuracy.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from .boundaries import VK  # noqa: E402
from .dump import film_polylines  # noqa: E402
from .files import write_table  # noqa: E402
from .run import Run  # noqa: E402
from .scene import DEFAULT_SCENE, Scene  # noqa: E402
from .sweep import Point, local_pool, run_points  # noqa: E402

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


def _case_points(cases: dict[str, dict[str, Any]], out: Path, quick: bool,
                 t_max: float | None) -> dict[str, Point]:
    runs_dir = out / ("runs-quick" if quick else "runs")
    scenes = {name: _scene(o, quick, t_max) for name, o in cases.items()}
    return {name: Point(sc, runs_dir / run_name(sc)) for name, sc in scenes.items()}


def _run_cases(cases: dict[str, dict[str, Any]], out: Path, quick: bool, workers: int | None,
               t_max: float | None) -> dict[str, Run]:
    points = _case_points(cases, out, quick, t_max)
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
    runs = _run_cases(_fig3_cases(), out, quick, workers, SERIES_T_MAX)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    rows = []
    for ax, which, tag in zip(axes, ("initial", "final"), "ab", strict=True):
        for name, color in (("dry", "k"), ("wet", "C0")):
            r = runs[name]
            dumps = r.dumps()
            t, p = dumps[0] if which == "initial" else dumps[-1]
            d = r.geometry(t)
            v = d.vertices
            x_ref = float(v.loc[v["vkind"] == VK.junction, "x"].mean())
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


def _fig3_cases() -> dict[str, dict[str, Any]]:
    return {"dry": {}, "wet": WET}


def _fig4_cases() -> dict[str, dict[str, Any]]:
    cases: dict[str, dict[str, Any]] = {"dry": {}}
    for ratio in (0.005, 0.01, 0.02):
        cases[f"A_PB/A_b = {ratio:g}"] = {"plateau_borders.area_ratio": ratio,
                                         "plateau_borders.contact_angle": 0.18}
    return cases


def _fig5_cases() -> dict[str, dict[str, Any]]:
    return {f"theta = {th:g}": {"plateau_borders.area_ratio": 0.01,
                                "plateau_borders.contact_angle": th}
            for th in (0.11, 0.18, 0.27, 0.35, 0.43)}


def _fig6_cases() -> dict[str, dict[str, Any]]:
    return {f"A_b = {a:g}": {"lens.area": a, "plateau_borders.area_ratio": 0.02,
                             "plateau_borders.contact_angle": 0.18}
            for a in (0.074, 0.131, 0.205, 0.295)}


def fig4(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Height and rotation angle against time for A_PB/A_b 0.005, 0.01, 0.02 and dry."""
    runs = _run_cases(_fig4_cases(), out, quick, workers, SERIES_T_MAX)
    return _series(out, "fig4", runs, "A_b = 0.205, theta = 0.18, V_d = 2")


def fig5(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Effect of the contact angle (0.11-0.43), A_PB/A_b 0.01, V_d 2."""
    runs = _run_cases(_fig5_cases(), out, quick, workers, SERIES_T_MAX)
    return _series(out, "fig5", runs, "A_b = 0.205, A_PB/A_b = 0.01, V_d = 2")


def fig6(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Effect of lens size, A_PB/A_b 0.02, theta 0.18, V_d 2; height relative to size."""
    runs = _run_cases(_fig6_cases(), out, quick, workers, SERIES_T_MAX)
    return _series(out, "fig6", runs, "A_PB/A_b = 0.02, theta = 0.18, V_d = 2",
                   height_of=lambda r, ts: ts["height"] / math.sqrt(r.scene.lens.area),
                   height_label="relative height h / sqrt(A_b)")


def fig2(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Dry steady states against the dry-limit theory (see :mod:`evolver_wrap.validate`)."""
    from .validate import validate

    d = out / "fig2"
    validate(out=d, quick=quick, workers=workers, n_velocities=_fig2_n(quick))
    return [d / "fig2.png", d / "validation.csv"]


def _fig2_n(quick: bool) -> int:
    return 4 if quick else 8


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
#: Fig. 8's liquid fractions (0: dry).
RATIOS = (0.0, 0.005, 0.01, 0.02)
#: Fold searches: the relative bracket width reached (dry: the theory is checked to
#: +-0.5 %; wet: an uncertainty of +-1 %).
FOLD_TOL = {"dry": 0.01, "wet": 0.02}
#: Fig. 7's steep end: steady points at these fractions of each size's fold (A_PB/A_b 0.01),
#: and the fold's own height (the star). (0.95 too cost 17-24 CPU s per size, relaxing near
#: the fold: a tenth of the ten minutes `reproduce all` has.)
FIG7_BRANCH = (0.9,)


def _fig7_sweep(out: Path, quick: bool) -> tuple[Scene, dict[str, list[float]], Path]:
    areas = AREAS[1:3] if quick else AREAS
    # 0.5 and 2.0 (below 0.8 of every size's fold): the fold searches' steady runs add 1.0
    # and 1.5 (their first two) and the steep end (their branch points at FIG7_BRANCH of
    # the fold, and the fold itself)
    velocities = [1.0, 2.0] if quick else [0.5, 2.0]
    extra = {**QUICK, "numerics.t_max": 1.0} if quick else {"numerics.t_max": 6.0}
    base = DEFAULT_SCENE.with_overrides({**WET, **extra})
    return (base, {"lens.area": list(areas), "drive.velocity": velocities},
            out / "fig7" / ("sweep-quick" if quick else "sweep"))


def _fig8_searches(out: Path, quick: bool) -> list[dict[str, Any]]:
    """Fig. 8's fold searches (keyword arguments of critical_velocity_search, plus
    ``ratio`` and ``area``); the A_PB/A_b 0.01 ones also give Fig. 7 its steep part."""
    areas = AREAS[2:3] if quick else AREAS
    ratios = (0.0, 0.01) if quick else RATIOS
    extra = {"numerics.t_max": 3.0} if quick else {"numerics.t_max": 6.0}
    runs = out / "fig8" / ("runs-quick" if quick else "runs")
    searches = []
    for ratio in ratios:
        for area in areas:
            o = {**extra, "lens.area": area}
            if ratio > 0:
                o.update({"plateau_borders.area_ratio": ratio,
                          "plateau_borders.contact_angle": 0.18})
            tol = 0.1 if quick else FOLD_TOL["wet" if ratio > 0 else "dry"]
            searches.append({"scene": DEFAULT_SCENE.with_overrides(o), "tol": tol,
                             "out": runs / f"ratio{ratio:g}_A{area:g}", "method": "fold",
                             "ratio": ratio, "area": area,
                             "branch": FIG7_BRANCH if ratio == 0.01 and not quick else ()})
    return searches


def _search(spec: dict[str, Any], progress: bool | None = False) -> Any:
    from .critical import critical_velocity_search

    kw = {k: v for k, v in spec.items() if k not in ("ratio", "area")}
    return critical_velocity_search(**kw, workers=1, progress=progress)


def _steady_point(run_dir: str | Path) -> dict[str, Any]:
    """Height and phi a steady run heads for (the tail's limit where it has one, else the
    stop rule's window means): the same treatment for every point of Fig. 7."""
    from .relaxation import relaxation

    r = Run(Path(run_dir))
    ts, sm = r.timeseries, r.summary
    row = {"velocity": sm.get("velocity"), "status": sm.get("status"),
           "height_window": sm.get("height"), "phi_window": sm.get("phi"),
           "run_dir": str(run_dir)}
    for col in ("height", "phi"):
        rel = relaxation(ts, col)
        row[col] = rel.limit if rel.trend == "converging" else sm.get(col)
    return row


def fig7(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Steady height and rotation angle against V_d for four lens sizes (A_PB/A_b 0.01,
    theta 0.18): a grid of V_d, and near the limit the steady runs of Fig. 8's fold search
    for each size (continuation steps shrink where h changes fastest); the fold is marked."""
    from .sweep import sweep

    base, grid, sweep_dir = _fig7_sweep(out, quick)
    table = sweep(base, grid, sweep_dir, workers=workers)
    rows = []
    for _, r in table.iterrows():
        if r["status"] == "steady":
            rows.append({"area": r["lens.area"], "source": "grid", **_steady_point(r["run_dir"])})
        else:
            rows.append({"area": r["lens.area"], "source": "grid",
                         "velocity": r["drive.velocity"], "status": r["status"],
                         "run_dir": r["run_dir"]})
    folds = {}
    ends = []
    for spec in _fig8_searches(out, quick):
        if spec["ratio"] != 0.01 or spec["area"] not in grid["lens.area"]:
            continue
        res = _search(spec)
        folds[spec["area"]] = (res.velocity, res.uncertainty)
        near = [t for t in res.trials if t.passage_height is not None and res.velocity
                and t.velocity <= 1.1 * res.velocity]
        if near:  # the branch's end: h where the runs just past the fold pass slowest
            ends.append({"area": spec["area"], "source": "fold", "velocity": res.velocity,
                         "velocity_uncertainty": res.uncertainty, "status": "fold",
                         "height": min(near, key=lambda t: t.velocity).passage_height})
        for t in res.trials:
            if t.verdict == "lo":
                rows.append({"area": spec["area"], "source": "fold search",
                             **_steady_point(t.run_dir)})
    pts = pd.DataFrame(rows).drop_duplicates(subset=["area", "velocity", "source"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, (area, g) in enumerate(pts.groupby("area")):
        ok = g[g["status"] == "steady"].sort_values("velocity")
        for ax, col in zip(axes, ("height", "phi"), strict=True):
            ax.plot(ok["velocity"], ok[col], "-", color=f"C{i}", lw=1, label=f"A_b={area:g}")
            grid_pts = ok[ok["source"] == "grid"]
            ax.plot(grid_pts["velocity"], grid_pts[col], "o", color=f"C{i}", ms=4)
            near = ok[ok["source"] != "grid"]
            ax.plot(near["velocity"], near[col], "s", color=f"C{i}", ms=3, mfc="none")
            if area in folds and folds[area][0] is not None:
                vc, u = folds[area]
                ax.axvspan(vc - (u or 0), vc + (u or 0), color=f"C{i}", alpha=0.25, lw=0)
            end = [e for e in ends if e["area"] == area]
            if col == "height" and end and not ok.empty:
                last = ok.iloc[-1]
                ax.plot([last["velocity"], end[0]["velocity"]], [last["height"],
                        end[0]["height"]], ":", color=f"C{i}", lw=1)
                ax.plot(end[0]["velocity"], end[0]["height"], "*", color=f"C{i}", ms=8)
    _label_panels(axes, "driving velocity V_d",
                  ("steady lens height h", "steady rotation angle phi (rad)"))
    axes[0].legend(fontsize=8)
    fig.suptitle("Steady states, A_PB/A_b = 0.01, theta = 0.18\n(o grid; squares: the fold "
                 "search's runs; band: the fold, Fig. 8; star: h where runs past it pass "
                 "slowest)", fontsize=10)
    fig.tight_layout()
    with_end = {e["area"] for e in ends}
    fold_rows = pd.DataFrame(ends + [{"area": a, "source": "fold", "velocity": v,
                                      "velocity_uncertainty": u, "status": "fold"}
                                     for a, (v, u) in folds.items() if a not in with_end])
    return _save(out, "fig7", fig, pd.concat([pts, fold_rows], ignore_index=True))


def fig8(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    """Critical driving velocity (the fold of the steady branch, found by continuation)
    against lens size, dry and A_PB/A_b 0.005, 0.01, 0.02."""
    specs = _fig8_searches(out, quick)
    if workers and workers > 1 and not quick:
        _pool([Job("fig8", "search", search=sp, cost=SEARCH_COST) for sp in specs], workers)
    rows = []
    for spec in specs:
        res = _search(spec)
        rows.append({"area_ratio": spec["ratio"], "area": spec["area"],
                     "critical_velocity": res.velocity, "uncertainty": res.uncertainty,
                     "rel_uncertainty": (res.uncertainty / res.velocity
                                         if res.velocity and res.uncertainty is not None
                                         else None),
                     "v_lo": res.v_lo, "v_hi": res.v_hi, "converged": res.converged,
                     "method": res.method, "runs": len(res.trials),
                     "theory_dry": (res.theory_velocity if spec["ratio"] == 0 else
                                    _theory_vc(spec["area"]))})
    table = pd.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for i, (ratio, g) in enumerate(table.groupby("area_ratio")):
        ax.errorbar(g["area"], g["critical_velocity"], yerr=g["uncertainty"].fillna(0),
                    fmt="o-", color=f"C{i}", capsize=3,
                    label="dry" if ratio == 0 else f"A_PB/A_b={ratio:g}")
    dry = table[table["area_ratio"] == 0]
    ax.plot(dry["area"], dry["theory_dry"], "k--", lw=0.8, label="dry theory")
    ax.set_xlabel("lens area A_b")
    ax.set_ylabel("critical driving velocity V_d^max")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(out, "fig8", fig, table)


def _theory_vc(area: float) -> float | None:
    from . import theory

    try:
        return theory.critical_velocity(area).velocity
    except (ValueError, RuntimeError):
        return None


FIGURES: dict[str, Callable[..., list[Path]]] = {
    "fig2": fig2, "fig3": fig3, "fig4": fig4, "fig5": fig5, "fig6": fig6, "fig7": fig7,
    "fig8": fig8,
}


# ------------------------------------------------------------------ one pool for all figures
#: Rough CPU weights of the progress bar (a run; a fold search: about eight runs near a fold).
RUN_COST, SEARCH_COST = 1.0, 8.0


@dataclass(frozen=True)
class Job:
    """One unit of the pool: a run (``point``) or a fold search (``search``: its spec)."""

    figure: str
    kind: str
    point: Point | None = None
    search: dict[str, Any] | None = None
    cost: float = RUN_COST

    @property
    def key(self) -> str:
        return str(self.point.out if self.point is not None else self.search["out"])


def plan(names: Sequence[str], out: Path, quick: bool = False) -> list[Job]:
    """Every run and search the named figures need, each once (shared ones under the first
    figure that needs them), longest first."""
    from .sweep import grid_points
    from .validate import validation_points

    jobs: dict[str, Job] = {}

    def add(job: Job) -> None:
        jobs.setdefault(job.key, job)

    cases = {"fig3": _fig3_cases, "fig4": _fig4_cases, "fig5": _fig5_cases,
             "fig6": _fig6_cases}
    for n in names:
        if n == "fig2":
            for p in validation_points((0.205,), out / "fig2", _fig2_n(quick), 0.9,
                                       quick=quick)[0]:
                add(Job(n, "run", point=p))
        elif n in cases:
            for p in _case_points(cases[n](), out, quick, SERIES_T_MAX).values():
                add(Job(n, "run", point=p))
        elif n == "fig7":
            base, grid, sweep_dir = _fig7_sweep(out, quick)
            for _, p in grid_points(base, grid, sweep_dir):
                add(Job(n, "run", point=p))
            for sp in _fig8_searches(out, quick):
                if sp["ratio"] == 0.01 and sp["area"] in grid["lens.area"]:
                    add(Job(n, "search", search=sp, cost=SEARCH_COST))
        elif n == "fig8":
            for sp in _fig8_searches(out, quick):
                add(Job(n, "search", search=sp, cost=SEARCH_COST))
    return sorted(jobs.values(), key=lambda j: -j.cost)


def run_job(job: Job) -> dict[str, Any]:
    """Run one job (in a pool worker); returns its status and CPU seconds."""
    from .sweep import run_point

    t0 = time.monotonic()
    if job.point is not None:
        r = run_point(job.point)
        cpu = 0.0 if r.get("cached") else float(r.get("cpu_s") or 0.0)
        return {"status": r.get("status"), "cpu_s": cpu, "wall_s": time.monotonic() - t0}
    res = _search(job.search)
    cpu = 0.0
    for t in res.trials:
        if not t.cached:
            cpu += float(Run(Path(t.run_dir)).summary.get("cpu_s") or 0.0)
    return {"status": "converged" if res.converged else res.reason, "cpu_s": cpu,
            "wall_s": time.monotonic() - t0}


def _pool(jobs: Sequence[Job], workers: int | None, progress: bool | None = False
          ) -> dict[str, dict[str, Any]]:
    """Run the jobs over ``workers`` processes (default: the cores) with one progress bar
    weighted by their costs (so its time left counts searches as several runs); returns
    {job key: result, with ``done_s`` the wall time from the start when it finished}."""
    workers = max(1, workers or os.cpu_count() or 1)
    show = os.isatty(2) if progress is None else progress
    bar = None
    if show:
        from tqdm import tqdm

        bar = tqdm(total=sum(j.cost for j in jobs), desc="reproduce", unit="run",
                   dynamic_ncols=True, bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} "
                   "[{elapsed}<{remaining}]{postfix}")
    t0 = time.monotonic()
    done: dict[str, dict[str, Any]] = {}

    def finish(job: Job, r: dict[str, Any]) -> None:
        done[job.key] = {**r, "figure": job.figure, "kind": job.kind,
                         "done_s": time.monotonic() - t0}
        if bar is not None:
            bar.update(job.cost)
            bar.set_postfix_str(f"{len(done)}/{len(jobs)} jobs, last {job.figure}")

    try:
        if workers == 1:
            for j in jobs:
                finish(j, run_job(j))
        else:
            with local_pool(workers) as ex:
                futures = {ex.submit(run_job, j): j for j in jobs}
                for fut in as_completed(futures):
                    finish(futures[fut], fut.result())
    finally:
        if bar is not None:
            bar.close()
    return done


TIMING_FILE = "timing.csv"


def reproduce(names: Sequence[str], out: str | Path = "runs/paper", quick: bool = False,
              workers: int | None = None, progress: bool | None = None) -> list[Path]:
    """Reproduce the named figures (``all`` for every one); returns the files written.

    Every run and fold search of the named figures goes into one pool over ``workers``
    processes (:func:`plan`, one progress bar with the time left); each figure is then
    drawn from the cache. ``timing.csv`` in ``out``: per figure, its jobs, their CPU
    seconds, the wall time from the start until its last job was done (``ready_s``) and
    the time to draw it (``draw_s``).
    """
    out = Path(out)
    if "all" in names:
        names = list(FIGURES)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}; allowed: {sorted(FIGURES)} or all")
    names = list(dict.fromkeys(names))
    jobs = plan(names, out, quick)
    t0 = time.monotonic()
    done = _pool(jobs, workers, progress)
    pool_s = time.monotonic() - t0
    written: list[Path] = []
    rows = []
    for n in names:
        t1 = time.monotonic()
        written += FIGURES[n](out, quick=quick, workers=1)
        mine = [j for j in jobs if j.figure == n]
        needed = [done[j.key] for j in jobs if j.key in done and j.figure == n]
        rows.append({"figure": n, "jobs": len(mine),
                     "cpu_s": round(sum(r["cpu_s"] for r in needed), 1),
                     "ready_s": round(max((r["done_s"] for r in needed), default=0.0), 1),
                     "draw_s": round(time.monotonic() - t1, 1)})
    rows.append({"figure": "all", "jobs": len(jobs),
                 "cpu_s": round(sum(r["cpu_s"] for r in done.values()), 1),
                 "ready_s": round(pool_s, 1), "draw_s": round(time.monotonic() - t0 - pool_s, 1)})
    out.mkdir(parents=True, exist_ok=True)
    write_table(out / TIMING_FILE, pd.DataFrame(rows))
    written.append(out / TIMING_FILE)
    return written


__all__ = ["FIGURES", "STANDARD_WET", "plan", "reproduce"]
