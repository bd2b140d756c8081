"""The scene-physics version: today's code reproduces its golden runs (yade_scripts/physics_golden.json),
the comparison catches a change, and every committed record is current or stale for a stated reason."""
import copy
import glob
import json
import subprocess
import sys

import pytest

from conftest import REPO, requires_yade

import case_io
import physics_golden

GOLDEN = json.loads((REPO / "yade_scripts" / "physics_golden.json").read_text())


@requires_yade
@pytest.mark.yade
@pytest.mark.slow
def test_todays_code_reproduces_the_golden_runs_of_its_physics_version():
    """Fails when a code change alters what a run computes: then bump case_io.PHYSICS_VERSION on purpose
    and rerecord (physics_golden.py record --force). About 35 s of CPU."""
    assert GOLDEN["physics_version"] == case_io.PHYSICS_VERSION
    proc = subprocess.run([sys.executable, str(REPO / "yade_scripts" / "physics_golden.py"), "check"],
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count(" same") == len(physics_golden.CASES)


def test_the_comparison_sees_a_change_beyond_the_printed_digits():
    want = GOLDEN["cases"]["dry-hertz"]
    assert physics_golden.difference(copy.deepcopy(want), want) is None
    nudged = copy.deepcopy(want)
    nudged["record"][3][1] += 0.5e-6                     # below record.csv's last printed digit: the same
    assert physics_golden.difference(nudged, want) is None
    nudged["record"][3][1] += 2e-6
    assert physics_golden.difference(nudged, want).startswith("record row 3")
    moved = copy.deepcopy(want)
    moved["snapshots"][1][0][2] += 1e-5
    assert physics_golden.difference(moved, want) == "last snapshot differs by up to 1e-05"
    higher = dict(want, h_bed_m=want["h_bed_m"] * (1 + 1e-8))
    assert physics_golden.difference(higher, want).startswith("h_bed_m")
    assert physics_golden.difference({"not_run": "--walls: unknown option"}, want) == "not run: --walls: unknown option"


def test_a_replay_verdict_needs_the_dry_case_and_names_the_first_difference():
    same = {name: None for name, _ in physics_golden.CASES}
    assert physics_golden.verdict(same)[0] == case_io.PHYSICS_VERSION
    older = dict(same, **{"viscel-cap-wet-walls": "not run: unrecognized arguments: --walls"})
    version, evidence = physics_golden.verdict(older)
    assert version == case_io.PHYSICS_VERSION and "viscel-cap-wet-walls not supported" in evidence
    changed = dict(same, scholtes="h_bed_m 0.05 against 0.0506")
    assert physics_golden.verdict(changed) == (None, "its golden run scholtes differs from physics version "
                                                     f"{case_io.PHYSICS_VERSION}'s (h_bed_m 0.05 against 0.0506)")
    assert physics_golden.verdict(dict(same, **{"dry-hertz": "not run: exit 1"}))[0] is None


def test_every_committed_record_is_current_or_stale_for_a_stated_reason():
    history = case_io.physics_history()
    reasons = {}
    for path in glob.glob(str(REPO / "results" / "**" / "meta.json"), recursive=True):
        meta = json.loads(open(path).read())
        if not isinstance(meta.get("scripts_sha256"), dict) or "silo.py" not in meta["scripts_sha256"]:
            continue                                  # not a silo record (shear tests, summaries)
        why = case_io.staleness(meta, history)
        if why is not None:
            assert why.startswith("stale: ") and "never replayed" not in why, (path, why)
            reasons[why] = reasons.get(why, 0) + 1
    assert all(len(why) < 400 for why in reasons)


def test_the_analysis_uses_records_stale_for_a_stated_reason_and_names_those_never_dated():
    from types import SimpleNamespace
    from analysis.core import records
    old_scene = {"silo.py": "a", "params.py": "b"}
    history = {case_io._scene_key(old_scene): {"physics_version": None, "evidence": "golden run dry-hertz differs"}}
    recs = [SimpleNamespace(case="now", meta={"physics_version": case_io.PHYSICS_VERSION}),
            SimpleNamespace(case="dated", meta={"scripts_sha256": old_scene}),
            SimpleNamespace(case="undated", meta={"scripts_sha256": {"silo.py": "z"}}),
            SimpleNamespace(case="synthetic", meta={"synthetic": True})]
    stale = records.stale_records(recs, history)
    assert [(case, known) for case, _, known in stale] == [("dated", True), ("undated", False)]
    assert stale[0][1] == "stale: golden run dry-hertz differs"


def test_summaries_are_committed_at_six_digits_so_a_rerun_elsewhere_rewrites_nothing(tmp_path):
    from analysis.core import output
    a = {"rmse_m": 0.00844368942454459, "n": 5, "x": [1.0 / 3, None, "s"]}
    b = {"rmse_m": 0.008443689424543011, "n": 5, "x": [1.0 / 3 * (1 + 1e-13), None, "s"]}   # summation noise
    output.write_json(tmp_path / "a.json", a)
    output.write_json(tmp_path / "b.json", b)
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    assert json.loads((tmp_path / "a.json").read_text()) == {"rmse_m": 0.00844369, "n": 5, "x": [0.333333, None, "s"]}
