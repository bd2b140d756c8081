"""YADE's own sphere-wall bridge (ViscElCapMat on the wall facet, Law2_ScGeom_ViscElCapPhys_Basic)
against the Python wall-bridge engine (wall_bridges.WallBridges), two bodies, force against gap from
first contact to past rupture (yade_scripts/two_spheres.py, the wall laws, --gaps wall-dense), at the
band's c*K = 10.5. The native bridge is a candidate for the engine's replacement only if it gives the
sphere-plane force within 5 % at every gap, and forms and breaks where the engine does."""
import json
import math

import pytest

from conftest import REPO, requires_yade

import wall_bridges as wb

R, VB, K = 3.55e-3, 1.0e-9, 10.5                # a d63 sphere, the calibration bridge, the band's c*K
GAMMA = K * 0.0725
SCRIPT = REPO / "yade_scripts" / "two_spheres.py"
S_C = float(wb.rupture_gap(R, VB))              # the engine's rupture gap, Willett eq. (15) with 2R


def yade_crit_dist(vb, r_yade, theta=0.0):
    """Willett eq. (15) as ViscElCap applies it, with its R (m)."""
    v = vb / r_yade ** 3
    return (1 + 0.5 * theta) * (v ** (1 / 3) + 0.1 * v ** (2 / 3)) * r_yade


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("native") / "sp.json"
    _run_yade(SCRIPT, "--law", "wall", "wall-viscel", "wall-viscel-corrected", "wall-sphere",
              "--gaps", "wall-dense", "--force-factor", K, "--radius", R, "--vb", VB, "--out", out, timeout=120)
    return json.load(open(out))


def _points(info, lo=-1.0, hi=1.0):
    return [p for p in info["points"] if lo < p["gap_m"] < hi]


@requires_yade
@pytest.mark.yade
def test_python_engine_is_the_sphere_plane_bridge(native):
    info = native["laws"]["wall"]
    assert [p["bridges"] for p in info["formation"]] == [0, 0, 0] and info["touch"]["bridges"] == 1
    for p in info["points"]:
        if p["gap_m"] < S_C:
            assert p["f_bridge_N"] == pytest.approx(float(wb.sphere_plane_force(p["gap_m"], R, VB, GAMMA)), rel=1e-6)
        else:
            assert p["bridges"] == 0 and p["f_bridge_N"] == 0.0
    last, first = native["wall_comparison"]["python"]["rupture_m"]
    assert last < S_C <= first and first - last < 5.01e-7        # the 0.5 um steps of wall-dense


@requires_yade
@pytest.mark.yade
def test_yade_facet_bridge_is_the_equal_sphere_form_with_the_sphere_radius(native):
    """ViscElCap gives a sphere-facet pair R = the sphere's radius (not the plane's 2R): Willett's
    force and rupture gap at R; no capillary force while the sphere overlaps; it forms on contact."""
    info = native["laws"]["wall-viscel"]
    s_crit = yade_crit_dist(VB, R)
    assert s_crit > S_C                                        # 1.028 against 1.014 mm
    assert [p["bridges"] for p in info["formation"]] == [0, 0, 0] and info["touch"]["bridges"] == 1
    for p in _points(info, 0.0, s_crit):
        assert p["f_bridge_N"] == pytest.approx(float(wb.willett_force(p["gap_m"], R, VB, GAMMA)), rel=1e-9)
        assert p["sCrit_m"] == [pytest.approx(s_crit, rel=1e-12)]
    for p in _points(info, hi=1e-12):
        assert p["bridges"] == 1 and p["f_bridge_N"] == 0.0     # no pull in contact: the engine gives F(0)
    assert all(p["bridges"] == 0 for p in _points(info, s_crit))
    cmp = native["wall_comparison"]["wall-viscel"]
    assert cmp["native_only_gaps_m"] == [pytest.approx(S_C, abs=5.01e-7), pytest.approx(s_crit, abs=5.01e-7)]
    assert -0.55 < cmp["deviation_there"] < -0.5               # 0.47-0.93 of the plane's force
    edge = info["on_edge"]                                     # on the edge of two facets: two bridges
    assert edge["bridges"] == 2
    assert edge["f_bridge_N"] == pytest.approx(2 * float(wb.willett_force(1e-4, R, VB, GAMMA)), rel=1e-9)


@requires_yade
@pytest.mark.yade
def test_writable_attributes_correct_the_facet_bridge_only_to_20_percent(native):
    """R is not a Python attribute of ViscElCapPhys and sCrit is recomputed from it every step; what can
    be rewritten per interaction (Vb, gamma, theta) matches the rupture gap but not the force's shape."""
    info = native["laws"]["wall-viscel-corrected"]
    cmp = native["wall_comparison"]["wall-viscel-corrected"]
    assert cmp["max_abs_deviation_gap_gt_0"] == pytest.approx(info["correction"]["predicted_max_deviation"], rel=0.01)
    assert 0.15 < cmp["max_abs_deviation_gap_gt_0"] < 0.25
    assert cmp["rupture_m"] == native["wall_comparison"]["python"]["rupture_m"]
    assert cmp["max_abs_deviation_gap_le_0"] == 1.0


@requires_yade
@pytest.mark.yade
def test_a_kilometre_sphere_gives_the_plane_radius_but_still_no_contact_pull(native):
    info = native["laws"]["wall-sphere"]
    cmp = native["wall_comparison"]["wall-sphere"]
    assert cmp["max_abs_deviation_gap_gt_0"] < 1e-5              # R = 2 r Rw / (r + Rw) -> 2r
    assert cmp["rupture_m"] == native["wall_comparison"]["python"]["rupture_m"]
    assert cmp["formation"] == native["wall_comparison"]["python"]["formation"]
    assert all(p["f_bridge_N"] == 0.0 for p in _points(info, hi=1e-12))
    assert cmp["max_abs_deviation_gap_le_0"] == 1.0


@requires_yade
@pytest.mark.yade
def test_no_native_variant_reproduces_the_engine_within_5_percent(native):
    """The verdict the bench waits on: every native variant misses the contact-value pull F(0) while the
    sphere overlaps the wall (100 %), so none replaces the Python engine without changing the physics."""
    cmp = native["wall_comparison"]
    f0 = native["laws"]["wall"]["contact_force_plane_N"]
    assert f0 == pytest.approx(float(wb.sphere_plane_force(0.0, R, VB, GAMMA)), rel=1e-12)
    assert f0 > 10 * 1300 * 4 / 3 * math.pi * R ** 3 * 9.81     # more than ten pea weights at c*K 10.5
    for law in ("wall-viscel", "wall-viscel-corrected", "wall-sphere"):
        assert cmp[law]["within_5pct"] is False
