"""sweep.py --slurm against a real one-node Slurm cluster (yade_scripts/slurm/local_cluster.sh):
real sbatch jobs running real tiny YADE cases. Every case is published once and names its Slurm
job; a rerun skips them all; a worker's job cancelled mid-case loses no case and writes none twice (a
new job is submitted, the case is rerun there and published once); a failing case is named with
its log tail and the run exits 1; without Slurm, or with its controller down, one line (exit 1)
comes before any case starts. Needs root, slurm-wlm and munge (`make slurm-test` installs them)."""
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from conftest import REPO, requires_yade

SCRIPT = REPO / "yade_scripts" / "slurm" / "local_cluster.sh"
SWEEP = REPO / "yade_scripts" / "sweep.py"
MISSING = [b for b in ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo")
           if shutil.which(b) is None]
pytestmark = [
    pytest.mark.skipif(bool(MISSING), reason=f"Slurm is not installed ({', '.join(MISSING)} missing; "
                                             f"`make slurm-test` installs slurm-wlm and munge)"),
    pytest.mark.skipif(os.geteuid() != 0, reason="the local Slurm cluster runs its daemons as root"),
    requires_yade,
    pytest.mark.yade, pytest.mark.slow,
]
# The cases start YADE through sweep.py's default, yade_scripts/yade-noremote: no YADE process of a
# job listens at all (yade's own launcher would open a telnet console and an XML-RPC server on all
# interfaces). The dask scheduler and workers of a job listen on the loopback (--slurm-interface lo).
SLURM_ARGS = ("--slurm", "--slurm-partition", "debug", "--slurm-jobs", 1, "--slurm-cores", 1,
              "--slurm-memory", "1GB", "--slurm-walltime", "00:15:00", "--slurm-interface", "lo",
              "--slurm-check-every", 2, "--progress-every", 30)
RUN_S = 900                   # a hung sweep fails the test instead of hanging it


