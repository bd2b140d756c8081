"""silo.py's sensitivity overrides, snapshots and VTK options in plain Python (no YADE):
validation messages, what the inputs record, and the snapshots.npz writer."""
import argparse

import numpy as np
import pytest

import params
from scene.files import write_npz
from scene.measures import LeavingClock, Snapshots
from scene.options import OPTIONS, options_in_effect, validate
from scene.spec import resolve, run_inputs
from scene.record import prepare_out


def opts(tmp_path, **given):
    """A validated option set as the command line would make it (defaults from OPTIONS)."""
    values = {name: default for name, _, default, _ in OPTIONS}
    values.update(given)
    o = argparse.Namespace(**values, out=str(tmp_path / "case"), force=False)
    validate(o)
    return o


def test_no_override_leaves_the_inputs_of_older_records(tmp_path):
    inputs = run_inputs(opts(tmp_path, cstar=0.0))
    assert "overrides" not in inputs
    assert inputs["friction"]["mu_st"] == pytest.approx(params.mu_st(0.0))
    assert inputs["friction"]["phi_w_deg"] == pytest.approx(params.phi_w_deg(0.0))
    assert inputs["contact_params"]["betan"] == params.HC
    assert inputs["dt_s"] == params.DT == 4e-5


def test_overrides_are_recorded_where_the_physics_is(tmp_path):
    inputs = run_inputs(opts(tmp_path, cstar=0.0, mu=0.05, phi_w=10.0, betan=0.3))
    assert inputs["friction"]["mu_st"] == 0.05 and inputs["friction"]["phi_w_deg"] == 10.0
    assert inputs["contact_params"]["betan"] == inputs["contact_params"]["betas"] == 0.3
    assert inputs["overrides"] == ["mu_st", "phi_w_deg", "betan"]


def test_wet_fill_provenance_says_after_fill(tmp_path):
    inputs = run_inputs(opts(tmp_path, cstar=0.5))
    assert inputs["contact_law"] == "scholtes" and inputs["fill"]["bridges"] == "after-fill"


@pytest.mark.parametrize("given, message", [
    ({"mu": 3.0}, "--mu must be in [0.0, 2.0], got 3.0"),
    ({"phi_w": -1.0}, "--phi-w must be in [0.0, 60.0], got -1.0"),
    ({"betan": 1.0}, "--betan must be in [0.0, 0.95], got 1.0"),
    ({"betan": 0.2, "law": "viscel"}, "--betan is the Hertz-Mindlin damping ratio: not for --law viscel"),
    ({"vtk_every": 0.0}, f"--vtk-every must be in [{params.DT}, 1000.0], got 0.0"),
])
def test_bad_overrides_are_refused_naming_the_option(tmp_path, given, message):
    with pytest.raises(ValueError) as err:
        opts(tmp_path, cstar=0.0, **given)
    assert message in str(err.value)


def test_vtk_folder_under_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="is a file"):
        opts(tmp_path, cstar=0.0, vtk=str(tmp_path / "f" / "vtk"))


def test_snapshots_frames_profile_and_reproducible_file(tmp_path):
    snaps = Snapshots(resolve(opts(tmp_path, cstar=0.0)))
    rng = np.random.default_rng(0)
    n = 400
    pos = np.column_stack([rng.uniform(-0.03, 0.03, n), rng.uniform(-0.03, 0.03, n), rng.uniform(0.0, 0.2, n)])
    rad = np.full(n, 0.0035)
    vel = np.zeros((n, 3))
    vel[:, 2] = -0.1
    for k, frac in enumerate([0.0, 0.1, 0.3, 0.31, 0.32, 0.33, 0.34, 0.35, 0.6, 0.8]):
        snaps(0.01 * k, frac, pos, rad, vel)
    snaps.frame("end", 0.1, 1.0, pos[:0], rad[:0], vel[:0])
    a = snaps.arrays()
    assert list(a["frame_names"]) == ["opened", "25 % discharged", "50 % discharged", "75 % discharged", "end"]
    assert list(a["frame_t_s"]) == pytest.approx([0.0, 0.02, 0.08, 0.09, 0.1])
    in_slice = np.abs(pos[:, 1]) < params.SNAPSHOT_SLICE
    assert a["frame0"].shape == (int(in_slice.sum()), 6) and a["frame4"].shape == (0, 6)
    assert len(a["profile_t_s"]) == params.PROFILE_FRAMES       # 5 frames from the 25 % one
    seen = a["profile_count"] > 0
    assert seen.any() and np.allclose(a["profile_vz_m_s"][seen], -0.1)
    assert np.isnan(a["profile_vz_m_s"][~seen]).all()
    p1, p2 = tmp_path / "a.npz", tmp_path / "b.npz"
    write_npz(str(p1), a)
    write_npz(str(p2), a)
    assert p1.read_bytes() == p2.read_bytes()                   # fixed zip dates: same arrays, same bytes
    back = np.load(p1)
    assert np.array_equal(back["frame0"], a["frame0"]) and str(back["hopper"]) == "pyramid"


