"""sweep.py under interrupts and a hostile environment: Ctrl-C during a sweep, stale records
(made by other scene code), an --out that is a file or read-only. The cases run a stub in
place of YADE (--yade), so no DEM runs here."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO

import case_io
import sweep
import sweep_table

SWEEP = REPO / "yade_scripts" / "sweep.py"
TABLE = "description cstar particles t_max\nmid-a 0 30 0.3\nmid-b 0 31 0.3\n"


def _run(*args, **kw):
    return subprocess.run([sys.executable, str(SWEEP), *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=300, **kw)


@pytest.fixture
def table(tmp_path):
    path = tmp_path / "t.table"
    path.write_text(TABLE)
    return path


@pytest.mark.slow
def test_ctrl_c_ends_a_sweep_with_one_line_per_running_case(tmp_path, table):
    stub = tmp_path / "slow-yade"
    stub.write_text(f"#!{sys.executable}\nimport sys, time\nprint('stub run', sys.argv[-1], flush=True)\n"
                    "time.sleep(120)\n")
    stub.chmod(0o755)
    out = tmp_path / "out"
    (out / "logs").mkdir(parents=True)
    (out / "logs" / "mid-b.log").write_text("a log of an earlier run\n")
    proc = subprocess.Popen([sys.executable, str(SWEEP), "run", str(table), "--out", str(out), "--workers", "2",
                             "--yade", str(stub)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True,
                            # a runner started in the background (sh's `&`) inherits SIGINT ignored; a terminal's does not
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        running = set()
        for line in proc.stdout:
            if " running on " in line:
                running.add(line.split("] ", 1)[1].split()[0])
            if running == {"mid-a", "mid-b"}:
                break
        assert running == {"mid-a", "mid-b"}
        time.sleep(1.0)                                     # the stubs have started writing their logs
        os.killpg(proc.pid, signal.SIGINT)                  # Ctrl-C in a terminal: the whole group
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert "Traceback" not in stderr, stderr
    assert sorted(ln.split()[2] for ln in lines if ln.startswith("sweep.py: interrupted ")) == ["mid-a", "mid-b"]
    assert len(lines) <= 3, stderr                          # one per running case, one summary
    status = _run("status", table, "--out", out)
    rows = {ln.split()[0]: ln.split(None, 2)[1:] for ln in status.stdout.splitlines() if ln.startswith("mid-")}
    assert rows["mid-a"] == ["interrupted", "see logs/mid-a.log"]
    assert rows["mid-b"] == ["interrupted", "see logs/mid-b.log"]
    log = (out / "logs" / "mid-b.log").read_text()
    assert "stub run" in log and "earlier run" not in log     # its own log, of this run
    assert not list(out.glob(".tmp-*"))


def _complete_record(folder, inputs, scripts, **extra):
    folder.mkdir(parents=True)
    (folder / "meta.json").write_text(json.dumps({"status": "complete", "inputs": inputs, "outcome": "empty",
                                                  "T_d_s": 1.0, "wall_s": 1, "scripts_sha256": scripts, **extra}))


def test_stale_records_are_flagged_and_kept_only_with_accept_stale(tmp_path, table):
    out = tmp_path / "out"
    cases = {c.desc: c for c in sweep_table.load(table)}
    # mid-a was made under today's physics version, mid-b under an older one; the scripts' bytes do not decide
    _complete_record(out / "mid-a", cases["mid-a"].inputs, {"silo.py": "0" * 64},
                     physics_version=case_io.PHYSICS_VERSION)
    _complete_record(out / "mid-b", cases["mid-b"].inputs, {"silo.py": "0" * 64},
                     physics_version=case_io.PHYSICS_VERSION - 1)
    status = _run("status", table, "--out", out)
    rows = {ln.split()[0]: ln.split()[1] for ln in status.stdout.splitlines() if ln.startswith("mid-")}
    assert rows == {"mid-a": "complete", "mid-b": "stale"}
    assert f"made under physics version {case_io.PHYSICS_VERSION - 1}" in next(
        ln for ln in status.stdout.splitlines() if ln.startswith("mid-b"))
    refused = _run("run", table, "--out", out, "--workers", 1)
    assert refused.returncode == 2 and "stale" in refused.stderr and "mid-b" in refused.stderr
    assert "--accept-stale" in refused.stderr
    kept = _run("run", table, "--out", out, "--workers", 1, "--accept-stale")
    assert kept.returncode == 0 and "2 already complete, 0 to run" in kept.stdout


def test_out_that_is_a_file_is_refused_in_one_line(tmp_path, table):
    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "sub"):
        proc = _run("run", table, "--out", out, "--workers", 1)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and str(out) in proc.stderr


def test_read_only_out_is_refused_in_one_line(tmp_path, table):
    ro = tmp_path / "ro"
    ro.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here (needs root)")
    try:
        proc = _run("run", table, "--out", ro / "records", "--workers", 1)
    finally:
        subprocess.run(["umount", str(ro)])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"sweep.py: error: --out {ro / 'records'}: cannot write there (Read-only file " \
                                  "system): give a writable --out"


def test_status_tells_a_running_case_from_an_abandoned_folder(tmp_path, table):
    """A case folder whose silo lock is flocked by a live process reads "in progress" with that
    pid; the same folder once the lock is free (its run died) reads "abandoned"."""
    import fcntl
    out = tmp_path / "out"
    for desc in ("mid-a", "mid-b"):
        case = out / f".tmp-0000-{desc}-1234" / desc
        case.mkdir(parents=True)
        (case / ".silo.lock").write_text(f"{os.getpid() if desc == 'mid-a' else 99999} vm\n")
    fd = os.open(out / ".tmp-0000-mid-a-1234" / "mid-a" / ".silo.lock", os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        status = _run("status", table, "--out", out)
    finally:
        os.close(fd)
    rows = {ln.split()[0]: ln.split(None, 1)[1] for ln in status.stdout.splitlines()}
    assert rows["mid-a"].split()[:3] == ["in", "progress", "pid"] and str(os.getpid()) in rows["mid-a"]
    assert rows["mid-b"].startswith("abandoned")
    asides = {k: v for k, v in rows.items() if k.startswith("(")}
    assert sorted(v.split()[0] for v in asides.values()) == ["being", "left"]


def test_status_piped_into_a_reader_that_stops_early_prints_no_traceback(tmp_path):
    long_table = tmp_path / "long.table"
    long_table.write_text("description cstar\n" + "".join(f"case-{i} 0\n" for i in range(3000)))
    proc = subprocess.run(f"{sys.executable} {SWEEP} status {long_table} --out {tmp_path / 'out'} | head -1",
                          shell=True, capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.stdout.startswith("case-0") and "Traceback" not in proc.stderr, proc.stderr


def test_status_summary_counts_states_and_prices_what_is_left():
    """The summary line counts each state and prices the cases not complete at the median recorded CPU."""
    import collections
    states = collections.Counter({"complete": 3, "missing": 4, "failed": 1})
    line = sweep.status_summary(states, [600.0, 900.0, 1800.0])
    assert line == "8 cases: 3 complete, 1 failed, 4 missing; about 1.2 CPU-h left at the median case's 15 min of CPU"
    assert sweep.status_summary(collections.Counter({"missing": 2}), []).endswith("unknown until a case is complete")
    assert sweep.status_summary(collections.Counter({"complete": 2}), [60.0, 60.0]) == "2 cases: 2 complete"
    # stale records are kept by a campaign's runs: not work left, but priced as a forced rerun
    line = sweep.status_summary(collections.Counter({"stale": 2, "missing": 1}), [1800.0, 1800.0])
    assert line == ("3 cases: 1 missing, 2 stale; about 0.5 CPU-h left at the median case's 30 min of CPU "
                    "(and 1.0 CPU-h to rerun the 2 kept as they are with --force)")
    assert sweep.status_summary(collections.Counter({"stale": 1}), [360.0]) == (
        "1 cases: 1 stale; nothing left to run (and 0.1 CPU-h to rerun the 1 kept as they are with --force)")


def test_status_prices_a_case_left_at_its_cells_recorded_cpu(tmp_path):
    """A case not yet run costs what its cell's records cost (an arching cell is cheap, an emptying one not),
    not the median over the whole table; a case whose cell has no record falls back to that median."""
    import collections
    for desc, cpu in (("VW-K6-c0.75-s1", 3600.0), ("VD-K40-c0.75-s1", 360.0), ("VD-K40-c0.75-s2", 720.0),
                      ("VD-K40-c0.75-s3", 1080.0)):
        (tmp_path / desc).mkdir()
        (tmp_path / desc / "meta.json").write_text(json.dumps({"status": "complete", "cpu_s": cpu}))
    (tmp_path / ".tmp-x-VW-K6-c0.75-s9-1").mkdir()            # a temp folder is no record
    (tmp_path / ".tmp-x-VW-K6-c0.75-s9-1" / "meta.json").write_text(json.dumps({"status": "complete", "cpu_s": 1}))
    for desc, text in (("VW-K6-c0.75-s7", json.dumps({"status": "running", "cpu_s": 5})), ("VW-K6-c0.75-s8", "{")):
        (tmp_path / desc).mkdir()                                 # neither a running case nor a corrupt meta counts
        (tmp_path / desc / "meta.json").write_text(text)
    assert sweep.cell_of("VW-K6-c0.75-s12") == "VW-K6-c0.75" and sweep.cell_of("VW-K14-c0.75-s3-x") == "VW-K14-c0.75-s3-x"
    priced = sweep.cell_cpu(tmp_path)
    assert priced == {"VW-K6-c0.75": 3600.0, "VD-K40-c0.75": 720.0}
    states = collections.Counter({"complete": 2, "missing": 3})
    left = [priced.get(sweep.cell_of(d)) for d in ("VW-K6-c0.75-s2", "VD-K40-c0.75-s4", "SW-K2-c0.75-s2")]
    line = sweep.status_summary(states, [360.0, 1800.0], left)
    # 3600 + 720 + the median 1800 = 6120 s
    assert line == ("5 cases: 2 complete, 3 missing; about 1.7 CPU-h left (2 of 3 cases priced at their cell's "
                    "recorded CPU, the others at the median case's 30 min)")
    # every case left priced by its cell: no complete case of the table is needed
    line = sweep.status_summary(collections.Counter({"missing": 1}), [], [3600.0])
    assert line == "1 cases: 1 missing; about 1.0 CPU-h left (1 of 1 cases priced at their cell's recorded CPU)"


def test_progress_eta_prices_cases_at_their_cells_records_before_any_case_ends():
    """The runner's ETA is known from the start when the cells have records, and after that counts each
    case at its own cell's cost; with no record and no case ended it is '?'."""
    import io
    stream = io.StringIO()
    prog = sweep.Progress(["a-s2", "a-s3", "b-s2"], lambda: 2, {"a-s2": 3600.0, "a-s3": 3600.0}, stream=stream)
    assert prog.eta() == "1:30:00"                       # b-s2 at the median prior: 3 x 3600 s on 2 workers
    prog.finished({"case": "b-s2", "status": "complete", "wall_s": 600.0, "host": "h"})
    assert prog.eta() == "1:00:00"                       # the two a-cases left, 3600 s each, on 2 workers
    assert "done 1/3" in stream.getvalue()
    assert sweep.Progress(["c-s1"], lambda: 2, stream=stream).eta() == "?"


