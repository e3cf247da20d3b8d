"""Sweeps on a SLURM cluster: the ``dask-jobqueue`` ``SLURMCluster`` built from settings.

``evolver-wrap sweep ... --slurm`` (see :func:`add_arguments`) and the Python API share
:class:`SlurmSettings` -> :func:`make_cluster`. Each SLURM job runs ``cores`` Dask worker
processes of one thread each (a point is one single-threaded Evolver process); the sweep
asks for ``jobs`` jobs (fewer when fewer points are left to run) and keeps that many: a job
that is lost (cancelled, walltime, node failure) is submitted again (:func:`keep_jobs`).
The point a lost job was running is run again by another worker (Dask reschedules it): a
half-written run directory is never a cached result (see :mod:`evolver_wrap.sweep`).

Needs ``pip install 'evolver_wrap[slurm]'`` (dask-jobqueue) on the submitting machine and the
package (same version) plus Surface Evolver on the nodes; the sweep directory must be on a
filesystem shared by all of them.
"""

from __future__ import annotations

import argparse
import getpass
import math
import re
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any

#: SLURM's time formats: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS
_WALLTIME = re.compile(r"^(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?$")


NEEDS_JOBQUEUE = "--slurm needs dask-jobqueue: pip install 'evolver_wrap[slurm]'"


class SlurmSettingsError(ValueError):
    """A SLURM setting out of range (the message names the option)."""


def walltime_seconds(text: str) -> int:
    """Seconds of a SLURM time limit (``MM``, ``MM:SS``, ``HH:MM:SS``, ``D-HH[:MM[:SS]]``)."""
    m = _WALLTIME.match(text.strip())
    if not m:
        raise SlurmSettingsError(f"--slurm-walltime {text!r}: expected HH:MM:SS, MM, MM:SS "
                                 "or D-HH[:MM[:SS]]")
    days, a, b, c = m.groups()
    if days is not None:  # D-HH[:MM[:SS]]
        secs = int(days) * 86400 + int(a) * 3600 + int(b or 0) * 60 + int(c or 0)
    elif c is not None:  # HH:MM:SS
        secs = int(a) * 3600 + int(b) * 60 + int(c)
    else:  # MM or MM:SS
        secs = int(a) * 60 + int(b or 0)
    if secs <= 0:
        raise SlurmSettingsError(f"--slurm-walltime {text!r}: must be > 0")
    return secs


