"""Bridge-model options of silo.py: sphere-wall bridges (wall_bridges.py), the constant-volume law
viscel-cap and the vibration, against Laplace-Young solutions and Willett/Lian, in plain Python and
through real two-body YADE scenes (yade_scripts/two_spheres.py)."""
import json
import math

import numpy as np
import pytest

from conftest import REPO, requires_yade

import capillary
import wall_bridges as wb

R, VB, GAMMA = 3.55e-3, 1.0e-9, 0.0725       # a d63 sphere, the calibration bridge, water
LIAN = VB ** (1 / 3)                          # Lian 1993: rupture S_c = (1 + theta/2) V^(1/3) at theta = 0
SCRIPT = REPO / "yade_scripts" / "two_spheres.py"
GAPS_LY = (0.0, 5e-5, 1e-4, 2e-4, 3e-4, 5e-4)  # where a constant-volume bridge has a suction u* > 0


@pytest.mark.parametrize("gap", GAPS_LY)
def test_sphere_plane_force_matches_laplace_young(gap):
    # Derjaguin: near the axis a sphere at a plane has the gap profile of two spheres of radius 2R
    ly = capillary.constant_volume_force(VB, 2 * R, gap, GAMMA)
    assert float(wb.sphere_plane_force(gap, R, VB, GAMMA)) == pytest.approx(ly, rel=0.05)


@pytest.mark.parametrize("gap", (0.0, 1e-4, 3e-4, 5e-4))
def test_willett_equal_spheres_matches_laplace_young(gap):
    # the viscel-cap law's bridge (YADE's Willett_numeric, r_eff = R for equal spheres)
    ly = capillary.constant_volume_force(VB, R, gap, GAMMA)
    assert float(wb.willett_force(gap, R, VB, GAMMA)) == pytest.approx(ly, rel=0.05)


def test_wall_bridge_pulls_about_twice_an_equal_sphere_pair_and_reaches_about_1mm():
    ratio = float(wb.sphere_plane_force(0.0, R, VB, GAMMA) / wb.willett_force(0.0, R, VB, GAMMA))
    assert 1.8 < ratio < 2.3            # about 4 pi R gamma against 2 pi R gamma (2.13 at this volume)
    assert float(wb.rupture_gap(R, VB)) == pytest.approx(LIAN, rel=0.05)
    assert float(wb.sphere_plane_force(-1e-5, R, VB, GAMMA)) == float(wb.sphere_plane_force(0.0, R, VB, GAMMA))
    f = wb.sphere_plane_force(np.linspace(0, 1e-3, 50), R, VB, GAMMA)
    assert np.all(np.diff(f) < 0) and np.all(f > 0)
    assert float(wb.sphere_plane_force(1e-4, R, VB, 0.5 * GAMMA)) == pytest.approx(
        0.5 * float(wb.sphere_plane_force(1e-4, R, VB, GAMMA)), rel=1e-12)       # c* K scaling


def test_wall_gaps_of_the_pyramid_silo():
    lines = wb.wall_polylines("pyramid", 0.0425, 0.073, 0.1, 0.8)
    # a sphere against the +x vertical wall, one against the -y hopper wall at mid-height, one on the axis
    z_mid = 0.05
    w_mid = 0.5 * (0.0425 + 0.5 * (0.073 - 0.0425))
    cos_tilt = 0.1 / math.hypot(0.1, 0.5 * (0.073 - 0.0425))
    pos = np.array([[0.0365 - R - 2e-4, 0.0, 0.2], [0.0, -(w_mid - R / cos_tilt - 1e-4 / cos_tilt), z_mid],
                    [0.0, 0.0, 0.2]])
    gaps, normals = wb.wall_gaps(pos, np.full(3, R), lines)
    assert gaps.shape == (3, 8) and normals.shape == (8, 3)
    assert gaps[0].min() == pytest.approx(2e-4, abs=1e-9)
    k = int(np.argmin(gaps[0]))
    assert normals[k] == pytest.approx([1.0, 0.0, 0.0])            # pulled towards +x
    assert gaps[1].min() == pytest.approx(1e-4, abs=1e-9)
    k = int(np.argmin(gaps[1]))
    assert normals[k][1] < -0.9 and normals[k][2] < 0              # towards -y and down the hopper wall
    assert gaps[2].min() == pytest.approx(0.0365 - R)
    below = wb.wall_gaps(np.array([[0.0, 0.0, -0.01]]), np.array([R]), lines)[0]
    assert np.all(np.isinf(below))                                  # under the outlet: no wall


