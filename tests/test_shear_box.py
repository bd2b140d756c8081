"""Virtual direct shear test (yade_scripts/shear_box.py, calibration.py): real YADE on a tiny box, the Mohr-Coulomb fit, bad options."""
import csv
import json
import math

import numpy as np
import pytest

from conftest import REPO, requires_yade

import calibration  # (plain python: numpy/scipy)

SHEAR_BOX = REPO / "yade_scripts" / "shear_box.py"
TINY = ["--box-mm", 40, "--height-mm", 30, "--travel-mm", 5]   # ~160 spheres, ~10 s each


@pytest.fixture(scope="module")
def tiny_pair(tmp_path_factory):
    """The same tiny c* = 1 sample sheared under 1 kg without bridges and with strong ones (factor 300,
    independent of the calibration chosen in params.py so the test checks the mechanism)."""
    from conftest import _run_yade
    base = tmp_path_factory.mktemp("shear")
    out = {}
    for name, extra in (("no_bridge", ["--force-factor", 0]), ("bridge", ["--force-factor", 300])):
        _run_yade(SHEAR_BOX, "--out", base / name, "--cstar", 1, "--load-kg", 1, *TINY, *extra, timeout=300)
        out[name] = (json.loads((base / name / "meta.json").read_text()),
                     list(csv.DictReader(open(base / name / "shear.csv"))))
    return out


@requires_yade
@pytest.mark.yade
def test_bridges_raise_the_peak_shear_stress(tiny_pair):
    (dry, _), (wet, _) = tiny_pair["no_bridge"], tiny_pair["bridge"]
    assert dry["physics"]["capillary"]["surface_tension_N_m"] == 0.0          # Scholtes law, K = 0
    assert wet["physics"]["capillary"]["surface_tension_N_m"] == pytest.approx(300 * 0.0725)
    assert wet["physics"]["capillary"]["model"].startswith("YADE Scholtes liquid bridge")
    # same friction (mu_st at c* = 1), same packing seed: only the bridge differs.
    # Under 6 kPa a cohesion of several kPa must show as a clearly higher peak.
    assert wet["tau_peak_Pa"] > 1.3 * dry["tau_peak_Pa"], (wet["tau_peak_Pa"], dry["tau_peak_Pa"])
    # and a frictional-only sample has tau/sigma of a granular friction angle (20-50 deg)
    ratio = dry["tau_peak_Pa"] / dry["sigma_n_at_peak_Pa"]
    assert math.tan(math.radians(20)) < ratio < math.tan(math.radians(50)), ratio


@requires_yade
@pytest.mark.yade
def test_record_is_consistent_with_the_machine(tiny_pair):
    meta, rows = tiny_pair["no_bridge"]
    L = 0.040
    assert meta["status"] == "complete" and meta["box_m"] == pytest.approx(L)
    assert meta["sigma_n_nominal_Pa"] == pytest.approx(1.0 * 9.81 / L ** 2)
    disp = np.array([float(r["disp_m"]) for r in rows])
    assert np.all(np.diff(disp) > 0) and disp[-1] >= 0.005 - 1e-4
    # the dead-load plate carries the load: its mean contact force matches F_n within 15 %
    sigma = np.array([float(r["sigma_n_Pa"]) for r in rows])
    plate = np.array([float(r["sigma_plate_Pa"]) for r in rows])
    assert abs(plate.mean() / sigma.mean() - 1.0) < 0.15
    assert 0.0 < meta["z_split_m"] < meta["h_consolidated_m"]
    assert meta["tau_residual_Pa"] <= meta["tau_peak_Pa"] * 1.05