@dataclass(frozen=True)
class SlurmSettings:
    """What the SLURM jobs of a sweep ask for (one job = ``cores`` Dask workers)."""

    #: partition (``sbatch -p``); None: the cluster's default partition
    queue: str | None = None
    #: account to charge (``sbatch -A``); None: the user's default
    account: str | None = None
    #: cores per job = Dask worker processes per job = points run at once per job
    cores: int = 1
    #: memory per job (``sbatch --mem``), e.g. "2GB"
    memory: str = "2GB"
    #: time limit per job (``sbatch -t``); keep numerics.timeout_s below it
    walltime: str = "04:00:00"
    #: most jobs at once (a sweep asks for no more than its points to run need)
    jobs: int = 10
    #: shell lines run in the job before the worker starts (environment activation)
    prologue: tuple[str, ...] = ()
    #: python of the workers (default: this interpreter's path, which the nodes must see)
    python: str | None = None
    #: extra ``#SBATCH`` options, e.g. "--constraint=skylake"
    directives: tuple[str, ...] = ()
    #: network interface of the scheduler and workers (e.g. "ib0"); None: Dask's choice
    interface: str | None = None
    #: where the jobs' stdout/stderr go (None: the submission directory)
    log_directory: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.cores, int) or self.cores < 1:
            raise SlurmSettingsError(f"--slurm-cores {self.cores!r}: must be an integer >= 1")
        if not isinstance(self.jobs, int) or self.jobs < 1:
            raise SlurmSettingsError(f"--slurm-jobs {self.jobs!r}: must be an integer >= 1")
        walltime_seconds(self.walltime)
        try:
            from dask.utils import parse_bytes
        except ImportError as exc:
            raise RuntimeError(NEEDS_JOBQUEUE) from exc
        try:
            mem = parse_bytes(self.memory)
        except (ValueError, TypeError) as exc:
            raise SlurmSettingsError(f"--slurm-memory {self.memory!r}: expected a size such "
                                     "as 2GB or 500MB") from exc
        if mem < 2**20:
            raise SlurmSettingsError(f"--slurm-memory {self.memory!r}: must be >= 1MB")

    def check_scene_timeout(self, timeout_s: float) -> None:
        """Refuse a walltime that an Evolver run may outlast (its job would be killed)."""
        if timeout_s >= walltime_seconds(self.walltime):
            raise SlurmSettingsError(
                f"--slurm-walltime {self.walltime}: must exceed numerics.timeout_s "
                f"({timeout_s:g} s), or a run may be killed with its job; lower "
                "numerics.timeout_s or raise the walltime")

    def jobs_for(self, points: int) -> int:
        """Jobs to ask for when ``points`` points are to run: enough for one worker per
        point, at most ``jobs``."""
        return max(1, min(self.jobs, math.ceil(points / self.cores)))

    def cluster_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``dask_jobqueue.SLURMCluster``."""
        kw: dict[str, Any] = {
            "cores": self.cores, "processes": self.cores,  # one thread per worker
            "memory": self.memory, "walltime": self.walltime,
            "python": self.python or sys.executable,
            "job_script_prologue": list(self.prologue),
            "job_extra_directives": list(self.directives),
            "job_name": "evolver-wrap",
        }
        for key in ("queue", "account", "interface", "log_directory"):
            if getattr(self, key) is not None:
                kw[key] = getattr(self, key)
        return kw

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["prologue"], d["directives"] = list(self.prologue), list(self.directives)
        d["python"] = self.python or sys.executable
        return d


def make_cluster(settings: SlurmSettings, **extra: Any) -> Any:
    """A ``SLURMCluster`` for ``settings``; no job is submitted yet (:func:`keep_jobs`).
    ``extra``: more ``SLURMCluster`` arguments (e.g. ``scheduler_options``)."""
    try:
        from dask_jobqueue import SLURMCluster
    except ImportError as exc:
        raise RuntimeError(NEEDS_JOBQUEUE) from exc
    return SLURMCluster(**{**settings.cluster_kwargs(), **extra})


@contextmanager
def keep_jobs(cluster: Any, jobs: int, every_s: float = 30.0) -> Iterator[int]:
    """Submit ``jobs`` jobs and keep that many while the block runs: every ``every_s`` a job
    of the cluster that has left the queue (cancelled, out of walltime, failed node) is
    forgotten and a new one submitted in its place.

    A fixed count, not ``cluster.adapt``: adapt sizes the cluster by estimated task
    durations (0.5 s for a task it has not timed, where a point takes minutes), so it asks
    for too few jobs, and with several workers per job it cancels and resubmits jobs
    still waiting in the queue every few seconds (seen here: a two-core job resubmitted
    every 4 s, never started)."""
    stop = threading.Event()

    def keep() -> None:
        while not stop.wait(every_s):
            lost = _lost_jobs(cluster)
            if lost:
                cluster.sync(_forget_jobs, cluster, lost)
            cluster.scale(jobs=jobs)

    cluster.scale(jobs=jobs)
    keeper = threading.Thread(target=keep, name="evolver-wrap-keep-jobs", daemon=True)
    keeper.start()
    try:
        yield jobs
    finally:
        stop.set()
        keeper.join()


def _lost_jobs(cluster: Any) -> list[str]:
    """Names (in ``cluster.workers``) of the jobs no longer in the queue (this user's
    pending, running or completing jobs)."""
    try:
        out = subprocess.run(["squeue", "-h", "-u", getpass.getuser(), "-o", "%i"],
                             capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return []
    if out.returncode != 0:  # the controller did not answer: try again next time
        return []
    queued = set(out.stdout.split())
    return [name for name, job in list(cluster.workers.items())
            if getattr(job, "job_id", None) and job.job_id not in queued]


async def _forget_jobs(cluster: Any, names: list[str]) -> None:
    """Drop lost jobs from the cluster's books (in its event loop); the next ``scale``
    submits new jobs, under new names, in their place."""
    for name in names:
        cluster.worker_spec.pop(name, None)
        cluster.workers.pop(name, None)


def execution_record(settings: SlurmSettings, cluster: Any, jobs: int) -> dict[str, Any]:
    """What ``sweep.json`` records about a SLURM sweep: the settings, the jobs asked for
    and the job script (None: every point was cached, no job was needed)."""
    return {"kind": "slurm", **settings.as_dict(), "jobs_submitted": jobs,
            "job_script": cluster.job_script() if cluster is not None else None}


# ---------------------------------------------------------------------------- the CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``--slurm`` options of ``evolver-wrap sweep``."""
    g = p.add_argument_group("SLURM (dask-jobqueue)", "run the points as SLURM jobs")
    g.add_argument("--slurm", action="store_true",
                   help="run the points on SLURM through a dask-jobqueue SLURMCluster "
                        "started here (the sweep directory must be on a shared filesystem)")
    g.add_argument("--slurm-queue", metavar="PARTITION", help="partition (sbatch -p)")
    g.add_argument("--slurm-account", metavar="ACCOUNT", help="account (sbatch -A)")
    g.add_argument("--slurm-cores", type=int, metavar="N",
                   help="cores per job = points run at once per job (default 1)")
    g.add_argument("--slurm-memory", metavar="SIZE",
                   help="memory per job, e.g. 2GB (default 2GB)")
    g.add_argument("--slurm-walltime", metavar="HH:MM:SS",
                   help="time limit per job (default 04:00:00); must exceed "
                        "numerics.timeout_s")
    g.add_argument("--slurm-jobs", type=int, metavar="N",
                   help="most jobs at once (default 10; no more than the points to run need)")
    g.add_argument("--slurm-prologue", action="append", default=[], metavar="LINE",
                   help="shell line run in each job before the worker, e.g. "
                        "'source ~/venv/bin/activate' (repeatable)")
    g.add_argument("--slurm-python", metavar="PATH",
                   help="python of the workers (default: the one running this command)")
    g.add_argument("--slurm-directive", action="append", default=[], metavar="OPTION",
                   help="extra #SBATCH option, e.g. --slurm-directive=--constraint=skylake "
                        "(repeatable)")
    g.add_argument("--slurm-interface", metavar="IFACE",
                   help="network interface of the scheduler and workers, e.g. ib0")
    g.add_argument("--slurm-log-dir", metavar="DIR",
                   help="job stdout/stderr (default: OUT/slurm-logs)")


