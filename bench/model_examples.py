#!/usr/bin/env python3
"""The example models of docs/models.md against their exact answers.

Sweeps Surface Evolver's own catenoid (examples/models/catenoid.toml, ``model.parameters.ZMAX``,
rings of radius 1) and cube-to-sphere (examples/models/sphere.toml, ``model.parameters.volume``)
through :func:`evolver_wrap.sweep.sweep`, then prints, per point and refinement level, the
relative area error against the analytic catenoid / 4 pi r^2, the observed order
log2(e_k / e_(k+1)) and the Richardson extrapolation of the last two levels. Writes
``OUT/catenoid.csv`` and ``OUT/sphere.csv`` (one row per point and level).

    .venv/bin/python bench/model_examples.py --out runs/model_examples --workers 1
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from evolver_wrap import Model
from evolver_wrap.exact_surfaces import catenoid_area, catenoid_neck, sphere_area
from evolver_wrap.model_run import ModelRun
from evolver_wrap.sweep import sweep

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "models"


def levels(table: pd.DataFrame, key: str, exact) -> pd.DataFrame:
    """One row per point and refinement level: area, exact, relative error, order."""
    rows = []
    for _, point in table.iterrows():
        value = point[key]
        ts = ModelRun(point["run_dir"]).timeseries
        ref = exact(value)
        errs = list((ts["area"] - ref).abs() / ref)
        for k, (step, area) in enumerate(zip(ts["step"], ts["area"], strict=True)):
            order = math.log2(errs[k - 1] / errs[k]) if k else math.nan
            rows.append({key.rsplit(".", 1)[1]: value, "level": int(step),
                         "facets": int(ts["facets"].iloc[k]) if "facets" in ts else None,
                         "area": area, "exact": ref, "rel_error": errs[k], "order": order})
        a3, a4 = ts["area"].iloc[-2], ts["area"].iloc[-1]
        rows[-1]["richardson_rel_error"] = abs(a4 + (a4 - a3) / 3 - ref) / ref
        rows[-1]["cpu_s"] = point["cpu_s"]
    return pd.DataFrame(rows)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/model_examples")
    p.add_argument("--workers", type=int, default=1)
    args = p.parse_args()
    out = Path(args.out)
    pd.set_option("display.width", 160)
    pd.set_option("display.float_format", lambda x: f"{x:.6g}")

    cat = Model.from_toml(EXAMPLES / "catenoid.toml")
    grid = {"model.parameters.ZMAX": [0.2, 0.3, 0.4, 0.5, 0.6, 0.65]}
    table = sweep(cat, grid, out / "catenoid", workers=args.workers, progress=False)
    c = levels(table, "model.parameters.ZMAX", lambda z: catenoid_area(1.0, z))
    c["neck_error"] = None
    for i, point in table.iterrows():
        z = point["model.parameters.ZMAX"]
        c.loc[c.index[4 * i + 3], "neck_error"] = abs(point["neck"] - catenoid_neck(1.0, z))
    c.to_csv(out / "catenoid.csv", index=False)
    print("catenoid (rings of radius 1 at z = +-ZMAX):")
    print(c.to_string(index=False))

    sph = Model.from_toml(EXAMPLES / "sphere.toml")
    table = sweep(sph, {"model.parameters.volume": [0.5, 1.0, 2.0, 8.0]}, out / "sphere",
                  workers=args.workers, progress=False)
    s = levels(table, "model.parameters.volume", sphere_area)
    s.to_csv(out / "sphere.csv", index=False)
    print("\nsphere (cube of fixed volume):")
    print(s.to_string(index=False))


if __name__ == "__main__":
    main()