BAD_OPTIONS = [
    (("--cstar", 1.5, "--load-kg", 25), "--cstar must be in [0, 1], got 1.5"),
    (("--cstar", 0, "--load-kg", 0), "--load-kg must be in (0, 500], got 0.0"),
    (("--cstar", 0, "--load-kg", 25, "--travel-mm", 40), "--travel-mm must be in (1, 30]"),
    (("--cstar", 0, "--load-kg", 25, "--travel-mm", 0.5), "--travel-mm must be in (1, 30]"),   # shorter than the peak's window
    (("--cstar", 0.5, "--load-kg", 25, "--law", "hertz"), "law 'hertz' has no capillary bridge"),
    (("--cstar", 0, "--load-kg", 25, "--dt", 1e-3), "--dt must be in (0, "),
    (("--cstar", 0, "--load-kg", 25, "--mu", 3), "--mu must be in [0, 2], got 3.0"),
    (("--cstar", 0, "--load-kg", 25, "--preshear-kg", 20), "--preshear-kg must be in (--load-kg = 25, 500]"),
    (("--cstar", 0, "--load-kg", 1, "--preshear-kg", 2, "--box-mm", 60, "--travel-mm", 6, "--preshear-mm", 13),
     "--preshear-mm must be in (0, 0.3 box - travel] = (0, 12]"),
    (("--cstar", 0.5, "--load-kg", 25, "--walls", "wet"), "--walls wet needs --wall-plate"),
]
# every bad command line through shear_box.main in ONE YADE process (one start-up, not eight): the
# exit code and what it printed on stderr, per case
REFUSALS_SCRIPT = r'''
import contextlib, io, json, sys
sys.path.insert(0, sys.argv[1])
from yade import O
import shear_box
cases, out = json.loads(open(sys.argv[2]).read()), []
for argv in cases:
    O.reset()
    err, code = io.StringIO(), 0
    with contextlib.redirect_stderr(err):
        try:
            shear_box.main(argv)
        except SystemExit as e:
            code = e.code
    text = err.getvalue() + (code if isinstance(code, str) else "")
    out.append({"code": 1 if isinstance(code, str) else code, "text": text})
json.dump(out, open(sys.argv[3], "w"))
'''


@pytest.fixture(scope="module")
def refusals(tmp_path_factory):
    from conftest import _run_yade
    tmp = tmp_path_factory.mktemp("refusals")
    cases = [["--out", str(tmp / f"case{k}"), *map(str, args)] for k, (args, _) in enumerate(BAD_OPTIONS)]
    (tmp / "cases.json").write_text(json.dumps(cases))
    (tmp / "refusals.py").write_text(REFUSALS_SCRIPT)
    _run_yade(tmp / "refusals.py", REPO / "yade_scripts", tmp / "cases.json", tmp / "out.json", timeout=120)
    return tmp, json.loads((tmp / "out.json").read_text())


@requires_yade
@pytest.mark.yade
@pytest.mark.parametrize("k", range(len(BAD_OPTIONS)), ids=[m for _, m in BAD_OPTIONS])
def test_bad_options_are_refused(refusals, k):
    tmp, out = refusals
    assert out[k]["code"] not in (0, None)
    assert BAD_OPTIONS[k][1] in out[k]["text"]
    assert not (tmp / f"case{k}").exists()


@requires_yade
@pytest.mark.yade
def test_a_bad_option_ends_the_real_command_with_one_line(run_yade, tmp_path):
    """The command line itself (not only shear_box.main): a non-zero exit, the message as the last line
    on stderr (no traceback), no output folder."""
    proc = run_yade(SHEAR_BOX, "--out", tmp_path / "case", *BAD_OPTIONS[0][0], timeout=60, check=False)
    assert proc.returncode != 0 and proc.stderr.strip().splitlines()[-1] == f"shear_box: {BAD_OPTIONS[0][1]}"
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "case").exists()


#: a tiny yield-locus test of the dry sample: pre-shear under 2 kg, then (--load-kg) to failure
LOCUS = ["--cstar", 0, "--preshear-kg", 2, "--preshear-mm", 5, "--box-mm", 40, "--height-mm", 30, "--travel-mm", 4]


