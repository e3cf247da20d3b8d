"""A real one-node SLURM queue on this machine, for tests and benchmarks.

``start_queue(root)`` starts ``munged``, ``slurmctld`` and ``slurmd`` (Debian packages
``munge`` and ``slurm-wlm``) with everything private to the directory ``root``: the munge key
and socket, ``slurm.conf``, free TCP ports on 127.0.0.1, spool, state, pid and log files. So it
touches neither ``/etc/slurm`` nor ``/etc/munge`` nor another queue on the machine; commands see
it through ``SLURM_CONF`` (:meth:`SlurmQueue.env`). :meth:`SlurmQueue.stop` cancels the jobs
left in it and stops the three daemons by the pids it started.

Needs root (slurmd starts jobs as their user). Anything missing raises
:class:`QueueUnavailable` with the reason, which the tests turn into a skip.

Run ``python tests/slurm_queue.py DIR`` to start one by hand (Ctrl-C stops it).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import shutil
import signal
import socket
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd")
PARTITION = "debug"
#: seconds between the SIGTERM and the SIGKILL that ``scancel`` sends to a job's processes
KILL_WAIT_S = 2


class QueueUnavailable(RuntimeError):
    """The one-node queue cannot start here (the message says why)."""


def _binary(name: str) -> str | None:
    """Full path of a SLURM or munge program (the daemons live in /usr/sbin, which a
    user's PATH may lack)."""
    found = shutil.which(name)
    if found is None and Path("/usr/sbin", name).exists():
        found = str(Path("/usr/sbin", name))
    return found


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node_line() -> tuple[str, int, int]:
    """(hardware part of the ``NodeName`` line, CPUs, MB of memory) from ``slurmd -C``."""
    out = subprocess.run([_binary("slurmd") or "slurmd", "-C"], capture_output=True,
                         text=True, timeout=30)
    first = out.stdout.splitlines()[0] if out.stdout else ""
    fields = dict(f.split("=", 1) for f in first.split() if "=" in f)
    if out.returncode != 0 or "CPUs" not in fields:
        raise QueueUnavailable(f"slurmd -C failed: {out.stderr.strip() or out.stdout!r}")
    mem = int(int(fields.get("RealMemory", "1000")) * 0.9)
    hw = " ".join(f"{k}={fields[k]}" for k in
                  ("CPUs", "Boards", "SocketsPerBoard", "CoresPerSocket", "ThreadsPerCore")
                  if k in fields)
    return f"{hw} RealMemory={mem}", int(fields["CPUs"]), mem


@dataclass
class SlurmQueue:
    """A running one-node queue (see the module docstring)."""

    root: Path
    conf: Path
    node: str
    cpus: int
    memory_mb: int
    partition: str = PARTITION
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)

    def env(self) -> dict[str, str]:
        """The environment for SLURM commands (and dask-jobqueue) to reach this queue."""
        return {**os.environ, "SLURM_CONF": str(self.conf)}

    def cmd(self, *args: str, check: bool = True, timeout: float = 30) -> str:
        """Run a SLURM command (``squeue``, ``scancel``...) against this queue; its stdout."""
        out = subprocess.run(list(args), capture_output=True, text=True, env=self.env(),
                             timeout=timeout)
        if check and out.returncode != 0:
            raise RuntimeError(f"{' '.join(args)}: {out.stderr.strip()}")
        return out.stdout

    def jobs(self) -> list[tuple[str, str]]:
        """(job id, state) of every job in the queue."""
        out = self.cmd("squeue", "-h", "-o", "%i %T", check=False)
        return [tuple(line.split()[:2]) for line in out.splitlines() if line.strip()]

    def log(self, daemon: str) -> str:
        path = self.root / "log" / f"{daemon}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def stop(self, timeout: float = 30) -> None:
        """Cancel the queue's jobs, wait for them to go, then stop the daemons by pid."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            self.cmd("scancel", "--full", "-p", self.partition, check=False)
            end = time.monotonic() + timeout
            while self.jobs() and time.monotonic() < end:
                time.sleep(0.5)
        for name in reversed(DAEMONS):
            p = self.procs.get(name)
            if p is None or p.poll() is not None:
                continue
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=15)


def start_queue(root: Path, timeout: float = 60) -> SlurmQueue:
    """Start a one-node queue under ``root`` and wait until its node is idle."""
    if os.geteuid() != 0:
        raise QueueUnavailable("the one-node SLURM queue needs root (slurmd starts jobs)")
    missing = [d for d in (*DAEMONS, "sbatch", "squeue", "scancel") if _binary(d) is None]
    if missing:
        raise QueueUnavailable(f"not installed: {', '.join(missing)} "
                               "(apt-get install slurm-wlm munge)")
    root = Path(root)
    for sub in ("munge", "log", "spool/ctld", "spool/d", "run"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    os.chmod(root / "munge", 0o700)
    key = root / "munge" / "munge.key"
    key.write_bytes(os.urandom(1024))
    os.chmod(key, 0o400)
    sock = root / "munge" / "munge.socket"
    node = socket.gethostname().split(".")[0]
    hw, cpus, mem = _node_line()
    conf = root / "slurm.conf"
    conf.write_text(f"""\
