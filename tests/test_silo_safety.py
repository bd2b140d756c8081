"""silo.py is safe to follow: a committed record is never overwritten without --force,
a rerun leaves no file of the old run, and bad options are refused with exit 2 and a
one-line message before any folder is made."""
import json
import os
import shutil

import pytest

from conftest import REPO, requires_yade

SILO = REPO / "yade_scripts" / "silo.py"
TINY = ("--cstar", 0, "--particles", 30, "--seed", 3, "--t-max", 2)

pytestmark = [requires_yade, pytest.mark.yade]


def snapshot(folder):
    """{name: bytes} of every file in folder (what 'nothing touched' compares)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def tiny_case(tmp_path_factory):
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("tiny") / "case"
    _run_yade(SILO, *TINY, "--out", out, timeout=300)
    return out


def error_line(proc):
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("silo.py: error:")]
    assert len(lines) == 1, proc.stderr[-2000:]
    return lines[0]


def test_other_inputs_are_refused_without_force(tiny_case, run_yade, tmp_path):
    case = tmp_path / "case"
    shutil.copytree(tiny_case, case)
    before = snapshot(case)
    proc = run_yade(SILO, *TINY[:-1], 3, "--out", case, check=False, timeout=120)
    assert proc.returncode == 2
    line = error_line(proc)
    assert "complete record made with other inputs" in line and "t_max_s: 2.0 (record) -> 3.0 (this run)" in line
    assert "--force" in line
    assert snapshot(case) == before


def test_force_replaces_and_removes_the_old_runs_files(tiny_case, run_yade, tmp_path):
    case = tmp_path / "case"
    shutil.copytree(tiny_case, case)
    (case / "wall_stress.csv").write_text("stale\n")
    (case / "record.csv.tmp").write_text("half-written\n")
    (case / "notes.txt").write_text("the user's own file\n")
    run_yade(SILO, *TINY[:-1], 0.02, "--out", case, "--force", timeout=300)
    meta = json.loads((case / "meta.json").read_text())
    assert meta["status"] == "complete" and meta["inputs"]["t_max_s"] == 0.02
    assert not (case / "record.csv.tmp").exists()
    # a 0.02 s discharge ends before the wall-stress window closes: the stale file is gone, not kept
    ws = case / "wall_stress.csv"
    assert not ws.exists() or ws.read_text() != "stale\n"
    assert (case / "notes.txt").read_text() == "the user's own file\n"     # only the run's files go


def test_same_inputs_are_skipped_untouched(tiny_case, run_yade):
    before = snapshot(tiny_case)
    proc = run_yade(SILO, *TINY, "--out", tiny_case, timeout=120)
    assert "complete with the same inputs, skipped" in proc.stdout
    assert snapshot(tiny_case) == before


def test_an_incomplete_case_is_rerun_from_scratch(run_yade, tmp_path):
    case = tmp_path / "case"
    case.mkdir()
    (case / "record.csv").write_text("t_s,h_m\n0,1\n")           # a killed run: no meta.json
    proc = run_yade(SILO, *TINY, "--out", case, timeout=300)
    assert json.loads((case / "meta.json").read_text())["status"] == "complete"
    # a closing line gives the outcome and names every file written
    done = [ln for ln in proc.stdout.splitlines() if ln.startswith("[silo] done case:")]
    assert len(done) == 1 and "T_d" in done[0] and f"wrote {case / 'record.csv'}" in done[0]
    assert str(case / "meta.json") in done[0]
    assert (case / "record.csv").read_text().startswith("t_s,h_m,mass_in_silo_kg,n_in_silo\n")


# the --out and option refusals (plain Python, no YADE launch): tests/test_silo_io.py


@pytest.mark.parametrize("cell, message", [
    ("abc", "name 'abc' is not defined"),
    ("wedge", "name 'wedge' is not defined"),
])
def test_bad_table_cell_exits_2_with_a_message(tmp_path, cell, message):
    import subprocess
    from conftest import YADE
    table = tmp_path / "t.table"
    table.write_text(f"description cstar particles hopper\nbadcase 0 30 {cell}\n")
    env = dict(os.environ, YADE_BATCH=f"{table}:2", OMP_NUM_THREADS="1")
    proc = subprocess.run([YADE, "-n", "-j1", "-x", str(SILO)], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=60, stdin=subprocess.DEVNULL)
    assert proc.returncode == 2
    assert message in proc.stderr and "quote strings" in proc.stderr
    assert not (REPO / "results" / "dem" / "badcase").exists()


def test_meta_records_every_option_that_took_effect(tiny_case, run_yade, tmp_path):
    """Two real runs that differ in one option differ in meta.json's options in exactly that one,
    and in the inputs where the physics is; an option that would change nothing is refused (exit 2)."""
    run_yade(SILO, *TINY, "--vib-gamma", 0.2, "--vib-freq", 50, "--out", tmp_path / "vib")
    plain = json.loads((tiny_case / "meta.json").read_text())
    vib = json.loads((tmp_path / "vib" / "meta.json").read_text())
    differ = {k for k in plain["options"] if plain["options"][k] != vib["options"][k]}
    assert differ == {"vib_gamma", "vib_freq"} and plain["options"]["law"] == vib["options"]["law"] == "hertz"
    assert "vibration" in vib["inputs"] and "vibration" not in plain["inputs"]
    refused = run_yade(SILO, *TINY, "--vib-freq", 50, "--out", tmp_path / "nothing", check=False)
    assert refused.returncode == 2 and not (tmp_path / "nothing").exists()
    assert "--vib-freq 50: no vibration without --vib-gamma > 0" in refused.stderr


def test_ctrl_c_during_the_discharge_prints_one_line_and_exits_130(tmp_path):
    import signal
    import subprocess
    import time
    from conftest import FILL_CACHE, YADE_NOREMOTE
    out = tmp_path / "case"
    proc = subprocess.Popen([YADE_NOREMOTE, "-n", "-j1", "-x", str(SILO), "--cstar", "0.5", "--force-factor", "40",
                             "--particles", "200", "--seed", "3", "--t-max", "100", "--stall-t", "100",
                             "--out", str(out)],          # it arches, and the stall window keeps it running
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            env=dict(os.environ, OMP_NUM_THREADS="1", SILO_FILL_CACHE=str(FILL_CACHE)),
                            # a test worker may ignore SIGINT, and a child inherits that: a terminal's Ctrl-C is not ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in proc.stdout:                  # wait for the discharge: the bed is filled
        if line.startswith("[silo] filled:"):
            break
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    rest, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [f"silo.py: interrupted: no record of this run written to {out} "
                                        "(no partial file is left)"], err
    assert not out.exists()
