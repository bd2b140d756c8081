"""The dask sweep runner yade_scripts/sweep.py.

Real YADE runs on the tiniest scene silo.py accepts (20 spheres, dt 4e-5 s,
0.05 s of discharge: about 4 s per case), a fake `yade` for the publish logic,
and table validation / Slurm job scripts without YADE or Slurm.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import REPO, YADE

import sweep
import sweep_slurm
import sweep_table

SWEEP = REPO / "yade_scripts" / "sweep.py"
HEADER = "description cstar particles seed t_max dt"
from conftest import requires_yade  # (skips only outside CI)


def tiny(desc, seed, cstar=0.0, particles=20):
    return f"{desc} {cstar} {particles} {seed} 0.05 4e-5"


def write_table(tmp_path, *rows, header=HEADER):
    path = tmp_path / "cases.table"
    path.write_text("# test table\n" + "\n".join([header, *rows]) + "\n")
    return path


# Timeouts are hang guards, not speed checks: generous, so a loaded machine (a DEM campaign on
# both cores) does not fail them.
HANG_S = 600


def run_sweep(*args, timeout=HANG_S, env=None):
    return subprocess.run([sys.executable, str(SWEEP), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO, stdin=subprocess.DEVNULL, env=env)


def assert_records(out, cases):
    """Every case complete exactly once under out/<case>, nothing else left but logs."""
    for case in cases:
        meta = json.loads((out / case / "meta.json").read_text())
        assert meta["status"] == "complete" and meta["case"] == case
        assert (out / case / "record.csv").exists() and (out / "logs" / f"{case}.log").exists()
        assert not list((out / case).glob("*.tmp"))
    assert sorted(p.name for p in out.iterdir()) == sorted([*cases, "logs"])


def silo_children():
    import psutil
    found = []
    for p in psutil.process_iter(["cmdline"]):
        cmd = p.info["cmdline"] or []
        if any(str(c).endswith("silo.py") for c in cmd):
            found.append(p)
    return found


# ----------------------------------------------------------------------------- real YADE
@requires_yade
@pytest.mark.yade
def test_local_cluster_runs_every_case_once(tmp_path):
    out = tmp_path / "out"
    table = write_table(tmp_path, tiny("a", 1), tiny("b", 2), tiny("c", 3, cstar=0.1))
    proc = run_sweep("run", table, "--out", out, "--workers", 2)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert_records(out, ["a", "b", "c"])
    assert "3 complete, 0 skipped, 0 failed" in proc.stdout and "ETA" in proc.stdout
    before = {c: (out / c / "meta.json").stat().st_mtime_ns for c in "abc"}
    again = run_sweep("run", table, "--out", out, "--workers", 2, timeout=HANG_S)
    assert again.returncode == 0 and "3 already complete, 0 to run" in again.stdout
    assert before == {c: (out / c / "meta.json").stat().st_mtime_ns for c in "abc"}
    status = run_sweep("status", table, "--out", out, timeout=HANG_S)
    assert status.stdout.count(" complete ") == 3


@requires_yade
@pytest.mark.yade
def test_killed_worker_case_is_rerun_elsewhere_exactly_once(tmp_path):
    import psutil
    from distributed import Client, LocalCluster
    out = tmp_path / "out"
    table = write_table(tmp_path, tiny("a", 1), tiny("b", 2), tiny("c", 3))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        runner = subprocess.Popen([sys.executable, str(SWEEP), "run", table, "--out", out,
                                   "--scheduler", cluster.scheduler_address],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
        victim = None
        deadline = time.time() + 30
        while victim is None and time.time() < deadline:
            for p in silo_children():
                with_parent = p.ppid() in pids and time.time() - p.create_time() > 1.0
                if with_parent and str(tmp_path) in " ".join(p.cmdline()):
                    victim = p
                    break
            time.sleep(0.1)
        assert victim is not None, "no yade case started on the cluster's workers"
        killed_case = next(c for c in victim.cmdline() if ".tmp-" in c).split("/")[-1]
        os.kill(victim.ppid(), signal.SIGKILL)          # the worker, in the middle of the case
        t_kill = time.time()
        stdout, stderr = runner.communicate(timeout=HANG_S)
    assert runner.returncode == 0, stdout + stderr
    assert not victim.is_running() or victim.status() == psutil.STATUS_ZOMBIE   # died with its worker
    assert not [p for p in silo_children() if str(tmp_path) in " ".join(p.cmdline())]
    assert_records(out, ["a", "b", "c"])
    report = json.loads(next((out / "logs").glob("sweep-*.json")).read_text())
    assert sorted(r["case"] for r in report["results"]) == ["a", "b", "c"]
    assert all(r["status"] == "complete" for r in report["results"])
    assert (out / killed_case / "meta.json").stat().st_mtime > t_kill   # rerun after the kill


@requires_yade
@pytest.mark.yade
def test_failing_case_is_named_and_others_complete(tmp_path):
    out = tmp_path / "out"
    # a case that passes validation but fails when it runs: its fill cache cannot be made
    (tmp_path / "blocker").write_text("a file where the fill cache folder should be\n")
    table = write_table(tmp_path, tiny("good", 1), tiny("broken", 2))
    table.write_text(table.read_text().replace("description", "description fill_cache", 1)
                     .replace("\ngood ", f"\ngood '{tmp_path / 'fills'}' ")
                     .replace("\nbroken ", f"\nbroken '{tmp_path / 'blocker' / 'fills'}' "))
    proc = run_sweep("run", table, "--out", out, "--workers", 2)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "FAILED broken: exit status 1" in proc.stderr
    assert "1 failed case(s): broken" in proc.stderr
    assert (out / "logs" / "broken.log").exists() and not (out / "broken").exists()
    assert_records(out, ["good"])
    assert "broken" in run_sweep("status", table, "--out", out, timeout=HANG_S).stdout


# ----------------------------------------------------------------------------- no YADE needed
@pytest.mark.parametrize("rows, header, message", [
    ((tiny("a", 1),), HEADER + " bogus_opt", "column 'bogus_opt' is not a silo.py option"),
    (("a 0 20 1 0.05 4e-5 wedge",), HEADER + " hopper",
     "case 'a' column 'hopper': 'wedge' is neither a number nor a quoted string"),
    ((tiny("a", 1, cstar=1.5),), HEADER, "case 'a': --cstar must be in [0.0, 1.0], got 1.5"),
    ((tiny("a", 1, particles=5),), HEADER, "case 'a': --particles must be in [20, 5440], got 5"),
    (("a 0 20",), HEADER, ":3: 3 cells for the 6 columns"),
    ((tiny("a", 1), tiny("a", 2)), HEADER, "description 'a' is given twice"),
    ((tiny("a", 1) + " 2",), HEADER + " threads", "column 'threads' is not allowed"),
    (("a 20",), "description particles", "required: --cstar"),
])
def test_bad_table_exits_2_before_any_cluster(tmp_path, rows, header, message):
    out = tmp_path / "out"
    t0 = time.time()
    proc = run_sweep("run", write_table(tmp_path, *rows, header=header), "--out", out, timeout=HANG_S)
    assert proc.returncode == 2 and message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "[sweep" not in proc.stdout
    assert not out.exists() and time.time() - t0 < 20


@pytest.mark.slow
def test_project_sweep_table_is_valid():
    cases = sweep_table.load(REPO / "yade_scripts" / "sweep.table")
    # the paper's dt is pinned: results/dem was made at 2e-5 s, silo.py's default is now 4e-5 s
    assert cases[0][1] == "cstar-0" and cases[0][2] == ["--cstar", "0.0", "--t-max", "60.0", "--dt", "2e-05"]


def test_equals_repeats_the_cell_above(tmp_path):
    cases = sweep_table.load(write_table(tmp_path, "a 0.1 'wedge'", "b = =", header="description cstar hopper"))
    assert cases[1][2] == ["--cstar", "0.1", "--hopper", "wedge"]


FAKE_YADE = """\
import json, os, sys, time
out = sys.argv[sys.argv.index("--out") + 1]
case = os.path.basename(out)
os.makedirs(out)
if os.environ.get("FAKE_FAIL"):
    sys.exit("fake yade: told to fail")
