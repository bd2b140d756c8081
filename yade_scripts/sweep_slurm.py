"""The clusters of sweep.py: a local one, a running scheduler's address, or Slurm (dask-jobqueue's SLURMCluster,
its preflight checks, the job keeper that replaces ended jobs, TLS between scheduler and workers). See SWEEP.md.
"""
import collections
import contextlib
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sweep_table import UsageError


class SlurmUnavailable(UsageError):
    """--slurm on a machine without Slurm's commands, or whose controller or nodes are down (exit 1)."""
    status = 1


# ----------------------------------------------------------------------------- clusters
def _started(cls, **kwargs):
    """cls(**kwargs), a cluster that starts in its constructor; UsageError if it cannot."""
    try:
        return cls(**kwargs)
    except (RuntimeError, ValueError, OSError) as err:
        raise UsageError(f"cannot start the {cls.__name__}: {err}") from None


def connect(target):
    """A Client of a cluster or of a scheduler address; UsageError if it cannot be reached."""
    from distributed import Client
    try:
        return Client(target, timeout="20s")
    except (OSError, ValueError) as err:
        raise UsageError(f"cannot reach the dask scheduler {target}: {err}") from None


# ----------------------------------------------------------------------------- Slurm
SLURM_COMMANDS = ("sbatch", "squeue", "scancel", "sinfo")
SLURM_UP_STATES = {"idle", "mix", "mixed", "alloc", "allocated", "comp", "completing", "plnd", "planned", "resv"}
SLURM_ALIVE_JOBS = {"PD", "R", "CF", "S", "ST", "RQ", "RS", "RF", "RH", "RD", "SI", "SO"}   # squeue %t


#: a case is one subprocess its worker waits on, so dask's own bookkeeping only costs CPU the cases could use:
#: its statistical profiler (a stack sample every 10 ms), the event-loop tick (20 ms), the system monitor
#: (0.5 s) and the nanny's memory check (0.1 s). Measured on a local cluster of 2 workers each waiting on a
#: child: 18.6 % of a core with dask's defaults, 2.3 % with these (bench/sweep_worker_overhead.py).
QUIET_WORKERS = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s", "distributed.worker.memory.monitor-interval": "1s"}


def config_env(config):
    """Shell lines that set dask `config` in a job's environment (DASK_A__B_C=value for a.b-c)."""
    return [f"export DASK_{k.upper().replace('.', '__').replace('-', '_')}={v}" for k, v in config.items()]


def _slurm_kwargs(args):
    """The SLURMCluster / SLURMJob options of the command line (one single-threaded worker per core).
    A worker's HTTP server (health, metrics; no dashboard) listens where dask puts it (all
    interfaces) unless the interface is the loopback (a one-node cluster): then on 127.0.0.1."""
    http = ["--dashboard-address", "127.0.0.1:0"] if args.slurm_interface in ("lo", "lo0") else []
    return dict(cores=args.slurm_cores, processes=args.slurm_cores, memory=args.slurm_memory,
                queue=args.slurm_queue, account=args.slurm_account, walltime=args.slurm_walltime,
                job_name="silo-sweep", interface=args.slurm_interface, python=args.slurm_python,
                job_script_prologue=["export OMP_NUM_THREADS=1", *config_env(QUIET_WORKERS), *args.slurm_prologue],
                job_extra_directives=args.slurm_directive, worker_extra_args=["--no-dashboard", *http])


def _slurm_call(cmd, timeout=30):
    """(exit status, stdout, first line of stderr) of a Slurm client command."""
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return None, "", f"no answer within {timeout} s"
    err = [x for x in proc.stderr.splitlines() if x.strip()]
    return proc.returncode, proc.stdout, (err[0] if err else "")


