"""The Fig. 1 silo scene (yade_scripts/silo.py) and its parameters (yade_scripts/params.py).

Real YADE runs on small scenes (a few hundred 7 mm spheres: they sit in the
hopper and still pass the 4.25 cm outlet), plus plain-Python checks of the
parameter rules and of the free-surface estimator.
"""
import csv
import json

import numpy as np
import pytest

from conftest import REPO, assert_refused, requires_yade

import params
from scene.geometry import column_floor
from scene.measures import arched, free_surface_height

SILO = REPO / "yade_scripts" / "silo.py"


def read_record(folder):
    rows = list(csv.DictReader(open(folder / "record.csv")))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# ----------------------------------------------------------------------------- plain Python
def test_paper_rules():
    assert params.mu_st(0) == pytest.approx(0.92) and params.mu_st(1) == pytest.approx(0.81)
    assert params.phi_w_deg(0) == 21.0 and params.phi_w_deg(1) == 18.0
    # Sect. 4: the capillary force at c* is c* times the force at c* = 1
    assert params.gamma_eff(0.1) == pytest.approx(0.1 * params.gamma_eff(1.0))
    assert params.gamma_eff(0.0) == 0.0
    with pytest.raises(ValueError, match=r"c_star must be in \[0.0, 1.0\], got 1.2"):
        params.mu_st(1.2)
    with pytest.raises(ValueError, match="law 'hertz' has no capillary bridge"):
        params.inputs(0.5, law="hertz")


def test_rosin_rammler_sampler():
    r = params.sample_radii(20000, seed=3)
    d = 2 * r
    lo, hi = params.d_range()
    assert lo <= d.min() and d.max() <= hi
    # the 63.2 % quantile of the (symmetrically truncated) RR law is d63 itself
    assert np.quantile(d, 1 - np.exp(-1)) == pytest.approx(params.D63_M, rel=0.01)
    assert np.array_equal(r[:10], params.sample_radii(10, seed=3))
    assert not np.array_equal(r[:10], params.sample_radii(10, seed=4))


def test_free_surface_ignores_a_bouncer_and_sees_a_crater():
    rng = np.random.default_rng(0)
    w, r = params.SECTION_W, 0.0035
    xy = rng.uniform(-w / 2, w / 2, size=(2000, 2))
    z = rng.uniform(0.0, 0.2 - r, size=2000)
    pos = np.column_stack([xy, z])
    rad = np.full(len(pos), r)
    flat = free_surface_height(pos, rad)
    assert 0.19 < flat <= 0.2
    bouncer = np.vstack([pos, [0.0, 0.0, 0.35]])
    assert free_surface_height(bouncer, np.append(rad, r)) == pytest.approx(flat)
    # funnel crater: the central 3 x 3 of 5 x 5 columns drained to 0.1 m
    crater = pos.copy()
    centre = np.all(np.abs(crater[:, :2]) < 0.3 * w, axis=1)
    crater[centre, 2] *= 0.5
    h = free_surface_height(crater, rad)
    assert 0.09 < h < flat  # median of 16 rim and 9 crater columns: the rim, lowered
    assert free_surface_height(pos[:0], rad[:0]) == 0.0


def test_free_surface_follows_the_bed_not_a_wall_residue():
    """Spheres stuck to the walls above a drained bed are not the surface."""
    r, w = 0.0035, params.SECTION_W
    # a bed 5 cm deep over the whole section: a lattice of spheres from each column's floor up
    xs = np.arange(-w / 2 + r, w / 2 - r + 1e-9, 2 * r)
    bed = np.array([(x, y, z) for x in xs for y in xs for z in np.arange(r, 0.05, 2 * r)
                    if z - r >= column_floor(x, y, "pyramid") - 2 * r])
    stuck = np.array([(w / 2 - r, 0.0, 0.15), (-w / 2 + r, 0.01, 0.2), (0.0, w / 2 - r, 0.17)])
    rad = np.full(len(bed) + 3, r)
    h_bed = free_surface_height(bed, rad[:-3])
    assert 0.045 < h_bed < 0.055
    assert free_surface_height(np.vstack([bed, stuck]), rad) == pytest.approx(h_bed)
    assert free_surface_height(stuck, rad[:3]) == 0.0          # only a residue: no bed
    assert not arched(stuck, rad[:3]) and arched(bed, rad[:-3])