def test_vibration_is_modulated_gravity_with_the_stated_amplitude():
    class Newton:
        gravity = (0, 0, -9.81)
    vib = wb.GravityModulation(Newton(), 9.81, 0.3, 25.0, 0.0)
    assert vib.amplitude_m() == pytest.approx(0.3 * 9.81 / (2 * math.pi * 25.0) ** 2)
    assert vib.amplitude_m() * (2 * math.pi * 25.0) ** 2 / 9.81 == pytest.approx(0.3)


@pytest.fixture(scope="module")
def two_body(tmp_path_factory):
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("wall") / "two.json"
    s_c = float(wb.rupture_gap(R, VB))
    gaps = [-1e-5, 0.0, 1e-5, 1e-4, 3e-4, 6e-4, 0.97 * s_c, 1.03 * s_c, 1.2e-3]
    _run_yade(SCRIPT, "--law", "wall", "viscel-cap", f"--gaps={','.join(map(repr, gaps))}", "--vb", VB,
              "--out", out, timeout=120)
    return json.load(open(out))["laws"]


@requires_yade
@pytest.mark.yade
def test_yade_sphere_on_a_wall_facet_feels_the_sphere_plane_bridge(two_body):
    info = two_body["wall"]
    pts = [p for p in info["points"] if p["gap_m"] >= 0]
    s_c = info["rupture_gap_m"]
    for p in pts:
        if p["gap_m"] < s_c:
            ly = capillary.constant_volume_force(VB, 2 * R, p["gap_m"], GAMMA) if p["gap_m"] <= 5e-4 else None
            assert p["f_attr_N"] == pytest.approx(float(wb.sphere_plane_force(p["gap_m"], R, VB, GAMMA)), rel=0.05)
            if ly is not None:
                assert p["f_attr_N"] == pytest.approx(ly, rel=0.05)
            assert p["bridges"] == 1
        else:
            assert p["f_attr_N"] == pytest.approx(0.0, abs=1e-12) and p["bridges"] == 0   # ruptured
    assert s_c == pytest.approx(LIAN, rel=0.05)
    overlap = next(p for p in info["points"] if p["gap_m"] < 0)
    assert overlap["f_attr_N"] < 0          # overlapping: the Hertz repulsion wins over the contact-value bridge


@requires_yade
@pytest.mark.yade
def test_yade_viscel_cap_two_spheres_match_willett_and_lian(two_body):
    pts = {p["gap_m"]: p for p in two_body["viscel-cap"]["points"]}
    for gap in (1e-5, 1e-4, 3e-4):
        assert pts[gap]["f_attr_N"] == pytest.approx(capillary.constant_volume_force(VB, R, gap, GAMMA), rel=0.05)
    s_c = float(wb.rupture_gap(R, VB))
    # ViscElCap breaks at Willett's eq. (15) with R (not 2R): between 0.97 and 1.03 x the wall's S_c here
    assert pts[0.97 * s_c]["f_attr_N"] > 0 and abs(pts[1.03 * s_c]["f_attr_N"]) < 1e-12
    assert pts[0.0]["f_attr_N"] == pytest.approx(0.0, abs=1e-12)     # no capillary force in contact (known)


@requires_yade
@pytest.mark.yade
@pytest.mark.slow
@pytest.mark.parametrize("cstar, law, bridges", [(0.0, "viscel-cap", False), (0.5, "viscel-cap", True)])
def test_silo_wet_walls_build_bridges_only_with_liquid(run_yade, tmp_path, cstar, law, bridges):
    out = tmp_path / "case"
    proc = run_yade(REPO / "yade_scripts" / "silo.py", "--cstar", cstar, "--law", law, "--walls", "wet",
                    "--vib-gamma", 0.2, "--vib-freq", 30, "--particles", 200, "--t-max", 0.1, "--out", out,
                    timeout=300, check=bridges)
    if not bridges:                   # no liquid: wet walls would change nothing, so the run is refused
        assert proc.returncode == 2 and not out.exists()
        assert "--walls wet: no bridge force at c* = 0" in proc.stderr
        return
    meta = json.load(open(out / "meta.json"))
    assert meta["inputs"]["vibration"]["Gamma"] == 0.2
    assert meta["inputs"]["wall_bridges"]["Vb_m3"] == VB
    assert meta["wall_bridges_counts"]["formed"] > 0
    assert meta["engines"].count("PyRunner") >= 3              # wall bridges, vibration, wall stress
    # the same engine serves every law (scholtes included): it acts on O.forces, not on the law's IPhys
    if law == "viscel-cap":
        assert meta["menisci"]["bridges"] > 0 and meta["iphys"] == ["ViscElCapPhys"]