def clock_after(frames, n0):
    """A LeavingClock fed (t, n_in, erased) frames."""
    clock = LeavingClock(n0)
    for t, n_in, erased in frames:
        clock.update(t, n_in, erased)
    return clock


def test_a_sphere_held_under_the_outlet_has_left_when_it_crossed_the_plane():
    # it crosses z = 0 at 0.3 s and hangs there on a bridge: never erased, still the silo's last exit
    clock = clock_after([(0.1, 100, 0), (0.2, 100, 0), (0.3, 99, 0), (0.4, 99, 0), (2.0, 99, 0)], 100)
    assert clock.t_crossed_s == 0.3 and clock.t_erased_s == 0.0 and clock.t_last_s == 0.3


def test_a_sphere_flickering_across_the_outlet_plane_leaves_once():
    clock = clock_after([(0.1, 99, 0), (0.2, 100, 0), (0.3, 99, 0), (0.4, 100, 0), (0.5, 99, 0)], 100)
    assert clock.t_last_s == 0.1


def test_a_trickle_restarting_after_a_pause_moves_the_clock():
    # the VW K14-c0.75-s3 rerun: 358 spheres still from 6.16 s, then 357 at 10.01 s, 325 at 10.51 s, none erased
    frames = [(6.16, 358, 0), (8.0, 358, 0), (10.01, 357, 0), (10.3, 352, 0), (10.51, 325, 0)]
    assert clock_after(frames, 359).t_last_s == 10.51


def test_an_erasure_after_the_last_crossing_is_the_last_exit():
    clock = clock_after([(0.1, 50, 0), (0.25, 50, 3)], 60)
    assert clock.t_crossed_s == 0.1 and clock.t_last_s == 0.25


def test_a_record_differing_only_in_a_provenance_sentence_is_kept_not_refused(tmp_path):
    import json
    o = opts(tmp_path, cstar=0.5)
    inputs = json.loads(json.dumps(run_inputs(o)))
    old = json.loads(json.dumps(inputs))
    old["capillary"]["calibration"]["source"] = "an earlier wording of where the calibration came from"
    (tmp_path / "case").mkdir()
    (tmp_path / "case" / "meta.json").write_text(json.dumps({"status": "complete", "inputs": old}))
    assert prepare_out(o, inputs)["inputs"] == old                 # skipped as complete, nothing removed
    old["t_max_s"] = inputs["t_max_s"] + 1.0                              # a value: refused, naming only it
    (tmp_path / "case" / "meta.json").write_text(json.dumps({"status": "complete", "inputs": old}))
    with pytest.raises(ValueError, match=r"other inputs \(t_max_s: [0-9.]+ \(record\) -> [0-9.]+ \(this run\)\)"):
        prepare_out(o, inputs)


@pytest.mark.parametrize("given, message", [
    (dict(cstar=0.0, walls="wet"), "--walls wet: no bridge force at c* = 0"),
    (dict(cstar=0.5, walls="wet", force_factor=0.0), "--walls wet: no bridge force at --force-factor 0"),
    (dict(cstar=0.5, law="viscel-cap", walls="wet", force_factor=0.0), "--walls wet: no bridge force"),
    (dict(cstar=0.0, force_factor=14.0), "--force-factor 14: no liquid bridge at c* = 0"),
    (dict(cstar=0.0, vb=2e-9), "--vb 2e-09: no liquid bridge at c* = 0"),
    (dict(cstar=0.5, vib_freq=50.0), "--vib-freq 50: no vibration without --vib-gamma > 0"),
    (dict(cstar=0.5, law="scholtes", vb=2e-9), "--vb 2e-09: law scholtes has no bridge volume"),
    (dict(cstar=0.5, law="hertz-adhesion", vb=2e-9), "--vb 2e-09: law hertz-adhesion has no bridge volume"),
    (dict(cstar=0.0, vtk_every=0.1), "--vtk-every 0.1: no VTK output without --vtk DIR"),
])
def test_an_option_that_would_change_nothing_is_refused(tmp_path, given, message):
    with pytest.raises(ValueError, match="^" + message.replace("*", r"\*").replace("+", r"\+")):
        opts(tmp_path, **given)


def test_options_at_their_defaults_are_never_refused(tmp_path):
    o = opts(tmp_path, cstar=0.0, force_factor=params.CALIBRATION["bridge_force_factor"], vib_freq=30.0)
    assert options_in_effect(o)["force_factor"] == params.CALIBRATION["bridge_force_factor"]
    wet = options_in_effect(opts(tmp_path, cstar=0.5, walls="wet", vib_gamma=0.2, vib_freq=50.0))
    assert wet["walls"] == "wet" and wet["vib_freq"] == 50.0 and wet["law"] == params.default_law(0.5)
    assert "fill_cache" not in wet and set(wet) == {n for n, *_ in OPTIONS} - {"fill_cache"}


def test_a_bridge_volume_is_taken_where_a_bridge_has_one(tmp_path):
    for given in (dict(law="viscel-cap"), dict(law="scholtes", walls="wet"), dict(law="viscel")):
        o = opts(tmp_path, cstar=0.5, vb=2e-9, **given)
        assert options_in_effect(o)["vb"] == 2e-9
