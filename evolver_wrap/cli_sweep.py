"""CLI subcommands for many runs: ``sweep`` and ``critical``.

``evolver-wrap sweep [scene.toml] --grid drive.velocity=1:4:0.5 --grid lens.area=0.131,0.205
--out runs/NAME`` runs the grid (see :mod:`evolver_wrap.sweep`);
``evolver-wrap critical [scene.toml] --tol 0.01`` searches the critical driving velocity
(see :mod:`evolver_wrap.critical`). Both take ``--set`` overrides like ``run``, and
``--workers N`` or ``--scheduler tcp://HOST:PORT`` (Dask distributed); ``sweep --slurm``
runs the points as SLURM jobs (see :mod:`evolver_wrap.slurm`).
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from .cli_common import load_scene, print_json
from .model import Model
from .scene import Scene, SceneError


def _load_scene(args: argparse.Namespace) -> Scene | Model:
    return load_scene(args.scene, args.set)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a grid; print the status counts. Exit 1 if any point failed or was skipped."""
    from .slurm import settings_from_args
    from .sweep import parse_grids, sweep

    scene = _load_scene(args)
    grid = parse_grids(args.grid)
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{scene.hash()[:8]}"
    slurm = settings_from_args(args, str(out))
    with ExitStack() as stack:
        cluster = execution = None
        if slurm is not None:
            from .slurm import execution_record, keep_jobs, make_cluster
            from .sweep import cached, grid_points

            timeouts = ([scene.timeout_s, *grid.get("model.timeout_s", [])]
                        if isinstance(scene, Model) else
                        [scene.numerics.timeout_s, *grid.get("numerics.timeout_s", [])])
            slurm.check_scene_timeout(max(timeouts))
            todo = sum(cached(p) is None for _, p in grid_points(scene, grid, out))
            jobs = slurm.jobs_for(todo) if todo else 0
            if jobs:  # else every point is cached: no cluster, no job
                cluster = stack.enter_context(make_cluster(slurm))
                stack.enter_context(keep_jobs(cluster, jobs))
            execution = execution_record(slurm, cluster, jobs)
        table = sweep(scene, grid, out, workers=args.workers, scheduler=args.scheduler,
                      cluster=cluster, progress=False if args.quiet else None,
                      on_locked="wait" if args.wait_locked else "skip",
                      continuation=args.continuation, execution=execution)
    counts = table["status"].value_counts().to_dict() if len(table) else {}
    n_cached = int(table["cached"].sum()) if len(table) else 0
    print_json({"points": len(table), "status": counts, "cached": n_cached,
                "results": str(out / "results.csv")})
    if "locked" in counts and not args.quiet:
        print(f"evolver-wrap: {counts['locked']} point(s) were being run by another process "
              "and were skipped; run the same command again to collect them", file=sys.stderr)
    return 1 if counts.get("failed") or counts.get("locked") else 0


def cmd_critical(args: argparse.Namespace) -> int:
    """Search the critical velocity; print the result. Exit 1 if it did not converge."""
    from .critical import CriticalSearchError, critical_velocity_search

    scene = _load_scene(args)
    if isinstance(scene, Model):
        raise SceneError("critical searches a scene's driving velocity; a model has none")
    out = Path(args.out) if args.out else Path("runs") / f"critical-{scene.hash()[:8]}"
    try:
        res = critical_velocity_search(scene, tol=args.tol, out=out, v_lo=args.v_lo,
                                       v_hi=args.v_hi, warm_start=not args.no_warm_start,
                                       bracket=args.bracket, workers=args.workers,
                                       scheduler=args.scheduler,
                                       progress=False if args.quiet else None,
                                       method=args.method, v_start=args.v_start,
                                       from_rest=args.from_rest, max_runs=args.max_runs)
    except CriticalSearchError as exc:
        print(f"evolver-wrap: error: {exc}", file=sys.stderr)
        return 2
    d = res.as_dict()
    d["runs"] = [(t.velocity, t.t_max, t.status) for t in res.trials]
    d.pop("trials")
    print_json(d)
    return 0 if res.converged else 1


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", help="scene TOML file (default scene if omitted)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene value for every run, e.g. --set numerics.t_max=3")
    p.add_argument("--workers", type=int, default=None,
                   help="parallel local runs (default: the cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this Dask distributed scheduler instead of local processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar or messages")


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's subcommands to the ``evolver-wrap`` parser."""
    s = sub.add_parser("sweep", help="run a grid of scenes (cached, resumable, parallel)")
    _common(s)
    s.add_argument("--grid", action="append", default=[], required=True,
                   metavar="SECTION.KEY=START:STOP:STEP|V1,V2,...",
                   help="a swept value (repeat for more axes); a range includes STOP when "
                        "it lands on it")
    s.add_argument("--out", help="sweep directory (default runs/sweep-<scene hash>)")
    s.add_argument("--wait-locked", action="store_true",
                   help="wait for points another process is running (default: skip them)")
    s.add_argument("--continuation", action="store_true",
                   help="run the points of each drive.velocity line in increasing velocity, "
                        "each from the previous steady state (same results, shorter runs)")
    from .slurm import add_arguments

    add_arguments(s)
    s.set_defaults(func=cmd_sweep)

    c = sub.add_parser("critical", help="search the critical driving velocity: the end of "
                                        "the steady branch (a lens's detachment, by "
                                        "continuation to the fold or bisection; a foam's "
                                        "first T1, by bisection)")
    _common(c)
    c.add_argument("--method", choices=("fold", "bisect"), default=None,
                   help="fold: continuation along V_d from --v-start, steered by the branch "
                        "h(V) and the relaxation rates (no theory); bisect: bracket around "
                        "the dry theory's V_c (a foam: --v-lo/--v-hi) and k-section; default: "
                        "fold for a lens, bisect for a foam (its branch ends at a T1)")
    c.add_argument("--tol", type=float, default=0.01,
                   help="stop when (v_hi - v_lo) / v_hi < tol (default 0.01)")
    c.add_argument("--v-start", type=float, default=None,
                   help="fold: first velocity, run from rest (default 1.0)")
    c.add_argument("--from-rest", action="store_true",
                   help="fold: then check with cold runs whether a lens started from rest "
                        "stays on at the fold's lower edge")
    c.add_argument("--max-runs", type=int, default=16, help="fold: most velocities tried")
    c.add_argument("--v-lo", type=float, default=None,
                   help="bisect: initial lower end (steady)")
    c.add_argument("--v-hi", type=float, default=None,
                   help="bisect: initial upper end (detached, or a T1 for a foam)")
    c.add_argument("--bracket", type=float, default=0.05,
                   help="bisect: initial half-width around the dry theory's V_c (0.05)")
    c.add_argument("--no-warm-start", action="store_true",
                   help="cold starts only (currently always the case: warm start is a no-op)")
    c.add_argument("--out", help="search directory (default runs/critical-<scene hash>)")
    c.set_defaults(func=cmd_critical)