ENGINE_SCRIPT = r'''
import json, sys
sys.path.insert(0, sys.argv[1])
import wall_bridges as wb
from yade import O, utils
from yade.wrapper import ForceResetter, NewtonIntegrator, PyRunner
lines = wb.wall_polylines("pyramid", 0.0425, 0.073, 0.1, 0.8)
R, gap = 3.55e-3, 2e-4
# one sphere touching (1 um into) the +x vertical wall (it bridges), one next to it (it does not: never touched)
ids = O.bodies.append([utils.sphere((0.0365 - R + 1e-6, 0.0, 0.2), R), utils.sphere((0.0365 - R - 1e-3, 0.02, 0.3), R)])
wall_engine = wb.WallBridges(ids, lines, 0.0725, 1e-9)
# the scene's engine order; Newton's sync consumes the step's forces (without it they pile up); nothing moves
O.engines = [ForceResetter(), PyRunner(iterPeriod=1, initRun=True, command="wall_engine()"),
             NewtonIntegrator(gravity=(0, 0, 0))]
for i in ids:
    O.bodies[i].state.blockedDOFs = "xyzXYZ"
O.dt = 1e-6
O.step()
out = {"touching": {"bridges": wall_engine.count(), "fx": O.forces.f(ids[0])[0], "fx_other": O.forces.f(ids[1])[0]}}
O.bodies[ids[0]].state.pos = (0.0365 - R - gap, 0.0, 0.2)     # pulled 0.2 mm off the wall: still bridged
O.step()
out["apart"] = {"bridges": wall_engine.count(), "fx": O.forces.f(ids[0])[0]}
O.bodies.erase(ids[0])                                          # the bridged sphere leaves the scene
O.step()
out["erased"] = {"bridges": wall_engine.count(), "ruptured": wall_engine.ruptured, "fx_other": O.forces.f(ids[1])[0]}
json.dump(out, open(sys.argv[2], "w"))
'''


@requires_yade
@pytest.mark.yade
def test_engine_pulls_a_bridged_sphere_and_drops_an_erased_one(run_yade, tmp_path):
    """WallBridges in a YADE scene: the touching sphere gets the contact-value pull towards the wall,
    then the force at its gap; once erased, its bridge is gone without error and nothing else moves."""
    script = tmp_path / "engine.py"
    script.write_text(ENGINE_SCRIPT)
    run_yade(script, REPO / "yade_scripts", tmp_path / "out.json", timeout=60)
    out = json.load(open(tmp_path / "out.json"))
    assert out["touching"]["bridges"] == 1 and out["touching"]["fx_other"] == 0.0
    assert out["touching"]["fx"] == pytest.approx(float(wb.sphere_plane_force(0.0, R, VB, GAMMA)), rel=1e-12)
    assert out["apart"]["bridges"] == 1
    assert out["apart"]["fx"] == pytest.approx(float(wb.sphere_plane_force(2e-4, R, VB, GAMMA)), rel=1e-12)
    assert out["erased"] == {"bridges": 0, "ruptured": 1, "fx_other": 0.0}


def test_a_horizontal_plate_is_a_segment_whose_bridges_pull_down():
    """The shear box's wet wall plate (shear_box.py --walls wet): one segment along x at z = 0 of the
    engine's side "+x": the gap is the height of the sphere's bottom, the pull is straight down, and
    a sphere beyond the plate's ends has none."""
    plate = {"+x": [((-0.03, 0.0), (0.03, 0.0))]}
    pos = np.array([[0.0, 0.01, R + 2e-4], [0.02, -0.01, R], [0.05, 0.0, R]])
    gaps, normals = wb.wall_gaps(pos, np.full(3, R), plate)
    assert gaps.shape == (3, 1)
    assert gaps[0, 0] == pytest.approx(2e-4, abs=1e-12) and gaps[1, 0] == pytest.approx(0.0, abs=1e-12)
    assert np.isinf(gaps[2, 0])
    assert normals[0] == pytest.approx([0.0, 0.0, -1.0])
