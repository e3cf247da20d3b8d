#!/usr/bin/env python3
"""How many seeds of a random foam render (issue 25): builders that succeed for every seed
where the foam fits.

For each foam size (default 20, 40 and 100 bubbles, mean bubble area 0.05 H^2: length
0.05 H per bubble, as scenes/obstacle_random100.toml and the 40-bubble foam of length 2),
polydispersity (default 0 to 0.5) and with or without an obstacle, seeds 0 .. N-1 (default
100) are rendered (``render.render(scene)``: the builder, its checks and the templates; no
Evolver). With an obstacle each seed gets its own disc, drawn from a generator seeded by
the foam's seed: radius uniform in [0.1, 0.25], centre uniform over where it fits (0.05 H
clear of the walls and of the foam's ends, the scene's own ranges). A seed counts if it
renders; the reasons of the others are counted apart.

Prints the table (rendered out of N per row, mean and largest seconds per render) and
writes ``seeds.csv`` (one row per seed: size, polydispersity, obstacle, seed, ok, reason,
seconds, and whether the start is the seed's first one or a mended one), ``seeds.md`` and
``seeds.png`` to ``--out``.

    python bench/seeds.py                               # ~25 CPU min on this machine
    python bench/seeds.py --seeds 10 --sizes 40         # a quick look
    python bench/seeds.py --workers 1                   # one process (the default: 2)
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evolver_wrap.builders import random_foam
from evolver_wrap.render import render
from evolver_wrap.scene import OBSTACLE_WALL_GAP, Scene, SceneError

RESULTS = Path(__file__).resolve().parent / "results"
#: Mean bubble area (units of H^2) of the foams: length = this times the bubble count.
MEAN_AREA = 0.05
RADII = (0.1, 0.25)


def scene_of(bubbles: int, polydispersity: float, obstacle: bool, seed: int) -> Scene:
    """The benchmark's foam of this size, polydispersity and seed (channel width 1), with
    the seed's own obstacle if ``obstacle``."""
    length = MEAN_AREA * bubbles
    d: dict[str, Any] = {"foam": {"kind": "random", "bubbles": bubbles, "seed": seed,
                                  "polydispersity": polydispersity, "length": length}}
    if obstacle:
        rng = np.random.default_rng([seed, 25])
        r = float(rng.uniform(*RADII))
        gap = OBSTACLE_WALL_GAP
        y = float(rng.uniform(r + gap, 1.0 - r - gap))
        x = float(rng.uniform(r + gap, length - r - gap))
        d["obstacle"] = {"x": x, "y": y, "radius": r}
    return Scene.from_dict(d)


def one(job: tuple[int, float, bool, int]) -> dict[str, Any]:
    """Render one seed: whether it rendered, why not, how long it took, which start."""
    bubbles, p, obstacle, seed = job
    scene = scene_of(bubbles, p, obstacle, seed)
    first = []
    real = random_foam._first_start

    def spy(*a: Any, **k: Any) -> Any:
        out = real(*a, **k)
        first.append(out is not None)
        return out

    random_foam._first_start = spy
    t0 = time.process_time()
    try:
        render(scene)
        ok, reason = True, ""
    except SceneError as exc:
        ok, reason = False, str(exc)
    finally:
        random_foam._first_start = real
    row: dict[str, Any] = {"bubbles": bubbles, "polydispersity": p, "obstacle": obstacle,
                           "seed": seed, "ok": ok, "reason": reason,
                           "seconds": time.process_time() - t0,
                           "start": "first" if first and first[0] else "mended"}
    if obstacle and scene.obstacle is not None:
        row.update(ob_x=scene.obstacle.x, ob_y=scene.obstacle.y, ob_r=scene.obstacle.radius)
    return row


def table(df: pd.DataFrame) -> pd.DataFrame:
    g = df.groupby(["bubbles", "polydispersity", "obstacle"])
    return pd.DataFrame({"rendered": g["ok"].sum(), "seeds": g["ok"].size(),
                         "mended": g["start"].apply(lambda s: int((s == "mended").sum())),
                         "mean_s": g["seconds"].mean().round(2),
                         "max_s": g["seconds"].max().round(2)}).reset_index()


def markdown(t: pd.DataFrame) -> str:
    """A pipe table of ``t`` (no optional dependency)."""
    lines = ["| " + " | ".join(map(str, t.columns)) + " |",
             "|" + "---|" * len(t.columns)]
    lines += ["| " + " | ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in row)
              + " |" for row in t.itertuples(index=False)]
    return "\n".join(lines)


def plot(t: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5), sharey=False)
    for (n, ob), g in t.groupby(["bubbles", "obstacle"]):
        style = "-o" if ob else "--s"
        ax[0].plot(g["polydispersity"], 100 * g["rendered"] / g["seeds"], style,
                   label=f"{n} bubbles{', obstacle' if ob else ''}")
        ax[1].plot(g["polydispersity"], g["mean_s"], style)
    ax[0].axhline(99, color="grey", lw=0.8)
    ax[0].set(xlabel="polydispersity", ylabel="seeds rendered (%)", ylim=(90, 100.5))
    ax[1].set(xlabel="polydispersity", ylabel="CPU s per render (mean)")
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 40, 100])
    ap.add_argument("--polydispersities", type=float, nargs="+",
                    default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    jobs = [(n, p, ob, s) for n in args.sizes for p in args.polydispersities
            for ob in (False, True) for s in range(args.seeds)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, jobs, chunksize=4))
    df = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out / "seeds.csv", index=False)
    t = table(df)
    text = markdown(t)
    print(text)
    bad = df[~df["ok"]]
    if len(bad):
        print("\nrefused:")
        for _, r in bad.iterrows():
            print(f"  {r['bubbles']} bubbles, p {r['polydispersity']:g}, obstacle "
                  f"{r['obstacle']}, seed {r['seed']}: {r['reason']}")
    (args.out / "seeds.md").write_text(
        "Seeds rendered out of each row's seeds (`python bench/seeds.py`; mean bubble area "
        f"{MEAN_AREA:g} H^2, obstacle radius {RADII[0]:g}-{RADII[1]:g} anywhere it fits; "
        "`mended`: seeds whose first start was unsound, mended by the builder)\n\n"
        + text + "\n")
    plot(t, args.out / "seeds.png")
    return 0 if (t["rendered"] >= 0.99 * t["seeds"]).all() else 1


if __name__ == "__main__":
    raise SystemExit(main())