# ----------------------------------------------------------------------------- real YADE
@pytest.fixture(scope="module")
def small_case(tmp_path_factory):
    """A 250-sphere dry scene, run once for the module."""
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("small")
    _run_yade(SILO, "--cstar", 0, "--out", out, "--particles", 250, "--seed", 5, timeout=300)
    return out


@requires_yade
@pytest.mark.yade
def test_small_scene_writes_a_valid_record(small_case):
    meta = json.load(open(small_case / "meta.json"))
    rec = read_record(small_case)
    assert meta["status"] == "complete" and meta["blocked"] is False
    assert meta["inputs"]["n_particles"] == 250 and meta["inputs"]["friction"]["mu_st"] == 0.92
    assert meta["inputs"]["capillary"] is None and meta["contact_law"] == "hertz"
    # c* = 0 builds no capillary machinery at all
    assert "Law2_ScGeom_CapillaryPhys_Capillarity" not in meta["engines"] and meta["menisci"] is None
    assert not any("Capillary" in name for name in meta["iphys"])
    assert meta["yade_version"] and len(meta["git_commit"] or "") == 40
    # the Python shares of the discharge: outside O.run, and inside it in the PyRunners (the wall stress here)
    assert 0.0 < meta["discharge_pyrunner_fraction"] and meta["discharge_python_fraction"] + meta[
        "discharge_pyrunner_fraction"] < 1.0
    # contract: samples every 0.01 s from the opening, counts fall to zero, mass = count x masses
    assert rec["t_s"][0] == 0 and np.allclose(np.diff(rec["t_s"]), params.RECORD_DT)
    assert rec["n_in_silo"][0] == 250 and rec["n_in_silo"][-1] == 0
    assert np.all(np.diff(rec["n_in_silo"]) <= 0) and np.all(np.diff(rec["mass_in_silo_kg"]) <= 1e-12)
    assert rec["mass_in_silo_kg"][0] == pytest.approx(meta["mass_total_kg"], rel=1e-5)
    assert meta["T_d_s"] == pytest.approx(rec["t_s"][-1]) == pytest.approx(meta["t_last_crossed_s"])
    # h_bed: the first sample; 250 spheres (~0.06 kg at rho_b ~ 740) fill ~4 cm of the hopper
    assert rec["h_m"][0] == pytest.approx(meta["h_bed_m"], abs=2e-3)
    assert 0.02 < meta["h_bed_m"] < 0.08
    assert 0.05 < meta["T_d_s"] < 1.0
    stress = list(csv.DictReader(open(small_case / "wall_stress.csv")))
    z = np.array([float(r["z_m"]) for r in stress])
    sig = np.array([float(r["sigma_n_Pa"]) for r in stress])
    assert z[0] > 0 and np.all(np.diff(z) > 0)
    assert sig[z < 0.02].mean() > 1.0 and np.all(sig[z > 0.15] == 0)  # loaded below, bare above
    assert not list(small_case.glob("*.tmp"))


@requires_yade
@pytest.mark.yade
def test_same_seed_one_thread_same_record(small_case, run_yade, tmp_path):
    run_yade(SILO, "--cstar", 0, "--out", tmp_path, "--particles", 250, "--seed", 5, timeout=300)
    assert (tmp_path / "record.csv").read_text() == (small_case / "record.csv").read_text()


@requires_yade
@pytest.mark.yade
def test_a_case_from_the_saved_fill_equals_the_case_that_made_it(small_case, run_yade, tmp_path):
    """Fill once per fill key: the module's case made the fill of (seed 5, 250 spheres, dry); a second
    case finds it by key, loads it and gives the same record and wall stress; another seed does not."""
    made = json.load(open(small_case / "meta.json"))
    run_yade(SILO, "--cstar", 0, "--out", tmp_path / "again", "--particles", 250, "--seed", 5, timeout=300)
    again = json.load(open(tmp_path / "again" / "meta.json"))
    assert again["fill_file"] == made["fill_file"] and again["fill_made_here"] is False
    for name in ("record.csv", "wall_stress.csv"):
        assert (tmp_path / "again" / name).read_bytes() == (small_case / name).read_bytes()
    run_yade(SILO, "--cstar", 0, "--out", tmp_path / "other", "--particles", 250, "--seed", 6, "--t-max", 0.05,
             timeout=300)                                     # only its fill matters: a short discharge
    other = json.load(open(tmp_path / "other" / "meta.json"))
    assert other["fill_file"] != made["fill_file"] and other["fill_made_here"] is True