def slurm_preflight(args):
    """Before any case: Slurm's commands exist, the controller answers, the partition has a node
    that is up, and `sbatch --test-only` accepts the job script (partition, account, walltime,
    memory). SlurmUnavailable (exit 1) or UsageError (exit 2) otherwise; returns sinfo's summary."""
    if not args.slurm_check_every > 0:
        raise UsageError(f"--slurm-check-every must be > 0 s, got {args.slurm_check_every}")
    missing = [c for c in SLURM_COMMANDS if shutil.which(c) is None]
    if missing:
        raise SlurmUnavailable(f"--slurm: {', '.join(missing)} not found on PATH: Slurm is not installed here "
                               f"(Debian: apt-get install slurm-client; on a cluster: load its module)")
    rc, out, err = _slurm_call(["sinfo", "--noheader", "-o", "%P %a %t %D"])
    if rc != 0:
        raise SlurmUnavailable(f"--slurm: the Slurm controller does not answer (sinfo: {err or 'exit %s' % rc}); "
                               f"is slurmctld running? (SLURM_CONF={os.environ.get('SLURM_CONF', 'default')})")
    parts = collections.defaultdict(list)
    default = None
    for line in out.splitlines():
        name, avail, state, count = line.split()
        if name.endswith("*"):
            name = default = name[:-1]
        parts[name].append((avail, state, int(count)))
    part = args.slurm_queue or default
    if part not in parts:
        raise UsageError(f"--slurm-partition: partition {part!r} does not exist (partitions: {', '.join(sorted(parts))})"
                         if part else f"--slurm: no default partition; give --slurm-partition ({', '.join(sorted(parts))})")
    up = sum(n for avail, state, n in parts[part] if avail == "up" and state in SLURM_UP_STATES)
    if not up:
        states = ", ".join(f"{n} {state}" for _, state, n in parts[part])
        raise SlurmUnavailable(f"--slurm: no node of partition {part!r} is up (sinfo: {states}; "
                               f"'*' = slurmd not responding); is slurmd running?")
    from dask_jobqueue import SLURMCluster
    script = SLURMCluster.job_cls("tcp://127.0.0.1:1", name="preflight", **_slurm_kwargs(args)).job_script()
    with tempfile.NamedTemporaryFile("w", suffix=".sh") as f:
        f.write(script)
        f.flush()
        rc, _, err = _slurm_call(["sbatch", "--test-only", f.name])
    if rc != 0:
        raise UsageError(f"--slurm: Slurm refuses the job script (sbatch --test-only: {err or 'exit %s' % rc}); "
                         f"see --slurm-dry-run")
    return f"partition {part}: {up} node(s) up"


class SlurmJobKeeper:
    """Keeps `jobs` Slurm jobs of a SLURMCluster alive: every `every` s it asks squeue for the
    cluster's jobs and replaces each one that has ended (scancel, walltime, node failure) by a
    newly submitted job; the cases of its workers are rescheduled by dask. After `max_lost`
    replacements it stops the sweep (jobs that die at start: see their logs)."""

    def __init__(self, cluster, jobs, every, log_dir, max_lost):
        import threading
        self.cluster, self.jobs, self.every, self.log_dir, self.max_lost = cluster, jobs, every, log_dir, max_lost
        self.lost, self.submitted = [], time.time()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="slurm-job-keeper", daemon=True)

    def __enter__(self):
        self.cluster.scale(jobs=self.jobs)
        self.submitted = time.time()
        print(f"[sweep] Slurm: {self.jobs} job(s) submitted; watch them with: squeue -n silo-sweep", flush=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=self.every + 35)

    def _ended(self):
        """{worker-spec name: (job id, state)} of the cluster's jobs that are over."""
        ids = {name: job.job_id for name, job in list(self.cluster.workers.items()) if getattr(job, "job_id", None)}
        if not ids:
            return {}
        rc, out, err = _slurm_call(["squeue", "--noheader", "-o", "%i %t", "-j", ",".join(ids.values())])
        if rc != 0 and "Invalid job id" not in err:
            return {}                         # the controller is busy or restarting: ask again later
        state = dict(line.split()[:2] for line in out.splitlines() if line.strip()) if rc == 0 else {}
        return {name: (jid, state.get(jid, "gone")) for name, jid in ids.items()
                if state.get(jid, "gone") not in SLURM_ALIVE_JOBS}

    def _run(self):
        import _thread

        async def forget(names):
            for name in names:
                self.cluster.worker_spec.pop(name, None)
                self.cluster.workers.pop(name, None)

        while not self._stop.wait(self.every):
            ended = self._ended()
            if not ended or self._stop.is_set():
                continue
            self.lost += [jid for jid, _ in ended.values()]
            for name, (jid, st) in ended.items():
                print(f"[sweep] Slurm job {jid} ended ({st}); its cases go to the other workers and a new job "
                      f"is submitted (job log: {self.log_dir}/silo-sweep-{jid}.err)", flush=True)
            if len(self.lost) > self.max_lost:
                print(f"sweep.py: error: {len(self.lost)} Slurm jobs ended before the sweep did "
                      f"({', '.join(self.lost)}); see their logs in {self.log_dir}", file=sys.stderr, flush=True)
                _thread.interrupt_main()
                return
            self.cluster.sync(forget, list(ended))
            self.cluster.scale(jobs=self.jobs)   # new names: the lost ones are never reused


