"""No YADE process the project starts listens on the network.

yade's launcher, run as a program, opens a telnet Python console (9000 and up) and an XML-RPC server
(21000 and up) on all interfaces before it runs a script; yade_scripts/yade-noremote imports the same
launcher as a module and opens neither. Each runner here starts a short real case while a sampler
reads the listening TCP sockets of the run's whole process tree every 50 ms. The first test is the
control: plain `yade -x` is seen listening, so the sampler can fail. (The Slurm runner is checked the
same way in test_slurm_cluster.py; the dask scheduler and workers of a sweep are allowed on
127.0.0.1 only.)
"""
import os
import shutil
import subprocess
import sys
import threading
import time

import psutil
import pytest

from conftest import FILL_CACHE, REPO, YADE, YADE_NOREMOTE, requires_yade

pytestmark = [requires_yade, pytest.mark.yade]
SILO = REPO / "yade_scripts" / "silo.py"
TINY = ["--cstar", "0", "--particles", "60", "--t-max", "0.05"]


class Listeners:
    """Samples, until stopped, the TCP sockets in LISTEN state of a process and all its descendants:
    `found` is the set of (process name, basenames of the first 3 cmdline words, ip, port)."""

    def __init__(self, proc):
        self.root, self.found, self._stop = proc.pid, set(), threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _tree(self):
        try:
            root = psutil.Process(self.root)
            return {root, *root.children(recursive=True)}
        except psutil.NoSuchProcess:
            return set()

    def _run(self):
        while not self._stop.is_set():
            for p in self._tree():
                try:
                    conns = p.net_connections("tcp") if hasattr(p, "net_connections") else p.connections("tcp")
                    head = tuple(os.path.basename(w) for w in p.cmdline()[:3])
                except psutil.Error:
                    continue
                self.found |= {(p.name(), head, c.laddr.ip, c.laddr.port) for c in conns
                               if c.status == psutil.CONN_LISTEN}
            time.sleep(0.05)

    def stop(self):
        self._stop.set()
        self._thread.join()
        return self.found


def run_sampled(cmd, timeout=300, env=None):
    """(CompletedProcess-like (returncode, stdout, stderr), listeners seen) of one command."""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1", SILO_FILL_CACHE=str(FILL_CACHE),
               **(env or {}))
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=REPO, env=env, stdin=subprocess.DEVNULL)
    sampler = Listeners(proc)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err, sampler.stop()


def yade_listeners(found):
    """The listeners of YADE processes (the launcher, yade-noremote, or a python running either)."""
    names = {"yade", "yade-noremote"}
    return {s for s in found if s[0] in names or names & set(s[1])}


def test_control_plain_yade_launcher_is_seen_listening(tmp_path):
    script = tmp_path / "wait.py"
    script.write_text("import time\ntime.sleep(4)\n")
    rc, out, err, found = run_sampled([YADE, "-n", "-x", script])
    assert rc == 0, err
    ports = {port for _, _, _, port in yade_listeners(found)}
    assert any(9000 <= p < 9100 for p in ports) and any(21000 <= p < 21100 for p in ports), found


def test_yade_noremote_runs_a_case_without_listening(tmp_path):
    rc, out, err, found = run_sampled([YADE_NOREMOTE, "-n", "-j1", "-x", SILO, *TINY, "--out", tmp_path / "case"])
    assert rc == 0, out[-2000:] + err[-2000:]
    assert (tmp_path / "case" / "meta.json").exists()
    assert yade_listeners(found) == set() and found == set(), found


def test_the_runners_start_yade_through_yade_noremote():
    sys.path.insert(0, str(REPO / "yade_scripts"))
    import case_io
    import sweep
    assert case_io.yade_command() == [case_io.YADE_NOREMOTE] or os.environ.get("SILO_YADE")
    args = sweep.parser().parse_args(["run", "t.table", "--out", "o"])
    assert args.yade.split() == case_io.yade_command()
    makefile = (REPO / "Makefile").read_text()
    assert "YADE       ?= yade_scripts/yade-noremote" in makefile


@pytest.mark.slow
def test_local_sweep_and_its_dask_workers_start_no_yade_listener(tmp_path):
    table = tmp_path / "t.table"
    table.write_text("description cstar particles t_max seed\nq1 0 60 0.05 1\n")
    rc, out, err, found = run_sampled([sys.executable, REPO / "yade_scripts" / "sweep.py", "run", table,
                                       "--out", tmp_path / "out", "--workers", 1])
    assert rc == 0, out[-2000:] + err[-2000:]
    assert (tmp_path / "out" / "q1" / "meta.json").exists()
    assert yade_listeners(found) == set(), found
    # the dask scheduler, nanny, worker and their HTTP servers: loopback only
    assert found and all(ip == "127.0.0.1" for _, _, ip, _ in found), found


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("mpiexec") is None, reason="mpiexec is not installed")
def test_the_mpi_runner_starts_no_listener_from_yade(tmp_path):
    args = ["--particles", 200, "--seed", 2, "--steps", 20, "--chunk", 10]
    silo_mpi = REPO / "yade_scripts" / "silo_mpi.py"
    rc, out, err, _ = run_sampled([YADE_NOREMOTE, "-j1", "-x", silo_mpi, *args, "--prepare"])
    assert rc == 0, err[-2000:]
    rc, out, err, found = run_sampled(
        ["mpiexec", "--oversubscribe", "-n", "3", YADE_NOREMOTE, "-n", "-j1", "-x", silo_mpi, *args],
        env={"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"})
    assert rc == 0, out[-2000:] + err[-2000:]
    # Open MPI's own daemon (prted/orted) may listen for its ranks; no YADE rank does
    assert {s for s in yade_listeners(found) if s[0] not in ("prted", "orted", "mpiexec")} == set(), found