def settings_from_args(args: argparse.Namespace, out: str) -> SlurmSettings | None:
    """The settings of ``--slurm ...``, None without ``--slurm`` (then no other
    ``--slurm-*`` option may be given)."""
    given = [k for k in ("queue", "account", "cores", "memory", "walltime", "jobs", "python",
                         "interface", "log_dir") if getattr(args, f"slurm_{k}") is not None]
    given += [k for k in ("prologue", "directive") if getattr(args, f"slurm_{k}")]
    if not args.slurm:
        if given:
            raise SlurmSettingsError(f"--slurm-{given[0].replace('_', '-')} needs --slurm")
        return None
    if args.scheduler:
        raise SlurmSettingsError("--slurm and --scheduler: give one of them")
    if getattr(args, "workers", None) is not None:
        raise SlurmSettingsError("--workers does not apply with --slurm: the points run at "
                                 "once are --slurm-jobs x --slurm-cores")
    sized = {k: getattr(args, f"slurm_{k}") for k in ("cores", "memory", "walltime", "jobs")
             if getattr(args, f"slurm_{k}") is not None}  # the rest: SlurmSettings' defaults
    return SlurmSettings(queue=args.slurm_queue, account=args.slurm_account, **sized,
                         prologue=tuple(args.slurm_prologue), python=args.slurm_python,
                         directives=tuple(args.slurm_directive),
                         interface=args.slurm_interface,
                         log_directory=args.slurm_log_dir or f"{out}/slurm-logs")
