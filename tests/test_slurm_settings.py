"""``--slurm`` settings: ranges, clear errors before anything is submitted, the job script.
(No queue needed; the sweeps on a real queue are in test_slurm.py.)"""

from __future__ import annotations

import pytest

from evolver_wrap.cli import main
from evolver_wrap.slurm import SlurmSettings, SlurmSettingsError, walltime_seconds


@pytest.mark.parametrize("text, seconds", [
    ("01:00:00", 3600), ("30", 1800), ("30:15", 1815), ("1-00", 86400),
    ("2-03:04:05", 2 * 86400 + 3 * 3600 + 4 * 60 + 5), ("1-2:30", 86400 + 2 * 3600 + 1800),
])
def test_walltime_formats(text, seconds):
    assert walltime_seconds(text) == seconds


@pytest.mark.parametrize("kwargs, option", [
    ({"walltime": "1h"}, "--slurm-walltime"), ({"walltime": "0"}, "--slurm-walltime"),
    ({"cores": 0}, "--slurm-cores"), ({"jobs": 0}, "--slurm-jobs"),
    ({"memory": "lots"}, "--slurm-memory"), ({"memory": "10B"}, "--slurm-memory"),
])
def test_settings_refused_naming_the_option(kwargs, option):
    with pytest.raises(SlurmSettingsError, match=option):
        SlurmSettings(**kwargs)


def test_walltime_must_exceed_the_run_timeout():
    SlurmSettings(walltime="01:00:01").check_scene_timeout(3600)
    with pytest.raises(SlurmSettingsError, match="numerics.timeout_s"):
        SlurmSettings(walltime="01:00:00").check_scene_timeout(3600)


def test_jobs_for_the_points_to_run():
    s = SlurmSettings(cores=2, jobs=10)
    assert [s.jobs_for(n) for n in (1, 2, 3, 20, 100)] == [1, 1, 2, 10, 10]


@pytest.mark.parametrize("args, message", [
    (["--slurm-cores", "2"], "--slurm-cores needs --slurm"),
    (["--slurm-prologue", "module load x"], "--slurm-prologue needs --slurm"),
    (["--slurm", "--scheduler", "tcp://127.0.0.1:1"], "--slurm and --scheduler"),
    (["--slurm", "--slurm-walltime", "00:30:00"], "numerics.timeout_s"),
    (["--slurm", "--slurm-jobs", "0"], "--slurm-jobs"),
    (["--slurm", "--workers", "4"], "--workers does not apply with --slurm"),
])
def test_cli_refuses_before_submitting(args, message, tmp_path, capsys):
    out = tmp_path / "sw"
    assert main(["sweep", "--grid", "drive.velocity=1", "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()  # nothing written, nothing run


def test_job_script_of_the_settings(tmp_path):
    pytest.importorskip("dask_jobqueue")
    from evolver_wrap.slurm import make_cluster

    s = SlurmSettings(queue="compute", account="proj", cores=4, memory="3GB",
                      walltime="02:00:00", prologue=("source /opt/env/bin/activate",),
                      python="/opt/env/bin/python", directives=("--constraint=skylake",),
                      log_directory=str(tmp_path))
    with make_cluster(s, scheduler_options={"dashboard_address": None,
                                            "host": "127.0.0.1"}) as cluster:
        script = cluster.job_script()
    for line in ("#SBATCH -p compute", "#SBATCH -A proj", "#SBATCH --cpus-per-task=4",
                 "#SBATCH -t 02:00:00", "#SBATCH --constraint=skylake",
                 "source /opt/env/bin/activate", "/opt/env/bin/python -m distributed.cli"
                 ".dask_worker", "--nthreads 1", "--nworkers 4", "#SBATCH -J evolver-wrap"):
        assert line in script, line
    assert "--mem=" in script
