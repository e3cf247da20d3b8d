#!/usr/bin/env python3
"""Wet -> dry (issue 14): how the travelling wet lens approaches the dry one as its borders vanish.

Case: A_b 0.205, theta 0.18, V_d 2, A_PB/A_b in RATIOS, with ``numerics.border_mesh = "radius"``
(every segment limit on and at a border smaller than the standard one scaled by
s = r / r_standard). For each area ratio, meshes f in FACTORS (every segment limit of the
``fast`` preset times f, so the border's segments are f * s times fast's); dt = min(f dt_fast,
c * BORDER_MESH_DT_COEFF * (f s segment_min)^2): fast's dt scaled with f, capped by the radius
mesh's limit (which scales as f^2, as the ``fine`` preset does). Each run starts cold and runs
to ``--t-max`` with the stop rule off; its value is the Aitken limit of the last three window
means (``bench/wet_reference.py``'s ``steady_values``), extrapolated over the meshes by
``wet_reference.richardson`` (observed order, error estimate). A_PB/A_b 0.01 is the standard
case: its values are ``evolver_wrap/data/wet_reference.json`` unless it is run here too.

Then, for each of h, P_d and phi, fits of the converged values against the border radius r
(weighted by their errors) of v - dry: b r^p and b r + c r^2 (limit = the dry theory by
construction), a + b r^p, a + b r, a + b r + c r^2 (+ d r^3), a + b r + c r log r (limit a, with
its standard error); each fit's reduced chi^2 (chosen by it); and the local exponents
d log|v - dry| / d log r between neighbouring radii. Dry: ``evolver_wrap.theory.steady_lens(0.205,
2)`` (``evolver-wrap theory --area 0.205 --velocity 2``). Also the wall films' tilt at their
wall-border apex (0 = the dry model's 90 degree contact), per run.

Every finished run is kept in ``--runs`` (a run directory with summary.json whose scene matches
is reused, so a stopped bench loses at most the run in progress). ONE Evolver at a time.

    nice -n 5 python bench/wet_to_dry.py --ratios 0.001        # one area ratio, 3 meshes
    nice -n 5 python bench/wet_to_dry.py                       # all (long: see docs/wet_to_dry.md)
    python bench/wet_to_dry.py --reuse                         # tables/fits from the runs there

Writes bench/results/wet_to_dry.csv (converged values per area ratio), wet_to_dry_meshes.csv
(every run), wet_to_dry.md (tables and fits), wet_to_dry.png (log-log) and
evolver_wrap/data/wet_to_dry.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import curve_fit
from wet_reference import QUANTITIES, SCALED, git_commit, richardson, steady_values

from evolver_wrap.files import atomic_write_text
from evolver_wrap.geometry import border_radius
from evolver_wrap.reference import REFERENCE_PATH, WET_STANDARD
from evolver_wrap.run import Run, run
from evolver_wrap.scene import BORDER_MESH_DT_COEFF, BORDER_RADIUS_STANDARD, DEFAULT_SCENE, PRESETS
from evolver_wrap.theory import steady_lens

RATIOS = (0.01, 0.005, 0.002, 0.001, 0.0005, 0.0002)
REFINE = math.sqrt(2.0)  #: refinement ratio between successive meshes
FACTORS = (2.0, REFINE, 1.0)
ALL_FACTORS = (*FACTORS, REFINE / 2)  #: looked for in --runs when tabulating (= --factors 0.7071)
T_MAX = 2.4
DT_MARGIN = 0.95  #: dt at this fraction of the radius mesh's limit
AREA, VELOCITY = WET_STANDARD["lens.area"], WET_STANDARD["drive.velocity"]
DATA_PATH = REFERENCE_PATH.with_name("wet_to_dry.json")
RESULTS = Path(__file__).resolve().parent / "results"
LABELS = {"height": "h", "drive_pressure": "P_d", "phi": "phi"}


def scale(area_ratio: float) -> float:
    """The radius mesh's factor s = r / r_standard (<= 1) on and at the borders."""
    return min(1.0, border_radius(area_ratio, AREA) / BORDER_RADIUS_STANDARD)