@requires_yade
@pytest.mark.yade
def test_liquid_bridges_are_on_and_pull_in_a_wet_case(run_yade, tmp_path):
    """c* > 0: the Scholtes law is in the engines, every interaction is MindlinCapillaryPhys and
    the menisci checked after the switch carry force; the record names law and calibration."""
    run_yade(SILO, "--cstar", 0.5, "--out", tmp_path, "--particles", 120, "--seed", 2, "--t-max", 1, timeout=300)
    meta = json.load(open(tmp_path / "meta.json"))
    assert meta["contact_law"] == "scholtes" and meta["calibration"] == params.CALIBRATION["name"]
    cap = meta["inputs"]["capillary"]
    assert cap["model"].startswith("YADE Scholtes liquid bridge") and cap["tables"] == params.tables_checksum()
    assert cap["surface_tension_N_m"] == pytest.approx(0.5 * params.CALIBRATION["bridge_force_factor"] * params.GAMMA)
    assert "Law2_ScGeom_CapillaryPhys_Capillarity" in meta["engines"]
    assert meta["iphys"] == ["MindlinCapillaryPhys"]
    assert meta["menisci"]["menisci_with_force"] > 0.5 * meta["menisci"]["contacts"] > 0


@requires_yade
@pytest.mark.yade
def test_missing_capillary_tables_are_an_error_not_a_dry_run(tmp_path):
    import os
    import subprocess
    from conftest import YADE
    env = dict(os.environ, CAPILLARY_TABLES=str(tmp_path / "no-tables"), OMP_NUM_THREADS="1")
    cmd = [YADE, "-n", "-j1", "-x", str(SILO), "--cstar", "0.5", "--particles", "50", "--out", str(tmp_path / "case")]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120, stdin=subprocess.DEVNULL)
    assert_refused(proc, 2, ("--law scholtes: capillary tables folder", "does not exist"), tmp_path / "case")


@requires_yade
@pytest.mark.yade
def test_complete_case_is_skipped(small_case, run_yade):
    before = (small_case / "meta.json").read_text()
    proc = run_yade(SILO, "--cstar", 0, "--out", small_case, "--particles", 250, "--seed", 5, timeout=120)
    assert "complete with the same inputs, skipped" in proc.stdout
    assert (small_case / "meta.json").read_text() == before


@requires_yade
@pytest.mark.yade
def test_strong_bridges_block_a_narrow_outlet(run_yade, tmp_path):
    run_yade(SILO, "--cstar", 1, "--out", tmp_path, "--particles", 250, "--outlet", 0.02,
             "--force-factor", 3000, "--t-max", 5, "--stall-t", 0.3, timeout=400)
    meta = json.load(open(tmp_path / "meta.json"))
    rec = read_record(tmp_path)
    assert meta["blocked"] is True and meta["T_d_s"] is None and meta["outcome"] == "arched"
    assert meta["sim_end_s"] < 1.0                      # stopped by the 0.3 s stall test, not by t_max
    # ... a whole window after the last sphere crossed the outlet plane (held under it or erased)
    assert meta["sim_end_s"] - meta["t_last_crossed_s"] >= 0.3 - 1e-9
    assert meta["t_last_crossed_s"] == rec["t_s"][np.flatnonzero(rec["n_in_silo"] == rec["n_in_silo"].min())[0]]
    assert rec["n_in_silo"][-1] > 0.5 * 250
    assert meta["inputs"]["capillary"]["calibration"]["bridge_force_factor"] == 3000
    assert meta["inputs"]["friction"]["mu_st"] == pytest.approx(0.81)


# the option refusals run in plain Python: tests/test_silo_io.py


def test_beverloo_check_of_the_committed_dry_record():
    import beverloo
    t = np.arange(0, 1, 0.01)
    m = np.clip(0.7 - 0.73 * t, 0, None)
    assert beverloo.dem_rate(t, m) == pytest.approx(0.73)
    # a square 4.25 cm outlet, 7 mm spheres, rho_b 750: Beverloo ~0.37 kg/s, x ~1.9 for the 8.7 deg hopper
    w_b, f, w = beverloo.beverloo_rate(750.0, 0.0069, "pyramid")
    assert 0.3 < w_b < 0.45 and 1.8 < f < 2.1
    case = REPO / "results" / "dem" / "cstar-0"
    if not (case / "meta.json").exists():
        pytest.skip("dry record not present")
    r = beverloo.check(case)
    assert 0.7 < r["ratio_dem_to_corrected"] < 1.4 and 700 < r["rho_b_kg_m3"] < 800