def slurm_jobs(cluster, args, out):
    """The context that submits and keeps the --slurm jobs (a no-op without --slurm); it ends
    before the cluster closes, so the jobs cancelled at the end are not replaced."""
    if not args.slurm:
        return contextlib.nullcontext()
    return SlurmJobKeeper(cluster, args.slurm_jobs, args.slurm_check_every, out / "logs",
                          max_lost=2 * args.slurm_jobs + 2)


TLS_PARTS = ("tls_ca_file", "tls_scheduler_cert", "tls_scheduler_key", "tls_worker_cert", "tls_worker_key",
             "tls_client_cert", "tls_client_key")


def tls_security(folder):
    """A distributed Security of temporary self-signed certificates (Security.temporary), written to files
    in `folder` (mode 0600), so that jobs on other nodes read them from the shared file system."""
    from distributed.security import Security
    made = Security.temporary()
    files = {}
    for part in TLS_PARTS:
        path = folder / f"{part[4:]}.pem"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(getattr(made, part))
        files[part] = str(path)
    return Security(**files, require_encryption=True)


@contextlib.contextmanager
def _tls_removed(make, folder):
    """make() (a cluster) as a context; on exit, once it is closed, the certificate folder is removed."""
    try:
        with make() as cluster:
            yield cluster
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def make_cluster(args):
    """A context manager yielding what Client() takes: an address or a cluster."""
    if args.scheduler:
        return contextlib.nullcontext(args.scheduler)
    if args.slurm or args.slurm_dry_run:
        from dask_jobqueue import SLURMCluster
        # the scheduler and workers talk TLS with temporary self-signed certificates: a job on another
        # node reaches the scheduler only with the certificate, which lies in the records folder (shared
        # by the nodes, like the records themselves) and is removed at the end; without it any host
        # that reaches the scheduler's port could submit work
        tls = Path(tempfile.mkdtemp(prefix="silo-sweep-tls-")) if args.slurm_dry_run else Path(args.out).resolve() / ".tls"
        tls.mkdir(mode=0o700, parents=True, exist_ok=True)
        return _tls_removed(lambda: _started(
            SLURMCluster, **_slurm_kwargs(args), security=tls_security(tls), protocol="tls://",
            log_directory=None if args.slurm_dry_run else str(Path(args.out).resolve() / "logs"),
            scheduler_options={"dashboard_address": "127.0.0.1:0"}, silence_logs=logging.ERROR), tls)
    from distributed import LocalCluster
    # CRITICAL: a case's failure reaches the user through its result and its log; the local workers' own ERROR
    # lines come from a Ctrl-C, which reaches them too (a heartbeat to the scheduler just closed, with a traceback)
    return _started(LocalCluster, n_workers=args.workers or os.cpu_count(), threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