@pytest.fixture(scope="module")
def tiny_locus_point(tmp_path_factory):
    """One yield-locus test of the tiny dry sample: pre-shear under 2 kg, then shear to failure under 1 kg."""
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("locus") / "point"
    _run_yade(SHEAR_BOX, "--out", out, *LOCUS, "--load-kg", 1, "--preshear-cache", out.parent / "cache", timeout=300)
    return (json.loads((out / "meta.json").read_text()), list(csv.DictReader(open(out / "shear.csv"))),
            list(csv.DictReader(open(out / "preshear.csv"))))


@requires_yade
@pytest.mark.yade
def test_a_saved_preshear_gives_the_record_of_a_test_that_runs_its_own(tmp_path):
    """The pre-shear runs once per consolidation: the test that saves it and a later one at the same failure
    load that goes on from it give the same record to the last digit; one without the cache (its pre-shear
    in the same process) the same pre-shear and, the reload's round-off apart, the same failure peak (0.02 %
    at this load; round-off can move a peak by a few % at another, bench_preshear.py); a test at another
    failure load reuses the saved state, another seed makes its own."""
    from conftest import _run_yade
    runs = (("none", 1, 1, ""), ("made", 1, 1, tmp_path / "cache"), ("again", 1, 1, tmp_path / "cache"),
            ("other-load", 0.5, 1, tmp_path / "cache"), ("other-seed", 1, 2, tmp_path / "cache"))
    rec = {}
    for name, load, seed, cache in runs:
        _run_yade(SHEAR_BOX, "--out", tmp_path / name, *LOCUS, "--load-kg", load, "--seed", seed,
                  "--preshear-cache", cache, timeout=300)
        rec[name] = [json.loads((tmp_path / name / "meta.json").read_text())] + \
            [(tmp_path / name / f).read_text() for f in ("shear.csv", "preshear.csv")]
    state = {n: r[0].get("preshear_state") for n, r in rec.items()}
    assert state["none"] is None and state["made"]["made_by_this_test"] and not state["again"]["made_by_this_test"]
    assert rec["again"][1:] == rec["made"][1:] and rec["made"][2] == rec["none"][2]
    assert rec["made"][0]["tau_peak_Pa"] == pytest.approx(rec["none"][0]["tau_peak_Pa"], rel=2e-3)
    assert not state["other-load"]["made_by_this_test"] and state["other-load"]["key"] == state["made"]["key"]
    assert rec["other-load"][2] == rec["made"][2] and rec["other-load"][1] != rec["made"][1]
    assert state["other-seed"]["made_by_this_test"] and state["other-seed"]["key"] != state["made"]["key"]
    # a saved state whose bytes were altered is moved aside and made again, and the test still runs
    saved = tmp_path / "cache" / f"preshear-{state['made']['key']}.bin.gz"
    saved.write_bytes(saved.read_bytes()[:-100])
    _run_yade(SHEAR_BOX, "--out", tmp_path / "after-corrupt", *LOCUS, "--load-kg", 1,
              "--preshear-cache", tmp_path / "cache", timeout=300)
    meta = json.loads((tmp_path / "after-corrupt" / "meta.json").read_text())
    assert meta["preshear_state"]["made_by_this_test"] and (tmp_path / "after-corrupt" / "shear.csv").read_text() \
        == rec["made"][1]
    assert len(list((tmp_path / "cache").glob("*.corrupt-*.bin.gz"))) == 1