# one-node queue for evolver_wrap's tests (tests/slurm_queue.py)
ClusterName=evolverwraptest
SlurmctldHost={node}(127.0.0.1)
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={sock}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
KillWait={KILL_WAIT_S}
MinJobAge=5
StateSaveLocation={root}/spool/ctld
SlurmdSpoolDir={root}/spool/d
SlurmctldPidFile={root}/run/slurmctld.pid
SlurmdPidFile={root}/run/slurmd.pid
SlurmctldLogFile={root}/log/slurmctld.log
SlurmdLogFile={root}/log/slurmd.log
NodeName={node} NodeAddr=127.0.0.1 {hw} State=UNKNOWN
PartitionName={PARTITION} Nodes={node} Default=YES MaxTime=INFINITE State=UP
""")
    q = SlurmQueue(root, conf, node, cpus, mem)
    env = q.env()
    commands = {
        "munged": [_binary("munged"), "--foreground", "--force", f"--socket={sock}",
                   f"--key-file={key}", f"--log-file={root}/log/munged.log",
                   f"--pid-file={root}/run/munged.pid", f"--seed-file={root}/munge/seed"],
        "slurmctld": [_binary("slurmctld"), "-D", "-c", "-f", str(conf)],
        "slurmd": [_binary("slurmd"), "-D", "-f", str(conf), "-N", node],
    }
    try:
        for name in DAEMONS:
            out = open(root / "log" / f"{name}.out", "wb")  # noqa: SIM115 - kept by the child
            q.procs[name] = subprocess.Popen(commands[name], env=env, stdout=out,
                                             stderr=subprocess.STDOUT,
                                             stdin=subprocess.DEVNULL,
                                             start_new_session=True,
                                             preexec_fn=_die_with_parent)
            out.close()
            if name == "munged":
                _wait(lambda: sock.exists(), 15, q, "munged socket")
        _wait(lambda: q.cmd("sinfo", "-h", "-o", "%T", check=False).strip() == "idle",
              timeout, q, "node idle")
    except BaseException:
        q.stop()
        raise
    return q


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the process that started it dies (a killed
    test session leaves no daemons behind)."""
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _wait(ready, timeout: float, q: SlurmQueue, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for name, p in q.procs.items():
            if p.poll() is not None:
                out = (q.root / "log" / f"{name}.out").read_text(errors="replace")
                raise QueueUnavailable(f"{name} exited ({p.returncode}) while waiting for "
                                       f"{what}: {out.strip()[-500:] or q.log(name)[-500:]}")
        if ready():
            return
        time.sleep(0.2)
    raise QueueUnavailable(f"timed out after {timeout:.0f} s waiting for {what}; "
                           f"slurmctld log: {q.log('slurmctld')[-500:]}")


if __name__ == "__main__":  # pragma: no cover - by hand
    import sys

    queue = start_queue(Path(sys.argv[1]))
    print(f"export SLURM_CONF={queue.conf}   # {queue.cpus} CPUs, {queue.memory_mb} MB")
    try:
        signal.pause()
    except KeyboardInterrupt:
        pass
    finally:
        queue.stop()