if os.environ.get("FAKE_RACE"):            # another attempt publishes the case meanwhile
    rival = os.path.join(os.path.dirname(os.path.dirname(out)), case)
    os.makedirs(rival)
    json.dump({"status": "complete", "by": "rival"}, open(os.path.join(rival, "meta.json"), "w"))
started = time.time()
time.sleep(float(os.environ.get("FAKE_SLEEP", "0")))
json.dump({"status": "complete", "by": "fake", "case": case, "started": started},
          open(os.path.join(out, "meta.json"), "w"))
"""


def fake_cfg(tmp_path):
    script = tmp_path / "fake_yade.py"
    script.write_text(textwrap.dedent(FAKE_YADE))
    out = tmp_path / "out"
    (out / "logs").mkdir(parents=True)
    return out, {"out": str(out), "sweep": "t", "topic": "t", "repo": str(REPO),
                 "yade": [sys.executable, str(script)]}


def test_publish_is_atomic_and_never_twice(tmp_path, monkeypatch):
    out, cfg = fake_cfg(tmp_path)
    assert sweep.run_case("a", [], cfg)["status"] == "complete"
    assert json.loads((out / "a" / "meta.json").read_text())["by"] == "fake"
    assert sweep.run_case("a", [], cfg)["status"] == "exists"          # already there: not rerun
    monkeypatch.setenv("FAKE_RACE", "1")
    assert sweep.run_case("b", [], cfg)["status"] == "exists"          # lost the rename race
    assert json.loads((out / "b" / "meta.json").read_text())["by"] == "rival"
    assert sorted(p.name for p in out.iterdir()) == ["a", "b", "logs"]  # no temp folder left


def test_the_quiet_worker_settings_reach_a_job_through_its_environment():
    """config_env's lines, read back by dask's own environment parser, give the settings the runner's local
    workers get from dask.config (so a Slurm job's workers are as quiet as local ones)."""
    dask = pytest.importorskip("dask")
    env = dict(line[len("export "):].split("=", 1) for line in sweep_slurm.config_env(sweep_slurm.QUIET_WORKERS))
    cfg = dask.config.collect(paths=[], env=env)
    for key, value in sweep_slurm.QUIET_WORKERS.items():
        assert dask.config.get(key, config=cfg) == value


def test_slurm_dry_run_job_script(tmp_path):
    pytest.importorskip("dask_jobqueue")
    proc = run_sweep("run", write_table(tmp_path, tiny("a", 1)), "--out", tmp_path / "out", "--slurm-dry-run",
                     "--slurm-cores", 3, "--slurm-memory", "6GB", "--slurm-walltime", "01:30:00",
                     "--slurm-queue", "short", "--slurm-account", "proj42", "--slurm-jobs", 2,
                     "--slurm-prologue", "module load yade", timeout=HANG_S)
    assert proc.returncode == 0, proc.stderr
    for text in ("#SBATCH -p short", "#SBATCH -A proj42", "#SBATCH --cpus-per-task=3", "#SBATCH --mem=6G",
                 "#SBATCH -t 01:30:00", "export OMP_NUM_THREADS=1", "export DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False",
                 "export DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL=1s", "module load yade", "--nthreads 1",
                 "--nworkers 3", "would submit 2 such job(s): 6 single-threaded workers for 1 cases"):
        assert text in proc.stdout
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_force_replaces_and_half_records_are_removed(tmp_path):
    out, cfg = fake_cfg(tmp_path)
    table = write_table(tmp_path, "a 0", "b 0", header="description cstar")
    inputs = sweep_table.load(table)[0].inputs              # what silo.py would record for row a
    (out / "a").mkdir()
    (out / "a" / "meta.json").write_text(json.dumps({"status": "complete", "by": "old", "inputs": inputs,
                                                     "physics_version": sweep.case_io.PHYSICS_VERSION}))   # today's physics
    (out / "b").mkdir()
    (out / "b" / "record.csv").write_text("t_s\n")            # a killed run's half record
    yade = " ".join(cfg["yade"])
    first = run_sweep("run", table, "--out", out, "--workers", 1, "--yade", yade)
    assert first.returncode == 0, first.stderr
    assert "1 already complete, 1 to run" in first.stdout and "b: incomplete folder" in first.stdout
    by = {c: json.loads((out / c / "meta.json").read_text())["by"] for c in "ab"}
    assert by == {"a": "old", "b": "fake"} and not (out / "b" / "record.csv").exists()
    forced = run_sweep("run", table, "--out", out, "--workers", 1, "--yade", yade, "--force")
    assert forced.returncode == 0 and "0 already complete, 2 to run" in forced.stdout
    assert json.loads((out / "a" / "meta.json").read_text())["by"] == "fake"
    assert sorted(p.name for p in out.iterdir()) == ["a", "b", "logs"]
    (out / "a" / "meta.json").write_text('{"status": "complete", "by": "kept"}')
    failed = run_sweep("run", table, "--out", out, "--workers", 1, "--yade", yade, "--force",
                       env=dict(os.environ, FAKE_FAIL="1"))
    assert failed.returncode == 1 and "2 failed case(s)" in failed.stderr and "told to fail" in failed.stderr
    assert "FAILED a: exit status 1" in failed.stderr and "FAILED b: exit status 1" in failed.stderr
    assert json.loads((out / "a" / "meta.json").read_text())["by"] == "kept"     # old record put back
    assert sorted(p.name for p in out.iterdir()) == ["a", "b", "logs"]


@pytest.mark.slow
def test_complete_record_with_other_inputs_needs_force(tmp_path):
    out, cfg = fake_cfg(tmp_path)
    table = write_table(tmp_path, "a 0.25", header="description cstar")
    inputs = sweep_table.load(table)[0].inputs
    assert inputs["n_particles"] == 3000 and inputs["friction"]["mu_st"] > 0.8
    (out / "a").mkdir()
    (out / "a" / "meta.json").write_text(json.dumps({"status": "complete", "by": "old",
                                                     "inputs": dict(inputs, seed=99)}))
    proc = run_sweep("run", table, "--out", out, "--yade", " ".join(cfg["yade"]), timeout=HANG_S)
    assert proc.returncode == 2 and "made with other inputs than the table's: a; give --force" in proc.stderr
    assert "other-inputs" in run_sweep("status", table, "--out", out, timeout=HANG_S).stdout
    forced = run_sweep("run", table, "--out", out, "--workers", 1, "--yade", " ".join(cfg["yade"]), "--force")
    assert forced.returncode == 0 and json.loads((out / "a" / "meta.json").read_text())["by"] == "fake"


def test_status_ends_with_its_summary_line_after_the_folders_set_aside(tmp_path, capsys):
    import argparse
    table = write_table(tmp_path, "a 0.75", header="description cstar")
    out = tmp_path / "out"
    (out / ".tmp-0123abcd-b-99887766" / "b").mkdir(parents=True)        # another table's interrupted case
    assert sweep.cmd_status(argparse.Namespace(table=str(table), out=str(out))) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("a ") and "missing" in lines[0]
    assert "(.tmp-0123abcd-b-99887766) left by an interrupted sweep" in lines[1]
    assert lines[-1] == "1 cases: 1 missing; CPU left unknown until a case is complete"


def test_a_record_that_differs_only_in_a_provenance_sentence_is_complete(tmp_path):
    table = write_table(tmp_path, "a 0.75", header="description cstar")
    inputs = sweep_table.load(table)[0].inputs
    assert "source" in inputs["capillary"]["calibration"]         # the sentence the rule must pass over
    old = json.loads(json.dumps(inputs))
    old["capillary"]["calibration"]["source"] = "an earlier wording of where K = 1 came from"
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "meta.json").write_text(json.dumps({"status": "complete", "inputs": old}))
    assert sweep.case_state(tmp_path / "a", inputs) == "complete"
    old["capillary"]["calibration"]["bridge_force_factor"] = 2.0   # a value, not prose: other inputs
    (tmp_path / "a" / "meta.json").write_text(json.dumps({"status": "complete", "inputs": old}))
    assert sweep.case_state(tmp_path / "a", inputs) == "other-inputs"