def cluster_cmd(*args, check=True):
    proc = subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=120)
    if check and proc.returncode != 0:
        pytest.fail(f"local_cluster.sh {' '.join(args)} exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """The local cluster, started for this module (stopped after it unless it was running before);
    yields the environment of a submitting shell (SLURM_CONF, a fill cache of its own)."""
    was_up = cluster_cmd("status", check=False).returncode == 0
    cluster_cmd("start")
    conf = cluster_cmd("status").stdout.split("export SLURM_CONF=")[1].strip()
    env = dict(os.environ, SLURM_CONF=conf, SILO_FILL_CACHE=str(tmp_path_factory.mktemp("fills")))
    yield env
    if not was_up:
        cluster_cmd("stop")


def daemon_pids():
    """{daemon: pid} from local_cluster.sh status."""
    out = cluster_cmd("status").stdout
    return {line.split(":")[0]: int(line.split("pid ")[1].rstrip(")")) for line in out.splitlines()
            if "running (pid" in line}


def write_table(path, rows, fill_cache):
    """A sweep table of tiny dry cases (200 spheres, 0.3 s simulated, one seed so one fill)."""
    lines = ["description cstar particles t_max seed fill_cache"]
    lines += [f"{desc} 0 200 0.3 1 '{cache}'" for desc, cache in ((r, fill_cache) if isinstance(r, str) else r
                                                                  for r in rows)]
    path.write_text("\n".join(lines) + "\n")
    return path


def sweep(table, out, env, *extra):
    return subprocess.Popen([sys.executable, str(SWEEP), "run", str(table), "--out", str(out), *map(str, extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)


def finish(proc):
    try:
        out, err = proc.communicate(timeout=RUN_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"sweep did not end in {RUN_S} s\n{out[-3000:]}\n{err[-3000:]}")
    return proc.returncode, out, err


def squeue(env, *args):
    return subprocess.run(["squeue", "--noheader", *args], capture_output=True, text=True, env=env,
                          timeout=30).stdout.split()


def listening(pids):
    """[(pid, name, ip:port)] of the TCP sockets in LISTEN state of these processes, of the jobs'
    slurmstepd (which slurmd leaves to init) and of all their children."""
    tree = set()
    for pid in [*pids, *(p.pid for p in psutil.process_iter(["name"]) if p.info["name"] == "slurmstepd")]:
        try:
            p = psutil.Process(pid)
            tree |= {pid, *(c.pid for c in p.children(recursive=True))}
        except psutil.NoSuchProcess:
            pass
    return [(c.pid, psutil.Process(c.pid).name(), f"{c.laddr.ip}:{c.laddr.port}")
            for c in psutil.net_connections("tcp") if c.status == psutil.CONN_LISTEN and c.pid in tree]


def is_yade(pid):
    """True when the process runs yade's launcher or yade-noremote (by its command line)."""
    try:
        return bool({"yade", "yade-noremote"} & {os.path.basename(w) for w in psutil.Process(pid).cmdline()[:3]})
    except psutil.Error:
        return False


def test_local_cluster_is_idempotent_and_on_loopback(cluster):
    before = daemon_pids()
    assert set(before) == {"munged", "slurmctld", "slurmd"}
    again = cluster_cmd("start")
    assert "running in" in again.stdout and daemon_pids() == before           # nothing started twice
    state = subprocess.run(["sinfo", "--noheader", "-o", "%t"], capture_output=True, text=True, env=cluster)
    assert state.stdout.split() in (["idle"], ["mix"], ["alloc"])
    socks = listening(before.values())
    assert {name for _, name, _ in socks} >= {"slurmctld", "slurmd"}
    assert all(addr.startswith("127.") for _, _, addr in socks), socks


def test_sweep_scancel_mid_case_rerun_skips(cluster, tmp_path):
    """Three cases on one single-core job; that job is cancelled while its first case runs."""
    table, out = write_table(tmp_path / "t.table", "abc", cluster["SILO_FILL_CACHE"]), tmp_path / "out"
    proc = sweep(table, out, cluster, *SLURM_ARGS)
    deadline, killed, case = time.time() + RUN_S, None, None
    while killed is None and proc.poll() is None and time.time() < deadline:
        temps = [t for t in out.glob(".tmp-*") if (t / "log").exists()]
        running = squeue(cluster, "-n", "silo-sweep", "-t", "R", "-o", "%i")
        if temps and running:         # a case is on the worker of that job: yade writes its log
            time.sleep(1.0)
            socks = listening([proc.pid, *daemon_pids().values()])
            killed, case = running[0], temps[0].name.split("-")[2]
            subprocess.run(["scancel", killed], check=True, env=cluster)
        time.sleep(0.2)
    assert killed, "no case started on a Slurm job"
    assert not [s for s in socks if is_yade(s[0])], socks                   # no YADE listener at all
    assert all(addr.startswith("127.") for _, _, addr in socks), socks     # scheduler, workers, yade, daemons
    names = [name for _, name, _ in socks]      # runner: scheduler + its HTTP; job: nanny, worker + HTTP
    assert {"slurmctld", "slurmd"} <= set(names) and names.count("python") >= 5, socks
    rc, stdout, stderr = finish(proc)
    assert rc == 0, stdout + stderr
    assert f"Slurm job {killed} ended" in stdout
    assert sorted(p.name for p in out.iterdir()) == ["a", "b", "c", "logs"]   # no temp folder, no duplicate
    jobs = {}
    for c in "abc":
        meta = json.loads((out / c / "meta.json").read_text())
        assert meta["status"] == "complete" and meta["case"] == c and meta["n_particles"] == 200
        jobs[c] = meta["slurm"]["job_id"]
        assert meta["slurm"]["partition"] == "debug"
    assert jobs[case] != killed                               # rerun on the new job, published once
    assert sorted(p.name for p in (out / "logs").glob("?.log")) == ["a.log", "b.log", "c.log"]
    summary = json.loads(next((out / "logs").glob("sweep-*.json")).read_text())
    assert sorted(r["case"] for r in summary["results"]) == ["a", "b", "c"]
    assert {r["slurm_job_id"] for r in summary["results"]} == set(jobs.values())

    mtimes = {c: (out / c / "meta.json").stat().st_mtime_ns for c in "abc"}
    rc, stdout, stderr = finish(sweep(table, out, cluster, *SLURM_ARGS))
    assert rc == 0 and "3 cases: 3 already complete, 0 to run" in stdout, stdout + stderr
    assert mtimes == {c: (out / c / "meta.json").stat().st_mtime_ns for c in "abc"}
    assert "submitted" not in stdout                          # nothing was submitted for a finished sweep


def test_failing_case_is_named_with_its_log_tail(cluster, tmp_path):
    """One case whose fill folder cannot be made: silo.py fails on the worker, the other case
    is published, the run exits 1 naming the case with the last lines of its log."""
    bad = "/proc/no-fill-folder"
    table = write_table(tmp_path / "t.table", ["ok", ("broken", bad)], cluster["SILO_FILL_CACHE"])
    out = tmp_path / "out"
    rc, stdout, stderr = finish(sweep(table, out, cluster, *SLURM_ARGS))
    assert rc == 1, stdout + stderr
    assert json.loads((out / "ok" / "meta.json").read_text())["status"] == "complete"
    assert not (out / "broken").exists()
    assert "FAILED broken: exit status 1" in stderr
    # silo.py refuses the fill folder in one line, which the sweep quotes from the case's log tail
    assert f"    | silo.py: error: --fill-cache {bad}: No such file or directory" in stderr
    assert stderr.strip().splitlines()[-1] == "sweep.py: 1 failed case(s): broken"
    assert (out / "logs" / "broken.log").read_text().count(bad) >= 1


def test_no_slurm_or_controller_down_fails_before_any_case(cluster, tmp_path):
    table = write_table(tmp_path / "t.table", "a", cluster["SILO_FILL_CACHE"])
    no_slurm = dict(cluster, PATH=os.path.dirname(sys.executable))
    rc, stdout, stderr = finish(sweep(table, tmp_path / "out1", no_slurm, *SLURM_ARGS))
    assert rc == 1 and stdout == "" and not (tmp_path / "out1").exists()
    assert stderr.splitlines() == [
        "sweep.py: error: --slurm: sbatch, squeue, scancel, sinfo not found on PATH: Slurm is not installed "
        "here (Debian: apt-get install slurm-client; on a cluster: load its module)"]

    # a controller that does not answer, as a stopped slurmctld looks to a client: the cluster's own
    # configuration pointed at a port nothing listens on (MessageTimeout 2 s: sinfo gives up after about
    # 1 s instead of 9, and the cluster need not be stopped and restarted)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    dead = tmp_path / "dead.conf"
    conf = re.sub(r"^SlurmctldPort=\d+$", f"SlurmctldPort={port}", Path(cluster["SLURM_CONF"]).read_text(), flags=re.M)
    assert f"SlurmctldPort={port}" in conf
    dead.write_text(conf + "MessageTimeout=2\n")
    rc, stdout, stderr = finish(sweep(table, tmp_path / "out2", dict(cluster, SLURM_CONF=str(dead)), *SLURM_ARGS))
    assert rc == 1 and stdout == "" and not (tmp_path / "out2").exists()
    assert len(stderr.splitlines()) == 1, stderr
    assert stderr.startswith("sweep.py: error: --slurm: the Slurm controller does not answer (sinfo: ")
    assert "is slurmctld running?" in stderr

    rc, stdout, stderr = finish(sweep(table, tmp_path / "out3", cluster, *SLURM_ARGS, "--slurm-memory", "900GB"))
    assert rc == 2 and not (tmp_path / "out3").exists()
    assert stderr.strip() == ("sweep.py: error: --slurm: Slurm refuses the job script (sbatch --test-only: "
                              "allocation failure: Requested node configuration is not available); see --slurm-dry-run")