def test_status_bounds_a_table_none_of_whose_cells_has_a_record(tmp_path):
    """No complete case and no priced cell: each case left is bounded by its t_max at its design's recorded
    CPU per simulated second (a fast path, K > 1 or a softer stiffness, at the full path's dearer rate)."""
    import collections
    for folder, desc, law, walls, cpu, fill, sim in (("a", "x1", "viscel-cap", True, 1100.0, 100.0, 10.0),
                                                    ("a", "x2", "viscel-cap", True, 2100.0, 100.0, 10.0),
                                                    ("b", "y1", "hertz", False, 150.0, 50.0, 1.0)):
        (tmp_path / folder / desc).mkdir(parents=True)
        inputs = {"contact_law": law, "wall_bridges": {"model": "m"} if walls else None}
        (tmp_path / folder / desc / "meta.json").write_text(json.dumps(
            {"status": "complete", "cpu_s": cpu, "fill_cpu_s": fill, "sim_end_s": sim, "inputs": inputs}))
    rates = sweep.design_rates(tmp_path)
    assert rates == {("viscel-cap", True, 1, 1.0): (200.0, 100.0), ("hertz", False, 1, 1.0): (100.0, 50.0)}
    assert sweep.design_key({"contact_law": "viscel-cap", "wall_bridges": {"every_steps": 5}, "e_scale": 0.25}) == (
        "viscel-cap", True, 5, 0.25)
    line = sweep.status_summary(collections.Counter({"missing": 2}), [], [None, None], [100.0 + 200.0 * 40, 3600.0])
    assert line == ("2 cases: 2 missing; at most about 3.2 CPU-h left (no case priced yet: each at its t_max and "
                    "its design's recorded CPU per simulated s, plus a fill)")
    assert sweep.status_summary(collections.Counter({"missing": 2}), [], [None, None], [3600.0, None]).endswith(
        "unknown until a case is complete")