@pytest.mark.parametrize("priority", [None, 10])
def test_priority_puts_a_second_table_ahead_of_the_queued_cases(tmp_path, monkeypatch, priority):
    """Two tables on one shared single-threaded scheduler: a second table submitted while the first runs
    waits behind the first's queued cases, unless it is given a higher --priority; then its cases start
    next (the running case is not stopped)."""
    distributed = pytest.importorskip("distributed")
    import dask
    out, cfg = fake_cfg(tmp_path)
    yade = " ".join(cfg["yade"])
    first = write_table(tmp_path, *(f"a{k} 0" for k in range(1, 7)), header="description cstar")
    second = tmp_path / "second.table"
    second.write_text("description cstar\nb1 0\nb2 0\n")
    monkeypatch.setenv("FAKE_SLEEP", "3")                 # the worker's cases (its env is this one)
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}), \
            distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None,
                                     scheduler_port=0) as cluster:
        addr = cluster.scheduler_address
        a = subprocess.Popen([sys.executable, str(SWEEP), "run", str(first), "--out", str(out), "--scheduler", addr,
                              "--yade", yade], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.time() + HANG_S
            while not list(out.glob(".tmp-*-a1-*")) and time.time() < deadline:    # a1 is running
                time.sleep(0.05)
            args = ["--priority", priority] if priority is not None else []
            b = run_sweep("run", second, "--out", out, "--scheduler", addr, "--yade", yade, *args)
            assert b.returncode == 0, b.stderr
            assert a.wait(timeout=HANG_S) == 0, a.stderr.read()
        finally:
            if a.poll() is None:
                a.kill()
    cases = [f"a{k}" for k in range(1, 7)] + ["b1", "b2"]
    start = {c: json.loads((out / c / "meta.json").read_text())["started"] for c in cases}
    order = sorted(start, key=start.get)
    if priority is None:
        assert order[-2:] == ["b1", "b2"]                   # behind every case of the first table
    else:
        assert max(start["b1"], start["b2"]) < start["a6"]  # ahead of the first table's queued cases
        assert order[0] == "a1"


def test_the_function_a_worker_runs_names_no_module_of_this_folder():
    """A Slurm worker unpickles run_case by value (sweep.py is __main__) and has no yade_scripts/ on its path,
    so run_case and the sweep.py functions it calls may name only the standard library: not sweep_table,
    sweep_slurm or case_io (a split that moved a worker-side helper out broke every Slurm case)."""
    import ast
    tree = ast.parse(SWEEP.read_text())
    local = {a.asname or a.name for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))
             for a in n.names if (getattr(n, "module", None) or a.name).split(".")[0] in
             ("sweep_table", "sweep_slurm", "case_io")}
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    seen, todo, used = set(), ["run_case"], set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        names = {x.id for x in ast.walk(funcs[name]) if isinstance(x, ast.Name)}
        used |= names
        todo += [x for x in names if x in funcs]
    assert "_stamp_slurm_job" in seen and local >= {"case_io", "load"}
    assert not used & local, sorted(used & local)