@requires_yade
@pytest.mark.yade
def test_a_saved_wet_preshear_keeps_its_liquid_bridges(tmp_path):
    """A Scholtes scene saved after its pre-shear goes on with its bridges: its engine reads the capillary tables
    as it loads (loaded elsewhere it found none and pulled with no force: 8 % off in tau from the first row).
    The test that saved it and one without the cache give the same shear to round-off (first 20 rows within
    1e-6) and the same failure peak within 0.2 %."""
    from conftest import _run_yade
    wet = [*LOCUS[2:], "--cstar", 0.75, "--force-factor", 14, "--load-kg", 1]
    for name, cache in (("none", ""), ("made", tmp_path / "cache")):
        _run_yade(SHEAR_BOX, "--out", tmp_path / name, *wet, "--preshear-cache", cache, timeout=600)
    meta = {n: json.loads((tmp_path / n / "meta.json").read_text()) for n in ("none", "made")}
    rows = {n: np.loadtxt(tmp_path / n / "shear.csv", delimiter=",", skiprows=1) for n in ("none", "made")}
    assert meta["made"]["preshear_state"]["made_by_this_test"] and "preshear_state" not in meta["none"]
    assert np.allclose(rows["made"][:20, 2], rows["none"][:20, 2], rtol=1e-6, atol=0.0)
    assert np.allclose(rows["made"][:20, 5], rows["none"][:20, 5], rtol=1e-6, atol=0.0)
    assert meta["made"]["tau_peak_Pa"] == pytest.approx(meta["none"]["tau_peak_Pa"], rel=2e-3)


@requires_yade
@pytest.mark.yade
def test_a_constant_volume_locus_test_runs_its_own_preshear_and_gives_finite_stresses(tmp_path):
    """A saved viscel-cap scene loses its bridges' effective radius (a member O.sceneToString does not save),
    and going on from it gave NaN stresses: a viscel-cap test runs its own pre-shear, saves nothing, and its
    failure peak and steady pre-shear are finite."""
    from conftest import _run_yade
    out = tmp_path / "vcap"
    _run_yade(SHEAR_BOX, "--out", out, *LOCUS[2:], "--cstar", 0.75, "--force-factor", 14, "--law", "viscel-cap",
              "--load-kg", 1, "--preshear-cache", tmp_path / "cache", timeout=600)
    meta = json.loads((out / "meta.json").read_text())
    assert "preshear_state" not in meta and not (tmp_path / "cache").exists()
    assert math.isfinite(meta["tau_peak_Pa"]) and meta["tau_peak_Pa"] > 0
    assert meta["preshear"]["tau_steady_Pa"] > 0 and meta["menisci"]["bridges"] > 0