def overrides(area_ratio: float, factor: float, t_max: float) -> dict[str, Any]:
    fast = PRESETS["fast"]
    ov: dict[str, Any] = {f"numerics.{k}": fast[k] * factor for k in SCALED if k != "dt"}
    s = scale(area_ratio)
    dt = factor * fast["dt"]
    if s < 1:
        dt = min(dt, DT_MARGIN * BORDER_MESH_DT_COEFF * (factor * s * fast["segment_min"])**2)
    ov.update(WET_STANDARD)
    ov.update({"plateau_borders.area_ratio": area_ratio, "numerics.border_mesh": "radius",
               "numerics.dt": dt, "numerics.t_max": t_max, "numerics.steady_tol": 1e-12,
               "numerics.report_interval": max(1e-3, dt), "numerics.timeout_s": 6 * 3600.0})
    return ov


def run_dir(runs: Path, area_ratio: float, factor: float) -> Path:
    return runs / f"a{area_ratio:g}_f{factor:.4g}"


def run_point(area_ratio: float, factor: float, runs: Path, t_max: float,
              reuse_only: bool) -> dict[str, Any] | None:
    """One mesh of one area ratio: run it unless a finished run of the same scene is there."""
    out = run_dir(runs, area_ratio, factor)
    scene = DEFAULT_SCENE.with_overrides(overrides(area_ratio, factor, t_max))
    done = (out / "summary.json").exists() and Run(out).scene.hash() == scene.hash() \
        and Run(out).summary.get("status") == "t_max"
    if not done:
        if reuse_only:
            return None
        if out.exists():
            shutil.rmtree(out)
        run(scene, out, progress=False)
    r = Run(out)
    row = {"area_ratio": area_ratio, "r": border_radius(area_ratio, AREA), "factor": factor,
           "segment_min": scene.numerics.segment_min,
           "border_segment_min": scene.numerics.segment_min * scale(area_ratio),
           "dt": scene.numerics.dt, "status": r.summary["status"], "t_end": r.summary["t_end"],
           "cpu_s": r.summary["cpu_s"], "lens_area_drift": r.summary["lens_area_drift"],
           "border_area_drift": r.summary.get("border_area_drift"), "source": str(out)}
    row.update(steady_values(r))
    row.update({f"tilt_{k}_deg": v for k, v in wall_tilt(r).items()})
    return row


WALL_FILMS = {"spanning": -1, "upstream": 0, "downstream": -1}  #: film -> index of its wall end


def wall_tilt(r: Run) -> dict[str, float]:
    """Angle (degrees) between each wall film's end tangent at its wall-border apex and the
    wall normal, in the final state: 0 is the dry model's 90 degree contact. The tangent is
    that of the parabola through the film's last three points (second order)."""
    out = {}
    for name, end in WALL_FILMS.items():
        p = np.asarray(r.film(name), float)
        p = p[::-1] if end == 0 else p
        a, b, c = p[-3], p[-2], p[-1]
        # quadratic through a, b, c in a chord-length parameter: tangent at c
        s1, s2 = np.linalg.norm(b - a), np.linalg.norm(c - b)
        t = (c - b) / s2 * (1 + s2 / (s1 + s2)) - (b - a) / s1 * (s2 / (s1 + s2))
        out[name] = math.degrees(math.atan2(t[0], abs(t[1])))
    return out


def standard_meshes() -> list[dict[str, Any]]:
    """A_PB/A_b 0.01 from the stored wet reference (meshes f = 2, 1, 0.5; radius mesh = fixed
    there, s = 1)."""
    data = json.loads(REFERENCE_PATH.read_text())
    rows = []
    for m in data["meshes"]:
        row = {k: m[k] for k in ("factor", "segment_min", "dt", "status", "t_end", "cpu_s",
                                 "lens_area_drift", "border_area_drift")}
        row.update({"area_ratio": 0.01, "r": border_radius(0.01, AREA),
                    "border_segment_min": m["segment_min"], "source": "wet_reference.json"})
        row.update({k: m[k] for k in m if k.startswith(QUANTITIES)})
        rows.append(row)
    return rows


