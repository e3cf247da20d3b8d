#!/usr/bin/env python3
"""Why the pressure solve is an envelope Cholesky and not Jacobi-preconditioned CG (no Evolver).

On the region graph of a driven random foam (seed 3, polydispersity 0.2, the start the
builder makes; each film's weight W_f its length, as the explicit step's sum of half
chords), for N = 25 .. 200 bubbles: the matrix's condition number, the envelope width of
pressure.cmd's reverse Cuthill-McKee order from the driving bubble and the inner
multiply-adds of the Cholesky factorisation on it, against the iterations Jacobi-PCG needs
for a relative residual of 1e-14, from zero and from a warm start (the solution off by a
smooth relative change of 1e-3, about one step's), and its work, iterations x (2 films +
5 regions) multiply-adds.

    python bench/pressure_solvers.py            # prints the table, writes pressure_solvers.md
"""

from __future__ import annotations

import argparse
import sys
from collections import deque
from pathlib import Path

import numpy as np

from evolver_wrap.builders import build
from evolver_wrap.files import atomic_write_text
from evolver_wrap.scene import Scene

HERE = Path(__file__).resolve().parent


def region_matrix(n: int) -> tuple[np.ndarray, list[list[int]], int, int]:
    """The weighted Laplacian of the regions, their adjacency, the driving region's index
    and the number of films, for the random foam of ``n`` bubbles."""
    scene = Scene.from_dict({"foam": {"kind": "random", "bubbles": n, "seed": 3,
                                      "polydispersity": 0.2}, "drive": {"velocity": 2.0}})
    topo, mesh = build(scene)
    nr = len(mesh.bodies)
    flen: dict[int, float] = {}
    for e in mesh.edges:
        if e["film"] > 0:
            flen[e["film"]] = flen.get(e["film"], 0.0) + float(
                np.hypot(*(mesh.xy(e["v2"]) - mesh.xy(e["v1"]))))
    a = np.zeros((nr, nr))
    adj: list[list[int]] = [[] for _ in range(nr)]
    for f in topo.films:
        w, ll, rr = flen.get(f.id, 0.0), f.left - 1, f.right - 1
        for k in (ll, rr):
            if k >= 0:
                a[k, k] += w
        if ll >= 0 and rr >= 0:
            a[ll, rr] -= w
            a[rr, ll] -= w
            adj[ll].append(rr)
            adj[rr].append(ll)
    return a, adj, topo.driving.id - 1, len(topo.films)


def envelope(adj: list[list[int]], start: int) -> list[int]:
    """First column of each row's envelope in pressure.cmd's order (breadth first from
    ``start``, reversed), rows in that order."""
    nr = len(adj)
    pos = [-1] * nr
    order: list[int] = []
    for st in [start, *range(nr)]:
        if pos[st] >= 0:
            continue
        pos[st] = len(order)
        order.append(st)
        queue = deque([st])
        while queue:
            u = queue.popleft()
            for v in adj[u]:
                if pos[v] < 0:
                    pos[v] = len(order)
                    order.append(v)
                    queue.append(v)
    p = {r: nr - 1 - pos[r] for r in range(nr)}
    fst = list(range(nr))
    for i in range(nr):
        for j in adj[i]:
            if p[j] < p[i]:
                fst[p[i]] = min(fst[p[i]], p[j])
    return fst


def pcg_iterations(a: np.ndarray, b: np.ndarray, x0: np.ndarray, tol: float) -> int:
    """Jacobi-preconditioned CG iterations to a relative residual ``tol``."""
    d = np.diag(a)
    x = x0.copy()
    r = b - a @ x
    z = r / d
    p = z.copy()
    rz = r @ z
    it = 0
    while np.linalg.norm(r) > tol * np.linalg.norm(b) and it < 10 * len(b):
        ap = a @ p
        al = rz / (p @ ap)
        x += al * p
        r -= al * ap
        z = r / d
        rz, rz_old = r @ z, rz
        p = z + rz / rz_old * p
        it += 1
    return it


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--out", type=Path, default=HERE / "results")
    args = ap.parse_args(argv)
    lines = ["| N | regions | films | condition | envelope width max / mean | Cholesky "
             "multiply-adds | PCG iterations cold / warm | PCG multiply-adds (warm) |",
             "|---|---|---|---|---|---|---|---|"]
    for n in args.sizes:
        a, adj, drive, nf = region_matrix(n)
        nr = len(adj)
        fst = envelope(adj, drive)
        chol = sum(j - max(fst[i], fst[j]) for i in range(nr) for j in range(fst[i], i + 1))
        b = np.random.default_rng(0).normal(size=nr)
        x = np.linalg.solve(a, b)
        cold = pcg_iterations(a, b, np.zeros(nr), 1e-14)
        warm = pcg_iterations(a, b, x * (1 + 1e-3 * np.linspace(0, 1, nr)), 1e-14)
        widths = [i - fst[i] for i in range(nr)]
        lines.append(f"| {n} | {nr} | {nf} | {np.linalg.cond(a):.3g} | {max(widths)} / "
                     f"{np.mean(widths):.1f} | {chol} | {cold} / {warm} | "
                     f"{warm * (2 * nf + 5 * nr)} |")
        print(lines[-1], flush=True)
    table = "\n".join(lines)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "pressure_solvers.md", table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
