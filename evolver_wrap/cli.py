"""Command-line interface: ``evolver-wrap run|render|plot|theory|validate ...``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cli_common import load_scene, print_json
from .evolver import EvolverError
from .model import Model
from .ownership import Interrupted, RunDirectoryError, interrupting_signals
from .run import Run
from .rundir import default_run_dir
from .scene import PRESETS, SceneError
from .version import __version__


def cmd_run(args: argparse.Namespace) -> int:
    from .plots import plot_run
    from .run import run

    preset = [f"numerics.preset={args.preset}"] if args.preset else []
    scene = load_scene(args.scene, preset + args.set)
    if isinstance(scene, Model):
        return _run_model(args, scene)
    out = Path(args.out) if args.out else default_run_dir(scene)
    r = run(scene, out, overwrite=args.force, progress=None if not args.quiet else False,
            command=sys.argv, warm_start=args.warm_start)
    if not args.no_plot:
        for p in plot_run(r):
            _say(args, f"wrote {p}")
    s = r.summary
    keys = ["status", "kind", "height", "phi", "drive_pressure", "lens_pressure", "lens_area",
            "lens_area_drift", "area_drift_max", "n_t1", "obstacle_drag", "t_end", "steps",
            "wall_s"]
    always = ("status", "t_end", "steps", "wall_s")
    print_json({k: s.get(k) for k in keys if k in s or k in always})
    _say(args, f"run directory: {out}")
    return 0 if s.get("status") != "failed" else 1


def _run_model(args: argparse.Namespace, model: Model) -> int:
    """``evolver-wrap run MODEL.toml``: a user's model (docs/models.md); prints the summary."""
    from .model_run import run_model

    if args.preset or args.warm_start:
        raise SceneError("--preset and --warm-start apply to scenes, not to a model")
    out = Path(args.out) if args.out else Path("runs") / f"model-{model.hash()}"
    r = run_model(model, out, overwrite=args.force, command=sys.argv)
    print_json(r.summary)
    _say(args, f"run directory: {out}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from .render import DATAFILE, SCRIPT, TOPOLOGY_FILE, render

    scene = load_scene(args.scene, args.set)
    out = Path(args.out)
    if isinstance(scene, Model):  # a user's model: its datafile and script, as a run has
        from .files import atomic_write_text
        from .model_render import SCRIPT as MODEL_SCRIPT
        from .model_render import render_datafile, render_script, rendered_datafile_name

        scene.validate()
        out.mkdir(parents=True, exist_ok=True)
        files = {rendered_datafile_name(scene): render_datafile(scene),
                 MODEL_SCRIPT: render_script(scene)}
        for name, text in files.items():
            atomic_write_text(out / name, text)
            print(f"wrote {out / name}")
        return 0
    render(scene).write(out)  # the builder's checks: a SceneError as a run would give
    for name in (DATAFILE, SCRIPT, TOPOLOGY_FILE):
        print(f"wrote {out / name}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from .plots import plot_run

    r = Run(Path(args.run_dir))
    if not (r.path / "manifest.json").exists():
        raise RunDirectoryError(f"{r.path} is not a run directory (no manifest.json)")
    for p in plot_run(r, times=args.times):
        print(f"wrote {p}")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from .animate import animate

    path = animate(Run(Path(args.run_dir)), Path(args.out) if args.out else None,
                   color_by=args.color_by, fps=args.fps, progress=not args.quiet,
                   max_frames=args.max_frames)
    print(f"wrote {path}")
    return 0


def cmd_resume(args: argparse.Namespace) -> int:
    from .model_run import is_model_run, resume_model
    from .run import resume

    if is_model_run(args.run_dir):  # a model's run: from its last step dump
        if args.t_max is not None:
            raise SceneError("--t-max applies to scenes; a model's run ends with its steps")
        print_json(resume_model(args.run_dir, command=sys.argv).summary)
        return 0
    r = resume(args.run_dir, t_max=args.t_max, command=sys.argv)
    print_json({k: r.summary.get(k) for k in ("status", "height", "phi", "drive_pressure",
                                              "t_end", "steps")})
    return 0 if r.summary.get("status") != "failed" else 1


def cmd_theory(args: argparse.Namespace) -> int:
    from . import theory

    if args.critical:
        res = theory.critical_velocity(args.area)
        print_json({"area": args.area, "critical_velocity": res.velocity,
                    "height": res.height, "phi": res.phi,
                    "drive_pressure": res.drive_pressure, "reason": res.reason})
        return 0
    try:
        res = theory.steady_lens(args.area, args.velocity)
    except theory.NoSteadyState as exc:
        print_json({"area": args.area, "velocity": args.velocity,
                    "status": "no_steady_state", "message": str(exc)})
        return 2
    d = res.as_dict()
    if d.get("status") != "ok":
        # no steady lens at this velocity (above the fold): exit 2, like any command that
        # could not give its answer; the undefined numbers are null, with the reason
        print_json(d, reason=str(d.get("status")))
        return 2
    print_json(d)
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from .validate import validate

    validate(areas=args.area, out=Path(args.out), n_velocities=args.points,
             fraction=args.max_fraction, numerics=args.set, workers=args.workers,
             quick=args.quick)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import TIMING_FILE, reproduce

    for p in reproduce(args.figures, out=args.out, quick=args.quick, workers=args.workers):
        print(f"wrote {p}")
        if p.name == TIMING_FILE:  # wall and CPU seconds per figure
            print(p.read_text().rstrip())
    return 0


def _say(args: argparse.Namespace, msg: str) -> None:
    if not getattr(args, "quiet", False):
        print(msg, file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="evolver-wrap",
        description="Viscous-froth simulations of two-dimensional foams, dry and wet, "
                    "through Surface Evolver (Vitasari & Cox): lenses, bamboo trains, "
                    "staircases, polygons and random foams, with or without an obstacle; "
                    "and any Surface Evolver model of your own.")
    p.add_argument("--version", action="version", version=f"evolver_wrap {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scene (default: the paper's dry lens, "
                                   "A_b 0.205, V_d 2)")
    r.add_argument("scene", nargs="?", help="scene TOML file (default scene if omitted)")
    r.add_argument("--out", help="run directory (default runs/<foam kind>-<scene hash>)")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene value, e.g. --set drive.velocity=2.5")
    r.add_argument("--preset", choices=sorted(PRESETS),
                   help="numerical protocol (default: the scene's, else fast); paper = the "
                        "paper's explicit dt 1e-5, segments 0.005-0.015")
    r.add_argument("--warm-start", metavar="RUN_DIR", default=None,
                   help="start from that run's final state (same scene up to V_d, dt and "
                        "the stop rule) instead of the static lens")
    r.add_argument("--force", action="store_true", help="replace an existing run directory")
    r.add_argument("--no-plot", action="store_true", help="do not write the PNG pictures")
    r.add_argument("--quiet", action="store_true", help="no progress bar or messages")
    r.set_defaults(func=cmd_run)

    rn = sub.add_parser("render", help="write a scene's datafile, command script and "
                                       "topology.json without running Evolver")
    rn.add_argument("scene", nargs="?", help="scene TOML file (default scene if omitted)")
    rn.add_argument("--out", required=True, help="directory to write them to")
    rn.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scene value, e.g. --set foam.seed=3")
    rn.set_defaults(func=cmd_render)

    pl = sub.add_parser("plot", help="draw a run's films and time series (PNG in the run dir)")
    pl.add_argument("run_dir")
    pl.add_argument("--times", type=float, nargs="+", help="times of the shapes to draw "
                    "(nearest dumps; default initial and final)")
    pl.set_defaults(func=cmd_plot)

    an = sub.add_parser("animate", help="an animation (GIF or MP4) of a run's "
                                         "films from its dumps")
    an.add_argument("run_dir")
    an.add_argument("--out", help="file to write (.gif or .mp4; default RUN_DIR/animation.gif)")
    an.add_argument("--color-by", choices=["pressure", "n_sides"], default="pressure")
    an.add_argument("--fps", type=float, default=10.0, help="frames per second")
    an.add_argument("--max-frames", type=int, default=None, help="at most this many dumps")
    an.add_argument("--quiet", action="store_true", help="no progress bar")
    an.set_defaults(func=cmd_animate)

    rs = sub.add_parser("resume", help="continue a killed, timed-out or interrupted run "
                                       "from its last dump")
    rs.add_argument("run_dir")
    rs.add_argument("--t-max", type=float, default=None,
                    help="new end time (also continues a finished run)")
    rs.set_defaults(func=cmd_resume)

    t = sub.add_parser("theory", help="dry-limit steady travelling lens (no Evolver)")
    t.add_argument("--area", type=float, default=0.205, help="lens area A_b")
    t.add_argument("--velocity", type=float, default=2.0, help="driving velocity V_d")
    t.add_argument("--critical", action="store_true", help="print the critical velocity")
    t.set_defaults(func=cmd_theory)

    v = sub.add_parser("validate", help="dry simulations against the theory (paper Fig. 2)")
    v.add_argument("--area", type=float, nargs="+", default=[0.205], help="lens area(s)")
    v.add_argument("--out", default="runs/validate", help="output directory")
    v.add_argument("--points", type=int, default=8, help="velocities per area")
    v.add_argument("--max-fraction", type=float, default=0.9,
                   help="largest velocity as a fraction of the critical one")
    v.add_argument("--set", action="append", default=[], metavar="numerics.KEY=VALUE",
                   help="numerics override for every run")
    v.add_argument("--workers", type=int, default=None, help="parallel runs (default: cores)")
    v.add_argument("--quick", action="store_true", help="coarse and short: a smoke check")
    v.set_defaults(func=cmd_validate)

    rp = sub.add_parser("reproduce", help="the paper's figures (PNG + CSV per figure)")
    rp.add_argument("figures", nargs="+", metavar="FIG",
                    help="fig2 ... fig6, or all")
    rp.add_argument("--out", default="runs/paper", help="output directory")
    rp.add_argument("--quick", action="store_true",
                    help="coarse numerics and short runs (a smoke check)")
    rp.add_argument("--workers", type=int, default=None, help="parallel runs (default: cores)")
    rp.set_defaults(func=cmd_reproduce)

    # sweeps, critical-velocity search and the paper's figures live in their own module
    from .cli_sweep import register as register_sweep_commands

    register_sweep_commands(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with interrupting_signals():  # SIGTERM/SIGHUP end the command as Ctrl-C does
            return args.func(args)
    except (SceneError, EvolverError, RunDirectoryError, FileNotFoundError, ValueError) as exc:
        print(f"evolver-wrap: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        why = f" by {exc}" if isinstance(exc, Interrupted) else ""
        print(f"evolver-wrap: interrupted{why}; the run directory keeps what was done "
              "(evolver-wrap resume RUN_DIR continues it)", file=sys.stderr)
        return exc.exit_code if isinstance(exc, Interrupted) else 130


if __name__ == "__main__":
    raise SystemExit(main())