#: observed orders outside this range mean the three meshes are not in the asymptotic range
ASYMPTOTIC = (1.0, 4.0)


def converge(meshes: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Richardson over the three finest meshes of one area ratio (None if fewer are done).

    Where the observed order is undefined (the changes differ in sign) or outside
    ASYMPTOTIC, nothing is extrapolated: the value is the finest mesh's, its error the largest
    mesh-to-mesh change of the three (+ the transient); ``asymptotic`` says which rule held.
    With a fourth mesh, the orders of the coarser three are kept too (``order_coarser``)."""
    if len(meshes) < 3:
        return None
    alls = sorted(meshes, key=lambda x: -x["factor"])
    m = alls[-3:]
    ratio = m[0]["factor"] / m[1]["factor"]
    out: dict[str, Any] = {"area_ratio": m[0]["area_ratio"], "r": m[0]["r"],
                           "factors": [x["factor"] for x in m],
                           "cpu_s": sum(x["cpu_s"] for x in meshes)}
    for q in QUANTITIES:
        rich = richardson(m[0][q], m[1][q], m[2][q], m[2][f"{q}_transient"], ratio=ratio)
        p = rich["observed_order"]
        rich["asymptotic"] = p is not None and ASYMPTOTIC[0] <= p <= ASYMPTOTIC[1]
        if not rich["asymptotic"]:
            err = max(abs(m[2][q] - m[1][q]), abs(m[1][q] - m[0][q])) \
                + m[2][f"{q}_transient"]
            rich.update({"value": m[2][q], "error": err, "relative_error": err / abs(m[2][q]),
                         "order_used": None})
        if len(alls) >= 4:
            c = alls[-4:-1]
            rich["order_coarser"] = richardson(c[0][q], c[1][q], c[2][q], 0.0,
                                               ratio=c[0]["factor"] / c[1]["factor"]
                                               )["observed_order"]
        out[q] = rich
    for name in WALL_FILMS:  # finest mesh's wall tilt, and its change from the mesh before
        key = f"tilt_{name}_deg"
        if key in m[2]:
            out[key] = m[2][key]
            out[f"{key}_mesh_change"] = abs(m[2][key] - m[1][key])
    return out


# ------------------------------------------------------------------ fits against r
def _power(r: np.ndarray, b: float, p: float) -> np.ndarray:
    return b * r**p


def _offset_power(r: np.ndarray, a: float, b: float, p: float) -> np.ndarray:
    return a + b * r**p


def _linear(r: np.ndarray, a: float, b: float) -> np.ndarray:
    return a + b * r


def _quadratic(r: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    return a + b * r + c * r**2


def _linear_quadratic(r: np.ndarray, b: float, c: float) -> np.ndarray:
    return b * r + c * r**2


def _cubic(r: np.ndarray, a: float, b: float, c: float, d: float) -> np.ndarray:
    return a + b * r + c * r**2 + d * r**3


def _rlogr(r: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    return a + b * r + c * r * np.log(r)


#: name -> (model of value - dry, initial guess, index of the limit parameter or None = 0)
MODELS: dict[str, tuple[Callable[..., np.ndarray], list[float], int | None]] = {
    "b r^p": (_power, [1.0, 1.0], None),
    "a + b r^p": (_offset_power, [0.0, 1.0, 1.0], 0),
    "a + b r": (_linear, [0.0, 1.0], 0),
    "b r + c r^2": (_linear_quadratic, [1.0, 0.0], None),
    "a + b r + c r^2": (_quadratic, [0.0, 1.0, 0.0], 0),
    "a + b r + c r^2 + d r^3": (_cubic, [0.0, 1.0, 0.0, 0.0], 0),
    "a + b r + c r log r": (_rlogr, [0.0, 1.0, 0.0], 0),
}


def fit_law(r: np.ndarray, y: np.ndarray, err: np.ndarray) -> dict[str, dict[str, Any]]:
    """Each model fitted to y = value - dry (weighted by err): parameters, their standard
    errors (scaled by the fit's residuals when chi^2/dof > 1), the r -> 0 limit of y with its
    error, reduced chi^2."""
    out: dict[str, dict[str, Any]] = {}
    for name, (f, p0, ia) in MODELS.items():
        dof = len(r) - len(p0)
        if dof < 1:
            continue
        guess = list(p0)
        if name == "b r^p":
            ok = y > 0 if np.all(y > 0) else y < 0
            if ok.sum() >= 2:
                sl, ic = np.polyfit(np.log(r[ok]), np.log(np.abs(y[ok])), 1)
                guess = [math.copysign(math.exp(ic), y[ok][0]), sl]
        try:
            popt, pcov = curve_fit(f, r, y, p0=guess, sigma=err, absolute_sigma=True,
                                   maxfev=20000)
        except (RuntimeError, ValueError) as exc:
            out[name] = {"failed": str(exc)}
            continue
        chi2 = float(np.sum(((f(r, *popt) - y) / err)**2)) / dof
        perr = np.sqrt(np.diag(pcov)) * math.sqrt(max(1.0, chi2))
        out[name] = {"params": [float(x) for x in popt], "errors": [float(x) for x in perr],
                     "reduced_chi2": chi2,
                     "limit": 0.0 if ia is None else float(popt[ia]),
                     "limit_error": 0.0 if ia is None else float(perr[ia])}
    return out


def local_exponents(converged: list[dict[str, Any]], dry: dict[str, float]
                    ) -> dict[str, list[dict[str, float]]]:
    """d log|v - dry| / d log r between neighbouring radii, with the error propagated from
    the two values' errors: the law's exponent as r -> 0 is where these go."""
    out: dict[str, list[dict[str, float]]] = {}
    cs = sorted(converged, key=lambda c: -c["r"])
    for q in QUANTITIES:
        rows = []
        for a, b in zip(cs, cs[1:], strict=False):
            ya, yb = abs(a[q]["value"] - dry[q]), abs(b[q]["value"] - dry[q])
            lr = math.log(a["r"] / b["r"])
            rows.append({"r_pair": [a["r"], b["r"]], "exponent": math.log(ya / yb) / lr,
                         "error": math.hypot(a[q]["error"] / ya, b[q]["error"] / yb) / lr})
        out[q] = rows
    return out


def dry_theory() -> dict[str, float]:
    st = steady_lens(AREA, VELOCITY)
    return {"height": st.height, "drive_pressure": st.drive_pressure, "phi": st.phi}


# ------------------------------------------------------------------ output
def write_tables(converged: list[dict[str, Any]], meshes: list[dict[str, Any]],
                 fits: dict[str, Any], dry: dict[str, float], out_dir: Path,
                 exponents: dict[str, list[dict[str, float]]], small: dict[str, Any],
                 chosen: dict[str, str]) -> str:
    import pandas as pd
    rows = []
    for c in converged:
        row = {"area_ratio": c["area_ratio"], "r": c["r"], "cpu_s": c["cpu_s"]}
        for q in QUANTITIES:
            row[q] = c[q]["value"]
            row[f"{q}_error"] = c[q]["error"]
            row[f"{q}_order"] = c[q]["observed_order"]
            row[f"{q}_rel_dry"] = c[q]["value"] / dry[q] - 1
        rows.append(row)
    pd.DataFrame(rows).to_csv(out_dir / "wet_to_dry.csv", index=False)
    pd.DataFrame(meshes).to_csv(out_dir / "wet_to_dry_meshes.csv", index=False)
    lines = ["| A_PB/A_b | r | h | P_d | phi | observed order h / P_d / phi | CPU s (all meshes) |",
             "|---|---|---|---|---|---|---|"]
    for c in converged:
        cells = []
        for q in QUANTITIES:
            v, e = c[q]["value"], c[q]["error"]
            cells.append(f"{v:.5f} ± {e:.1e} ({100 * (v / dry[q] - 1):+.2f} %)")
        orders = " / ".join("-" if c[q]["observed_order"] is None
                            else f"{c[q]['observed_order']:.2f}" for q in QUANTITIES)
        lines.append(f"| {c['area_ratio']:g} | {c['r']:.4f} | " + " | ".join(cells)
                     + f" | {orders} | {c['cpu_s']:.0f} |")
    lines.append(f"| dry theory | 0 | {dry['height']:.5f} | {dry['drive_pressure']:.5f} | "
                 f"{dry['phi']:.5f} | | |")
    lines += ["", "Wall films' tilt from the wall normal at their wall-border apex (degrees, "
              "finest mesh; the dry model's is 0; ± the change from the mesh before):", "",
              "| A_PB/A_b | r | " + " | ".join(WALL_FILMS) + " |",
              "|---|---|" + "---|" * len(WALL_FILMS)]
    for c in converged:
        if f"tilt_{next(iter(WALL_FILMS))}_deg" in c:
            lines.append(f"| {c['area_ratio']:g} | {c['r']:.4f} | " + " | ".join(
                f"{c[f'tilt_{n}_deg']:+.3f} ± {c[f'tilt_{n}_deg_mesh_change']:.3f}"
                for n in WALL_FILMS) + " |")
    lines += ["", "Per mesh (value = Aitken limit of the last three window means):", "",
              "| A_PB/A_b | f | border segment_min | dt | h | P_d | phi | CPU s |",
              "|---|---|---|---|---|---|---|---|"]
    for m in meshes:
        lines.append(f"| {m['area_ratio']:g} | {m['factor']:.3g} | {m['border_segment_min']:.2e} "
                     f"| {m['dt']:.2e} | {m['height']:.6f} | {m['drive_pressure']:.6f} | "
                     f"{m['phi']:.6f} | {m['cpu_s']:.1f} |")
    if exponents:
        cs = sorted(converged, key=lambda c: -c["r"])
        lines += ["", "Local exponents d log|v - dry| / d log r between neighbouring radii:", "",
                  "| r pair | " + " | ".join(LABELS[q] for q in QUANTITIES) + " |",
                  "|---|" + "---|" * len(QUANTITIES)]
        for k in range(len(cs) - 1):
            lines.append(f"| {cs[k]['r']:.4f} - {cs[k + 1]['r']:.4f} | " + " | ".join(
                f"{exponents[q][k]['exponent']:.3f} ± {exponents[q][k]['error']:.3f}"
                for q in QUANTITIES) + " |")
    for title, table in (("all radii", fits), ("the smallest four radii", small)):
        if not table:
            continue
        lines += ["", f"Fits of value - dry against r, {title} (weighted; limit = the fit's "
                  "value at r = 0 relative to the dry value; * = chosen: the fewest parameters "
                  "with reduced chi^2 <= 1):", "",
                  "| quantity | model | parameters | reduced chi^2 | limit - dry (rel.) |",
                  "|---|---|---|---|---|"]
        for q in QUANTITIES:
            for name, f in table[q].items():
                if "failed" in f:
                    lines.append(f"| {LABELS[q]} | {name} | failed | | |")
                    continue
                ps = ", ".join(f"{v:.4g} ± {e:.2g}" for v, e in zip(f["params"], f["errors"],
                                                                       strict=True))
                lim = f"{100 * f['limit'] / dry[q]:+.3f} ± {100 * f['limit_error'] / dry[q]:.3f} %"
                mark = " *" if table is fits and chosen.get(q) == name else ""
                lines.append(f"| {LABELS[q]} | {name}{mark} | {ps} | {f['reduced_chi2']:.3g} "
                             f"| {lim} |")
    text = "\n".join(lines) + "\n"
    atomic_write_text(out_dir / "wet_to_dry.md", text)
    return text


def plot(converged: list[dict[str, Any]], fits: dict[str, Any], dry: dict[str, float],
         path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    r = np.array([c["r"] for c in converged])
    rr = np.geomspace(r.min() / 3, r.max() * 1.2, 100)
    for q, color in zip(QUANTITIES, ("C0", "C1", "C2"), strict=True):
        y = np.array([abs(c[q]["value"] / dry[q] - 1) for c in converged])
        e = np.array([c[q]["error"] / dry[q] for c in converged])
        ax.errorbar(r, y, yerr=e, fmt="o", color=color, label=f"|{LABELS[q]} / dry - 1|")
        f = fits.get(q, {}).get("b r^p")
        if f and "params" in f:
            b, p = f["params"]
            ax.plot(rr, abs(b) * rr**p / dry[q], "-", color=color, lw=0.8,
                    label=f"{LABELS[q]}: b r^{p:.2f}")
        f = fits.get(q, {}).get("b r + c r^2")
        if f and "params" in f:
            ax.plot(rr, np.abs(_linear_quadratic(rr, *f["params"])) / dry[q], ":", color=color,
                    lw=1.0, label=f"{LABELS[q]}: b r + c r^2")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("border radius r")
    ax.set_ylabel("relative distance from the dry theory")
    ax.set_title(f"wet -> dry, A_b {AREA}, V_d {VELOCITY}, theta 0.18 (mesh-converged)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ratios", type=float, nargs="+", default=list(RATIOS))
    ap.add_argument("--runs", type=Path, default=Path("runs/bench_wet_to_dry"))
    ap.add_argument("--t-max", type=float, default=T_MAX)
    ap.add_argument("--factors", type=float, nargs="+", default=list(FACTORS),
                    help="mesh factors to run (a fourth, 0.7071067811865476 = sqrt 2 / 2, "
                    "refines the sequence)")
    ap.add_argument("--reuse", action="store_true", help="only the runs already in --runs")
    ap.add_argument("--run-standard", action="store_true",
                    help="run A_PB/A_b 0.01 too (default: wet_reference.json's meshes)")
    ap.add_argument("--out", type=Path, default=DATA_PATH)
    args = ap.parse_args(argv)
    args.runs.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()[0]
    for a in args.ratios:
        if a == 0.01 and not args.run_standard:
            continue
        for f in args.factors:
            row = run_point(a, f, args.runs, args.t_max, args.reuse)
            if row is not None:
                print(f"A_PB/A_b {a:g} f {f:.3g}: " + ", ".join(
                    f"{q} {row[q]:.7f}" for q in QUANTITIES) + f", cpu {row['cpu_s']:.1f} s",
                    flush=True)
    # the tables hold every finished run there is, of every area ratio
    factors = sorted(set(ALL_FACTORS) | set(args.factors), reverse=True)
    by_ratio: dict[float, list[dict[str, Any]]] = {}
    for a in RATIOS:
        rows = [x for f in factors if (x := run_point(a, f, args.runs, args.t_max, True))]
        if rows:
            by_ratio[a] = rows
    # A_PB/A_b 0.01: the values are the stored reference's (t = 3, f down to 0.5): its borders
    # relax with a slower mode that the Aitken limit at t = 2.4 misses by up to 3e-4 (phi); runs
    # of it here (--run-standard) give the wall tilts and are listed beside it
    standard_runs = by_ratio.pop(0.01, [])
    by_ratio[0.01] = standard_meshes()
    dry = dry_theory()
    converged = [c for a in sorted(by_ratio, reverse=True) if (c := converge(by_ratio[a]))]
    if (tilts := converge(standard_runs)) is not None:
        converged[0].update({k: v for k, v in tilts.items() if k.startswith("tilt_")})
    meshes = [m for a in sorted(by_ratio, reverse=True) for m in by_ratio[a]] + standard_runs
    fits: dict[str, Any] = {}
    if len(converged) >= 3:
        r = np.array([c["r"] for c in converged])
        for q in QUANTITIES:
            y = np.array([c[q]["value"] - dry[q] for c in converged])
            e = np.array([c[q]["error"] for c in converged])
            fits[q] = fit_law(r, y, e)
    # the law: of the fits with a free limit, the one with the smallest reduced chi^2
    # (parsimony: the fewest parameters with reduced chi^2 <= 1, then the smallest chi^2)
    chosen = {q: min((n for n, f in fits[q].items() if "params" in f and MODELS[n][2] is not None),
                     key=lambda n: (fits[q][n]["reduced_chi2"] > 1, len(MODELS[n][1]),
                                    fits[q][n]["reduced_chi2"])) for q in fits}
    # the limit: the chosen fit's, its error the larger of its standard error and the spread
    # of the limits of every free-limit fit with reduced chi^2 <= 1 (the model's uncertainty)
    limits: dict[str, Any] = {}
    for q, n in chosen.items():
        ok = [f["limit"] for m, f in fits[q].items() if "params" in f
              and MODELS[m][2] is not None and f["reduced_chi2"] <= 1]
        a = fits[q][n]["limit"]
        err = max([fits[q][n]["limit_error"]] + [abs(x - a) for x in ok])
        limits[q] = {"model": n, "value": dry[q] + a, "error": err,
                     "relative_to_dry": a / dry[q], "relative_error": err / dry[q],
                     "models_with_chi2_le_1": len(ok)}
    # the same fits on the smallest four radii only (how much the larger borders steer them)
    small: dict[str, Any] = {}
    cs = sorted(converged, key=lambda c: c["r"])[:4]
    if len(cs) == 4:
        r4 = np.array([c["r"] for c in cs])
        for q in QUANTITIES:
            small[q] = fit_law(r4, np.array([c[q]["value"] - dry[q] for c in cs]),
                               np.array([c[q]["error"] for c in cs]))
    exponents = local_exponents(converged, dry) if len(converged) >= 2 else {}
    text = write_tables(converged, meshes, fits, dry, RESULTS, exponents, small, chosen)
    text += "\nr -> 0 limit (chosen fit; error: the larger of its standard error and the spread " \
        "of every free-limit fit with reduced chi^2 <= 1):\n\n" + "".join(
            f"- {LABELS[q]}: {v['value']:.6f} ± {v['error']:.6f} (dry {dry[q]:.6f}: "
            f"{100 * v['relative_to_dry']:+.3f} ± {100 * v['relative_error']:.3f} %, "
            f"{v['model']})\n"
            for q, v in limits.items())
    atomic_write_text(RESULTS / "wet_to_dry.md", text)
    if converged:
        plot(converged, fits, dry, RESULTS / "wet_to_dry.png")
    data = {
        "case": f"wet lens A_b {AREA}, theta 0.18, V_d {VELOCITY}: A_PB/A_b -> 0",
        "scene_overrides": {k: v for k, v in WET_STANDARD.items()
                            if k != "plateau_borders.area_ratio"}
        | {"numerics.border_mesh": "radius"},
        "method": ("fast preset, every segment limit times f (f = 2, sqrt 2, 1; the radius "
                   "mesh scales them by r / r_standard at the borders), dt = min(f dt_fast, "
                   f"{DT_MARGIN} * 64 (f s segment_min)^2); cold start, t_max {args.t_max}, stop "
                   "rule off; each mesh's value the Aitken limit of its last three window "
                   "means (0.2); Richardson over the meshes with the observed order (clamped "
                   "to [1, 3]); A_PB/A_b 0.01 from wet_reference.json (f = 2, 1, 0.5)"),
        "commit": git_commit(),
        "command": "python bench/wet_to_dry.py",
        "load_average_start": load0,
        "dry_theory": dry,
        "converged": converged,
        "meshes": meshes,
        "fits": fits,
        "chosen_fit": chosen,
        "fits_smallest_four": small,
        "limit": limits,
        "local_exponents": exponents,
    }
    atomic_write_text(args.out, json.dumps(data, indent=2, allow_nan=False) + "\n")
    print(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