@requires_yade
@pytest.mark.yade
def test_preshear_then_failure_under_the_lower_load(tiny_locus_point):
    """The two stages follow each other along one displacement, each under its own normal load, and the
    steady pre-shear stress under the double load is above the failure peak under the single one."""
    meta, rows, pre = tiny_locus_point
    L, g = 0.040, 9.81
    d_pre = np.array([float(r["disp_m"]) for r in pre])
    d = np.array([float(r["disp_m"]) for r in rows])
    assert d_pre[-1] >= 0.005 - 1e-4 and d[0] >= d_pre[-1] - 1e-9 and d[-1] >= 0.009 - 1e-4
    for r, mass in ((pre[-1], 2.0), (rows[-1], 1.0)):   # sigma_n = F_n / A(disp), corrected area
        assert float(r["sigma_n_Pa"]) == pytest.approx(mass * g / (L * (L - float(r["disp_m"]))), rel=1e-6)
    # the loading frame really lowers the load: the plate's contact force follows within 20 %
    plate = np.array([float(r["sigma_plate_Pa"]) for r in rows[len(rows) // 2:]])
    sigma = np.array([float(r["sigma_n_Pa"]) for r in rows[len(rows) // 2:]])
    assert abs(plate.mean() / sigma.mean() - 1.0) < 0.2
    ps = meta["preshear"]
    assert ps["load_kg"] == 2.0 and ps["travel_m"] == pytest.approx(0.005)
    assert ps["tau_steady_Pa"] > meta["tau_peak_Pa"] > 0


@requires_yade
@pytest.mark.yade
def test_wall_plate_gives_a_wall_friction_below_the_contact_one(run_yade, tmp_path):
    """Spheres dragged over a plate of the wall material: the plate carries most of the load (the
    side walls some), and tau / sigma on the plate is a friction angle between 5 deg and the
    contact's phi_w (spheres roll as well as slide); the fill's low friction is not left on."""
    out = tmp_path / "wall"
    run_yade(SHEAR_BOX, "--out", out, "--cstar", 0, "--load-kg", 1, "--wall-plate", "--box-mm", 40,
             "--height-mm", 30, "--travel-mm", 5, timeout=300)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["wall_plate"] is True
    total = meta["sigma_n_nominal_Pa"] + meta["sigma_overburden_Pa"]
    assert 0.7 * total < meta["sigma_wall_at_peak_Pa"] <= 1.02 * total
    phi_x = math.degrees(math.atan(meta["tau_peak_Pa"] / meta["sigma_wall_at_peak_Pa"]))
    assert 10.0 < phi_x <= meta["physics"]["friction"]["phi_w_deg"] + 0.5, phi_x


@requires_yade
@pytest.mark.yade
def test_viscel_cap_box_switches_its_bridges_on_after_the_fill(run_yade, tmp_path):
    out = tmp_path / "vcap"
    run_yade(SHEAR_BOX, "--out", out, "--cstar", 1, "--force-factor", 14, "--law", "viscel-cap", "--load-kg", 1,
             "--box-mm", 40, "--height-mm", 30, "--travel-mm", 3, timeout=300)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["physics"]["contact_law"] == "viscel-cap" and "Willett_numeric" in meta["physics"]["capillary"]["model"]
    assert meta["menisci"]["bridges"] > 0.5 * meta["n_particles"]


def test_mohr_coulomb_fit_recovers_an_exact_line():
    sigma = np.array([24.5e3, 49.1e3, 73.6e3, 98.1e3])
    tau = 10.6e3 + sigma * math.tan(math.radians(39.1))
    fit = calibration.mohr_coulomb(sigma, tau)
    assert fit["phi_deg"] == pytest.approx(39.1, abs=1e-9)
    assert fit["c_Pa"] == pytest.approx(10.6e3, rel=1e-9)
    assert fit["c_se_Pa"] < 1e-6 and fit["n"] == 4


def test_mohr_coulomb_standard_errors_cover_the_truth():
    """Over many noisy 4-point samples, c and phi lie within 2 se about 90 % of the time (t, 2 dof)."""
    rng = np.random.default_rng(3)
    sigma = np.array([24.5e3, 49.1e3, 73.6e3, 98.1e3])
    hits_c = hits_phi = 0
    for _ in range(400):
        tau = 2e3 + sigma * math.tan(math.radians(40)) + rng.normal(0, 1.5e3, 4)
        f = calibration.mohr_coulomb(sigma, tau)
        hits_c += abs(f["c_Pa"] - 2e3) < 2 * f["c_se_Pa"]
        hits_phi += abs(f["phi_deg"] - 40) < 2 * f["phi_se_deg"]
    # Student t with 2 dof: P(|t| < 2) = 0.816
    assert 0.74 < hits_c / 400 < 0.89 and 0.74 < hits_phi / 400 < 0.89


def test_fit_refuses_too_few_loads():
    with pytest.raises(ValueError, match="needs >= 3 normal loads, got 2"):
        calibration.mohr_coulomb([1.0, 2.0], [1.0, 2.0])


def test_verdict_uses_the_calibration_tolerances():
    target = calibration.TARGETS["wet"]
    ok = calibration.verdict({"phi_deg": 41.0, "c_Pa": 9.0e3}, target)
    assert ok["phi_ok"] and ok["c_ok"]
    bad = calibration.verdict({"phi_deg": 43.0, "c_Pa": 8.0e3}, target)
    assert not bad["phi_ok"] and not bad["c_ok"]


def test_series_progress_gives_an_eta_from_the_tests_run(capsys):
    progress = calibration.Progress(4)
    progress.done(None)                      # complete, skipped: no time, no ETA yet
    progress.done(600.0)
    progress.done(1200.0)
    progress.done(300.0)
    lines = capsys.readouterr().out.splitlines()
    assert lines == ["calibration: test 1/4 done", "calibration: test 2/4 done in 10.0 min, ETA 20 min",
                     "calibration: test 3/4 done in 20.0 min, ETA 15 min", "calibration: test 4/4 done in 5.0 min"]
