"""YADE's Scholtès law with our tables, through yade_scripts/two_spheres.py and capillary.py."""
import json
import math

import pytest

from conftest import REPO, assert_refused, requires_yade

import capillary_tables as ct

SCRIPT = REPO / "yade_scripts" / "two_spheres.py"
R, GAMMA, U = 3.55e-3, 0.0725, 9.44


@pytest.fixture(scope="module")
def scholtes(tmp_path_factory):
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("two") / "s.json"
    rupt = ct.stable_branch(1.0, U)[1] * R                     # Laplace-Young rupture gap, 0.338 mm
    gaps = [-5e-6, 0.0, 1e-4, 0.95 * rupt, 1.05 * rupt, 1e-3]
    _run_yade(SCRIPT, "--law", "scholtes", f"--gaps={','.join(map(repr, gaps))}", "--u-star", U,
              "--out", out, timeout=120)
    return json.load(open(out))["laws"]["scholtes"], rupt


@requires_yade
@pytest.mark.yade
def test_contact_and_gap_force_agree_with_tables(scholtes):
    info, _ = scholtes
    pts = {p["gap_m"]: p for p in info["points"]}
    assert info["menisci_after_approach"]["menisci_with_force"] == 1
    for gap in (0.0, 1e-4):
        p = pts[gap]
        assert p["f_attr_N"] == pytest.approx(p["table_force_N"], rel=1e-6)   # YADE's own interpolation
        assert p["f_attr_N"] == pytest.approx(p["ly_force_N"], rel=0.05)     # the Laplace-Young bridge
    assert pts[0.0]["f_attr_N"] == pytest.approx(0.8574 * 2 * math.pi * GAMMA * R, rel=0.01)
    assert pts[-5e-6]["f_cap_N"] == pytest.approx(pts[0.0]["f_cap_N"], rel=1e-9)   # contact value overlapping


@requires_yade
@pytest.mark.yade
def test_bridge_breaks_at_its_rupture_distance(scholtes):
    info, rupt = scholtes
    pts = sorted(info["points"], key=lambda p: p["gap_m"])
    before = [p for p in pts if 0 < p["gap_m"] < rupt]
    beyond = [p for p in pts if p["gap_m"] > rupt]
    assert before[-1]["gap_m"] == pytest.approx(0.95 * rupt) and before[-1]["f_attr_N"] > 1e-5
    assert all(p["f_attr_N"] == 0.0 and not p["interaction"] for p in beyond)


@requires_yade
@pytest.mark.yade
def test_missing_tables_is_an_error_not_a_dry_run(run_yade, tmp_path):
    proc = run_yade(SCRIPT, "--law", "scholtes", "--tables-dir", tmp_path, "--out", tmp_path / "x.json",
                    timeout=60, check=False)
    assert_refused(proc, 2, ("M(r=1)", "capillary_tables.py generate"), tmp_path / "x.json")


@requires_yade
@pytest.mark.yade
def test_silent_dry_engine_is_caught_and_saved_scene_reloads(run_yade, tmp_path):
    """A raw engine built outside the tables folder runs dry: check_menisci raises; load_scene
    (O.load from the tables folder) and reload_tables bring the force back."""
    script = tmp_path / "dry.py"
    script.write_text(f"""
import sys
sys.path.insert(0, {str(REPO / 'yade_scripts')!r})
import capillary
from yade import O, utils
from yade.wrapper import *
def scene(cap):
    O.reset()
    O.materials.append(FrictMat(young=4e6, poisson=0.2, density=1300, frictionAngle=0.5))
    O.bodies.append(utils.sphere((0, 0, 0), {R}, fixed=True))
    O.bodies.append(utils.sphere((0, 0, 2 * {R} - 1e-7), {R}, fixed=True))
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_MindlinCapillaryPhys()],
                                 [Law2_ScGeom_MindlinPhys_Mindlin(neverErase=True)]), cap, NewtonIntegrator()]
    O.dt = 1e-6
    O.step(); O.step()
raw = Law2_ScGeom_CapillaryPhys_Capillarity(surfaceTension=0.0725, capillaryPressure=192.8)
scene(raw)
try:
    capillary.check_menisci(raw)
    print("DRY-NOT-CAUGHT")
except RuntimeError as err:
    print("CAUGHT", err)
capillary.reload_tables(raw)
O.step()
print("RELOADED", capillary.check_menisci(raw)["menisci_with_force"])
O.save({str(tmp_path / 's.yade')!r})
capillary.load_scene({str(tmp_path / 's.yade')!r})
O.step()
print("LOADED", capillary.check_menisci()["menisci_with_force"])
""")
    proc = run_yade(script, timeout=60, cwd=tmp_path)
    assert "CAUGHT capillary law runs dry" in proc.stdout
    assert "RELOADED 1" in proc.stdout and "LOADED 1" in proc.stdout


@requires_yade
@pytest.mark.yade
def test_bad_option_exits_2_with_one_line(run_yade, tmp_path):
    proc = run_yade(SCRIPT, "--law", "scholtes", "--gaps=-1", "--out", tmp_path / "x.json", timeout=60, check=False)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if "two_spheres.py: error" in ln]
    assert len(lines) == 1 and "--gaps must be in" in lines[0]
