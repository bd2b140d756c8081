"""analysis/jenike on synthetic yield-locus records of known materials: the known-answer verdict,
the flow function and b_crit in the summary and report, and a missing input."""
import functools
import json
import math
import shutil

import numpy as np
import pytest

from analysis.jenike import __main__ as jenike_main, compute as jenike_study, render as jenike_report, theory as jenike
from analysis.jenike import materials as jk_materials, outlets as jk_outlets
from analysis.core import silo_theory
from analysis.core.output import clean

#: the summaries hold 6 significant digits (analysis.core.output.JSON_DIGITS): a relative 5e-6 at most
JSON_REL = 1e-5


def _write_material(root, tag, cstar, K, c, phi_deg, pres=(0.183, 0.367, 0.55), box=0.06, steady=0.95, seed=1,
                    law=None, physics=None, sample=None):
    """Yield-locus records of a Mohr-Coulomb material tau = c + tan(phi) sigma (steady point 5 % below)."""
    mu = math.tan(math.radians(phi_deg))
    for pre in pres:
        s_pre = pre * 9.81 / box ** 2
        for f in (0.25, 0.5, 0.75):
            s = f * s_pre
            d = root / tag / f"cstar-{cstar:g}" / f"pre-{pre:g}kg" / f"load-{round(f * pre, 4):g}kg"
            d.mkdir(parents=True)
            meta = {"status": "complete", "cstar": cstar, "box_m": box, "seed": seed, "sigma_overburden_Pa": 0.0,
                    "sigma_n_at_peak_Pa": s, "tau_peak_Pa": c + mu * s,
                    "preshear": {"sigma_n_steady_Pa": s_pre, "tau_steady_Pa": steady * (c + mu * s_pre),
                                 "tau_steady_se_Pa": 20.0},
                    "physics": {"contact_law": law or ("scholtes" if cstar else "hertz"), "friction": {"phi_w_deg": 21.0},
                                "capillary": {"calibration": {"bridge_force_factor": K}} if cstar else None,
                                **(physics or {})}, **(sample or {})}
            (d / "meta.json").write_text(json.dumps(meta))


@pytest.fixture
def shear(tmp_path):
    root = tmp_path / "shear"
    root.mkdir()
    (root / "summary.json").write_text(json.dumps({"series": [
        {"tag": "low-dry", "cstar": 0.0, "peak": {"phi_deg": 40.0, "phi_se_deg": 1.0}}]}))
    silo = tmp_path / "silo.json"
    silo.write_text(json.dumps({"h_bed_m": 0.205, "mass_total_kg": 0.677}))
    return root, silo


def test_cohesionless_material_meets_the_known_answer(shear, tmp_path):
    root, silo = shear
    _write_material(root, "jenike-dry", 0.0, 0.0, 0.0, 40.0, steady=1.0)
    _write_material(root, "jenike-wet", 0.75, 14.0, 150.0, 38.0)
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo), "--figures", str(tmp_path), "--outlet-folders"]) == 0
    summary = json.loads((tmp_path / "jenike_summary.json").read_text())
    k = summary["known_answer"]
    assert k["delta_ok"] and k["sigma_c_ok"] and abs(k["d_delta_deg"]) < 1e-6
    assert summary["assumed"]["rho_b_kg_m3"] == pytest.approx(751.4, abs=1.0)
    wet = next(m for m in summary["materials"] if m["tag"] == "jenike-wet")
    assert wet["cstar_K"] == pytest.approx(10.5) and len(wet["loci"]) == 3
    sigma_c = 2 * 150.0 * math.cos(math.radians(38.0)) / (1 - math.sin(math.radians(38.0)))
    assert all(lc["values"]["sigma_c"] == pytest.approx(sigma_c, rel=JSON_REL) for lc in wet["loci"])
    assert wet["flow_function"]["a"] == pytest.approx(0.0, abs=1e-9)      # constant strength
    assert wet["b_crit"]["b_crit"] == pytest.approx(sigma_c / (summary["assumed"]["rho_b_kg_m3"] * 9.81), rel=1e-6)
    text = (tmp_path / "jenike.md").read_text()
    assert (tmp_path / "fig_jenike.png").read_bytes().startswith(b"\x89PNG")
    assert "criterion |d| <= 2 deg: **met**" in text and "jenike-wet, c* = 0.75, K = 14 (c* K = 10.5)" in text


def test_steady_state_angle_and_dilation_explain_a_delta_above_the_steady_line(shear, tmp_path):
    """A cohesionless material whose pre-shear runs 5 % below its failure line tan(30 deg): the diagnostic
    gives phi_ss = atan(0.95 tan 30 deg), every failure point atan(tan 30) - phi_ss above it, every steady point
    below the locus; a lid rising at tan(12 deg) per metre of shear gives psi = 12 deg."""
    root, silo = shear
    _write_material(root, "jenike-dry", 0.0, 0.0, 0.0, 30.0, steady=0.95)
    x = np.linspace(0.0, 0.006, 601)
    for meta in root.glob("jenike-dry/cstar-0/pre-*/load-*/meta.json"):
        m = json.loads(meta.read_text())
        meta.write_text(json.dumps({**m, "disp_peak_m": 0.003}))
        z = 0.03 + math.tan(math.radians(12.0)) * x
        np.savetxt(meta.parent / "shear.csv", np.column_stack([x, z]), delimiter=",", header="disp_m,plate_z_m",
                   comments="")
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                              "--figures", str(tmp_path), "--outlet-folders"]) == 0
    ss = json.loads((tmp_path / "jenike_summary.json").read_text())["known_answer"]["steady_state"]
    phi_ss = math.degrees(math.atan(0.95 * math.tan(math.radians(30.0))))
    assert ss["phi_ss_deg"] == pytest.approx(phi_ss, rel=JSON_REL) and ss["n_below_locus"] == ss["n_loci"] == 3
    assert [p["excess_deg"] for p in ss["points"]] == pytest.approx([30.0 - phi_ss] * 3, rel=JSON_REL, abs=1e-4)
    assert ss["psi_peak_deg"] == pytest.approx(12.0, abs=1e-6) and ss["n_psi"] == 9
    assert f"steady-state angle atan(tau_pre / sigma_pre) is {phi_ss:.1f}" in (tmp_path / "jenike.md").read_text()


def test_b_crit_with_delta_less_the_known_answers_bias(shear, tmp_path):
    """A wet material in the box of a cohesionless one whose delta lies above its steady-state angle: beside
    its b_crit, the one with its delta lowered by that excess, computed by jenike.b_crit."""
    root, silo = shear
    _write_material(root, "jenike-dry", 0.0, 0.0, 0.0, 30.0, steady=0.95)
    _write_material(root, "jenike-wet", 0.75, 14.0, 150.0, 38.0, steady=0.9)
    jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                       "--figures", str(tmp_path), "--outlet-folders"])
    summary = json.loads((tmp_path / "jenike_summary.json").read_text())
    k = summary["known_answer"]
    wet = next(m for m in summary["materials"] if m["tag"] == "jenike-wet")
    bias = k["delta_deg"] - k["steady_state"]["phi_ss_deg"]
    assert bias > 0.5
    bd = wet["b_crit_delta_less_bias"]
    assert bd["delta_bias_deg"] == pytest.approx(bias, rel=JSON_REL)
    direct = jenike.b_crit(wet["flow_function"], wet["delta_deg"] - bias, wet["delta_se_deg"], wet["phi_x_deg"],
                           summary["assumed"]["rho_b_kg_m3"], summary["hopper"]["theta_deg"],
                           summary["hopper"]["b_outlet_m"], phi_x_se=wet["phi_x_se_deg"])
    assert bd["b_crit"] == pytest.approx(direct["b_crit"], rel=JSON_REL)
    assert f"in this box ({bias:+.1f} deg): b_crit = {bd['b_crit'] * 100:.2f} cm" in (tmp_path / "jenike.md").read_text()


def test_a_cohesive_material_called_cohesionless_fails_the_check(shear, tmp_path):
    root, silo = shear
    _write_material(root, "jenike-dry", 0.0, 0.0, 300.0, 20.0)
    jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo), "--figures", str(tmp_path), "--outlet-folders"])
    k = json.loads((tmp_path / "jenike_summary.json").read_text())["known_answer"]
    assert not k["sigma_c_ok"] and not k["delta_ok"]


def test_missing_direct_shear_summary_is_a_one_line_error(shear, tmp_path, capsys):
    root, silo = shear
    (root / "summary.json").unlink()
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo), "--figures", str(tmp_path), "--outlet-folders"]) == 2
    assert "summary.json: no such file" in capsys.readouterr().err
    assert not (tmp_path / "jenike_summary.json").exists() and not (tmp_path / "fig_jenike.png").exists()


def test_wall_yield_locus_gives_phi_x_for_b_crit(shear, tmp_path):
    root, silo = shear
    _write_material(root, "jenike-wet", 0.75, 14.0, 150.0, 38.0)
    for load, ratio in ((0.183, 0.30), (0.367, 0.31), (0.55, 0.32)):
        d = root / "jenike-wall" / "cstar-0.75" / f"load-{load:g}kg"
        d.mkdir(parents=True)
        s = load * 9.81 / 0.06 ** 2
        d.joinpath("meta.json").write_text(json.dumps({"status": "complete", "wall_plate": True, "cstar": 0.75,
                                                       "sigma_wall_at_peak_Pa": s, "tau_peak_Pa": ratio * s,
                                                       "physics": {"capillary": {"calibration": {
                                                           "bridge_force_factor": 14.0}}}}))
    jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo), "--figures", str(tmp_path), "--outlet-folders"])
    (wet,) = json.loads((tmp_path / "jenike_summary.json").read_text())["materials"]
    expected = sum(math.degrees(math.atan(r)) for r in (0.30, 0.31, 0.32)) / 3
    assert wet["phi_x_source"] == "wall yield locus" and wet["phi_x_deg"] == pytest.approx(expected, rel=JSON_REL)
    assert wet["wall"]["n"] == 3 and wet["wall"]["phi_x_se_deg"] > 0
    assert "Wall friction angle phi_x = 17.2 deg (wall yield locus, 3 loads" in (tmp_path / "jenike.md").read_text()


def _silo_case(rec, name, K, b, seed, arched, walls="dry", stall=1.0, cstar=0.75, outcome=None):
    """A silo record rec/name/{meta.json, record.csv} with the outcome of one outcome case: emptied at T_d 0.8 s,
    or arched with 95 % of the bed left, or (`outcome`) still flowing at 2 s."""
    d = rec / name
    d.mkdir(parents=True)
    outcome = outcome or ("arched" if arched else "empty")
    t = [0.01 * i for i in range(201 if outcome != "empty" else 81)]
    gone = [min(x / 0.8, 0.05 if outcome == "arched" else 1.0) for x in t]
    if outcome == "t_max reached while flowing":
        gone = [x / 4.0 for x in t]
    d.joinpath("record.csv").write_text("t_s,h_m,mass_in_silo_kg,n_in_silo\n" + "".join(
        f"{x:.2f},{0.2 * (1 - g):.6f},{0.677 * (1 - g):.6f},{round(3000 * (1 - g))}\n" for x, g in zip(t, gone)))
    d.joinpath("meta.json").write_text(json.dumps({
        "status": "complete", "case": name, "cstar": cstar, "seed": seed, "h_bed_m": 0.2,
        "blocked": outcome == "arched", "sim_end_s": t[-1], "yade_version": "test", "git_commit": "test",
        "outcome": outcome, "T_d_s": 0.8 if outcome == "empty" else None,
        "inputs": {"contact_law": "scholtes", "walls": walls, "seed": seed, "record": {"stall_t_s": stall},
                   "geometry": {"outlet_w_m": b}, "capillary": {"calibration": {"bridge_force_factor": K}}}}))


def test_dem_critical_outlet_from_silo_records(shear, tmp_path):
    """Silo records at c* = 0.75: one per (c* K, width, seed), a stop-rule rerun of a seed not counted twice,
    other designs (wet walls) and other c* left out; the logistic b_DEM lies between the widths; a case still
    flowing at t_max counts as not arched, is named, and has no T_d."""
    root, silo = shear
    rec = tmp_path / "outlet"
    case = functools.partial(_silo_case, rec)
    for seed in range(1, 6):
        case(f"a{seed}", 15.0, 0.035, seed, True)
        case(f"b{seed}", 15.0, 0.05, seed, seed <= 2)
        case(f"c{seed}", 15.0, 0.06, seed, False, outcome="t_max reached while flowing" if seed == 5 else None)
    case("b1-stall5", 15.0, 0.05, 1, False, stall=5.0)       # a rerun of seed 1: not a sixth case
    case("w1", 15.0, 0.05, 1, False, walls="wet")
    case("o1", 20.0, 0.05, 1, True, cstar=0.5)
    jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                       "--figures", str(tmp_path), "--outlet-folders", str(rec)])
    cell = json.loads((tmp_path / "jenike_summary.json").read_text())["dem_critical_outlet"]["11.25"]
    assert cell["arched_of_n"] == {"0.035": [5, 5], "0.05": [2, 5], "0.06": [0, 5]}
    f = cell["fit"]
    assert 0.035 < f["lo"] < f["b50"] < f["hi"] < 0.06
    assert cell["T_d_s"]["0.05"] == pytest.approx([0.8, 0.0, 3]) and "0.035" not in cell["T_d_s"]
    assert cell["censored"] == {"0.06": 1} and cell["T_d_s"]["0.06"][2] == 4     # censored: not arched, no T_d
    text = (tmp_path / "jenike.md").read_text()
    assert "| 11.25 | 0.035: 5/5, 0.05: 2/5, 0.06: 0/5 |" in text and "0.05: 0.80 +- 0.00 (3)" in text
    assert "Cases still flowing at t_max (censored) count as not arched: 1 at c* K 11.25, 0.06 m." in text


OUTLET_TABLE = """# an outlet table
description          cstar  seed  force_factor  outlet  t_max  stall_t
OUT-K15-b0.035-s1    0.75   1     15.0          0.035   4.0    1.0
OUT-K15-b0.05-s1     0.75   1     15.0          0.05    4.0    1.0
OUT-K15-b0.05-s2     0.75   2     15.0          0.05    4.0    1.0
OUT-K20-b0.05-s1     0.75   1     20.0          0.05    4.0    1.0
"""


def test_mixed_widths_get_seeds_up_to_ten(tmp_path):
    """The follow-up rows: a width with 5 seeds of mixed outcomes gets seeds 6-10 (the seeds missing, not
    repeats); a width of one outcome, or with fewer than 5 seeds, gets none; the table reads as a sweep table."""
    import sweep_table
    rec = tmp_path / "outlet"
    for seed in range(1, 6):
        _silo_case(rec, f"OUT-K15-b0.035-s{seed}", 15.0, 0.035, seed, True)      # all arched
        _silo_case(rec, f"OUT-K15-b0.05-s{seed + (seed == 5)}", 15.0, 0.05, seed + (seed == 5), seed <= 2)
    for seed in range(1, 4):
        _silo_case(rec, f"OUT-K20-b0.05-s{seed}", 20.0, 0.05, seed, seed == 1)  # mixed, but 3 seeds only
    plan = tmp_path / "outlet.table"
    plan.write_text(OUTLET_TABLE)
    text = jk_outlets.mixed_followups(jk_outlets.outlet_outcomes([rec]), plan)
    table = tmp_path / "mixed.table"
    table.write_text(text)
    cases = sweep_table.read_table(table, sweep_table.silo_options())
    assert [desc for _, desc, _ in cases] == [f"OUT-K15-b0.05-s{s}" for s in (5, 7, 8, 9, 10)]
    assert cases[0][2] == ["--cstar", "0.75", "--seed", "5", "--force-factor", "15.0", "--outlet", "0.05",
                           "--t-max", "4.0", "--stall-t", "1.0"]
    for seed in (5, 7, 8, 9, 10):                 # with them in, the width has its 10 seeds: nothing more
        _silo_case(rec, f"OUT-K15-b0.05-s{seed}", 15.0, 0.05, seed, False)
    again = jk_outlets.mixed_followups(jk_outlets.outlet_outcomes([rec]), plan)
    assert again.splitlines() == ["description  cstar  seed  force_factor  outlet  t_max  stall_t"]


def test_seeds_of_a_material_are_pooled_for_the_known_answer(shear, tmp_path):
    """Three packing seeds of a 100 mm dry material (tags -s1..-s3, friction 38, 40, 42 deg) make one
    material of 9 loci; the known answer takes it (most seeds) against the pooled peak line of the
    same box's direct-shear seeds, not the 60 mm series; the scatter between seeds widens delta's se."""
    root, silo = shear
    _write_material(root, "jenike-dry", 0.0, 0.0, 0.0, 30.0, steady=1.0)
    series = [{"tag": "low-dry", "cstar": 0.0, "box_m": 0.06, "peak": {"phi_deg": 30.0, "phi_se_deg": 1.0}}]
    pres = (0.508, 1.019, 1.528)
    for seed, phi in ((1, 38.0), (2, 40.0), (3, 42.0)):
        _write_material(root, f"jenike-dry-b100-s{seed}", 0.0, 0.0, 0.0, phi, pres=pres, box=0.1, steady=1.0,
                        seed=seed)
        mu = math.tan(math.radians(phi))
        pts = [{"sigma_n_at_peak_Pa": s_, "tau_peak_Pa": mu * s_, "sigma_n_residual_Pa": s_,
                "tau_residual_Pa": 0.9 * mu * s_, "sigma_overburden_Pa": 0.0} for s_ in (500.0, 1000.0, 1500.0)]
        series.append({"tag": f"low-dry-b100-s{seed}", "cstar": 0.0, "box_m": 0.1, "points": pts,
                       "peak": {"phi_deg": phi, "phi_se_deg": 0.0}})
    (root / "summary.json").write_text(json.dumps({"series": series}))
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                              "--figures", str(tmp_path), "--outlet-folders"]) == 0
    summary = json.loads((tmp_path / "jenike_summary.json").read_text())
    pooled = next(m for m in summary["materials"] if m["tag"] == "jenike-dry-b100")
    assert pooled["seeds"] == [1, 2, 3] and len(pooled["loci"]) == 9 and pooled["loci"][0]["label"].startswith("s1 pre-")
    assert [m["tag"] for m in summary["materials"]] == ["jenike-dry", "jenike-dry-b100"]
    k = summary["known_answer"]
    assert k["material"] == "jenike-dry-b100/c*=0" and k["seeds"] == [1, 2, 3] and k["box_m"] == 0.1
    assert k["peak_series"] == "low-dry-b100-s1, low-dry-b100-s2, low-dry-b100-s3"
    mean_mu = sum(math.tan(math.radians(p)) for p in (38.0, 40.0, 42.0)) / 3
    assert k["peak_phi_deg"] == pytest.approx(math.degrees(math.atan(mean_mu)), rel=JSON_REL)
    assert k["peak_phi_se_deg"] > 0.5                   # the seeds' scatter, not the 0 of each series
    assert abs(k["d_delta_deg"]) < 0.5 and k["delta_ok"]
    # the packing is the replicate: delta's se is that of 3 seed means (sd 2 deg / sqrt 3), not of 9 loci
    assert pooled["delta_per_seed_deg"] == pytest.approx([38.0, 40.0, 42.0], abs=0.05)
    assert pooled["delta_se_deg"] == pytest.approx(2.0 / math.sqrt(3.0), rel=0.05)
    ff = pooled["flow_function"]
    assert [p["seed"] for p in ff["per_seed"]] == [1, 2, 3] and ff["n"] == 9
    assert ff["sigma_c0"] == pytest.approx(0.0, abs=1e-6) and ff["a"] == pytest.approx(0.0, abs=1e-9)
    assert "jenike-dry-b100, c* = 0, K = 0 (c* K = 0), law hertz, 100 mm box, seeds 1, 2, 3 pooled" in \
        (tmp_path / "jenike.md").read_text()


def test_a_pooled_flow_function_carries_the_scatter_between_seeds(shear, tmp_path):
    """Seeds of a wet material with cohesion 100, 150, 200 Pa: sigma_c0 is the mean of the seeds' and its
    se their scatter over sqrt 3 (each seed's own fit is exact, so only the packings differ)."""
    root, silo = shear
    for seed, c in ((1, 100.0), (2, 150.0), (3, 200.0)):
        _write_material(root, f"jenike-wet-s{seed}", 0.75, 14.0, c, 38.0, seed=seed)
    jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                       "--figures", str(tmp_path), "--outlet-folders"])
    (wet,) = json.loads((tmp_path / "jenike_summary.json").read_text())["materials"]
    k = 2 * math.cos(math.radians(38.0)) / (1 - math.sin(math.radians(38.0)))     # sigma_c per Pa of c
    ff = wet["flow_function"]
    assert wet["seeds"] == [1, 2, 3] and ff["sigma_c0"] == pytest.approx(150.0 * k, rel=1e-6)
    # at least the seeds' scatter; the fits' own se (under 1 Pa, against 118 Pa) adds only along a
    assert math.sqrt(ff["cov"][0][0]) == pytest.approx(50.0 * k / math.sqrt(3.0), rel=1e-3)
    rho_b = json.loads((tmp_path / "jenike_summary.json").read_text())["assumed"]["rho_b_kg_m3"]
    assert wet["b_crit"]["b_crit"] == pytest.approx(150.0 * k / (rho_b * 9.81), rel=0.05)


def test_the_pooled_covariance_covers_both_and_ignores_units():
    """cover_both is at least the seeds' scatter and the fits' covariance in every direction, equals the
    larger where one is larger everywhere, and rescaling a parameter (Pa to kPa) only rescales it."""
    between = np.array([[900.0, 0.2], [0.2, 0.001]])           # Pa^2, Pa, dimensionless^2
    within = np.array([[100.0, -0.5], [-0.5, 0.04]])
    cov = jk_materials.cover_both(between, within)
    for m in (between, within):
        assert np.linalg.eigvalsh(cov - m).min() > -1e-9
    assert jk_materials.cover_both(4.0 * within, within) == pytest.approx(4.0 * within)
    assert jk_materials.cover_both(between, np.zeros((2, 2))) == pytest.approx(between)
    d = np.diag([1e-3, 1.0])                                     # sigma_c0 in kPa
    assert jk_materials.cover_both(d @ between @ d, d @ within @ d) == pytest.approx(d @ cov @ d)


def _write_wall_locus(root, tag, law, walls, mu_w, K=14.0, cstar=0.75):
    """Wall yield-locus records tau = mu_w sigma_wall at three loads (shear_box.py --wall-plate)."""
    for load in (0.183, 0.367, 0.55):
        d = root / tag / f"cstar-{cstar:g}" / f"load-{load:g}kg"
        d.mkdir(parents=True)
        s = load * 9.81 / 0.06 ** 2
        (d / "meta.json").write_text(json.dumps({
            "status": "complete", "cstar": cstar, "wall_plate": True, "walls": walls, "sigma_wall_at_peak_Pa": s,
            "tau_peak_Pa": mu_w * s * (1.0 + 0.01 * load),
            "physics": {"contact_law": law, "capillary": {"calibration": {"bridge_force_factor": K}}}}))


@pytest.mark.parametrize("c_vcap, arched, verdicts", [
    # a strong constant-volume material: Jenike predicts arching for all; VD flows, VW undecided
    (300.0, {"SD": (2, 4), "SW": (5, 5), "VD": (0, 5), "VW": (1, 5)},
     {"SD": "pending", "SW": "agree", "VD": "conservative", "VW": "undecided"}),
    # a cohesionless one: Jenike predicts flow; the DEM flows with dry walls, arches with wet ones
    (0.0, {"SD": (5, 5), "SW": (5, 5), "VD": (0, 5), "VW": (5, 5)},
     {"SD": "agree", "SW": "agree", "VD": "agree", "VW": "unsafe"})])
def test_jenike_on_the_bridge_model_designs(shear, tmp_path, c_vcap, arched, verdicts):
    """Each design's b_crit takes its law's material and its own wall's phi_x, and is read against the
    design's P(arch) at the Fig. 1 outlet by the rule fixed before the runs; a wet wall raises phi_x."""
    root, silo = shear
    _write_material(root, "jenike-sch-K14", 0.75, 14.0, 300.0, 40.0, law="scholtes")
    _write_material(root, "jenike-vcap-K14", 0.75, 14.0, c_vcap, 40.0, steady=1.0, law="viscel-cap")
    for law, name in (("scholtes", "jenike-wall-K14"), ("viscel-cap", "jenike-wall-vcap-K14")):
        _write_wall_locus(root, name, law, "dry", 0.34)
        _write_wall_locus(root, name + "-wet", law, "wet", 0.50)
    cells = {f"{d}|10.5|0": {"n": n, "outcomes": {"arched": k, "empty": n - k},
                             "cases": [f"bridge-model/{d}-K14-c0.75-s{i}" for i in range(1, n + 1)]}
             for d, (k, n) in arched.items()}
    (tmp_path / "bm.json").write_text(json.dumps({"cells": cells}))
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                              "--figures", str(tmp_path), "--outlet-folders", "--bridge-summary",
                              str(tmp_path / "bm.json")]) == 0
    summary = json.loads((tmp_path / "jenike_summary.json").read_text())
    rows = {r["design"]: r for r in summary["designs"]}
    assert {d: r["verdict"].split(" ")[0] for d, r in rows.items()} == verdicts
    assert f"SW {verdicts['SW']}, VD {verdicts['VD']}, VW {verdicts['VW']}." in summary["sentence"]
    assert rows["SD"]["material"] == "jenike-sch-K14" and rows["VW"]["material"] == "jenike-vcap-K14"
    assert rows["SW"]["phi_x_deg"] == pytest.approx(math.degrees(math.atan(0.5)), abs=0.3)
    assert rows["SD"]["phi_x_deg"] == pytest.approx(math.degrees(math.atan(0.34)), abs=0.3)
    # a wet wall's larger phi_x narrows Jenike's mass-flow limit; the 8.7 deg hopper stays inside it
    assert rows["SW"]["mass_flow_theta_c_deg"] < rows["SD"]["mass_flow_theta_c_deg"] and rows["SW"]["mass_flow"]
    assert "## Jenike on the four bridge-model designs" in (tmp_path / "jenike.md").read_text()


def test_constant_adhesion_against_rumpf(shear, tmp_path):
    """The second known case: a hertz-adhesion material whose loci carry exactly Rumpf's cohesion (at the
    sample's porosity and the loci's phi) meets it with ratio 1; one with 0.3 x that cohesion does not."""
    root, silo = shear
    psd = {"d63_m": 0.0071, "n": 18.0}
    sample = {"n_particles": 359, "box_m": 0.06, "h_consolidated_m": 0.0332}
    gamma = 1.45                                          # N/m: c* = 1 x factor 20 x 0.0725
    d32 = jk_materials.sauter_diameter(psd)
    eps = jk_materials.sample_porosity({**sample, "physics": {"psd": psd}})
    assert 0.47 < eps < 0.49 and 0.0069 < d32 < 0.0071          # a narrow distribution: d32 just below d63
    c = jenike.rumpf_sigma_c(math.pi * d32 * gamma, d32, eps, 40.0)["c"]
    assert c == pytest.approx((1 - eps) / eps * math.pi * gamma / d32 * math.tan(math.radians(40.0)))
    _write_material(root, "jenike-dry", 0.0, 0.0, 0.0, 40.0, steady=1.0, physics={"psd": psd}, sample=sample,
                    pres=(0.367, 0.55, 0.733))
    phys = {"psd": psd, "capillary": {"gamma_eff_N_m": gamma, "calibration": {"bridge_force_factor": 20.0}}}
    for tag, factor in (("jenike-adh", 1.0), ("jenike-adh-weak", 0.3)):
        case = tmp_path / tag
        (case / "shear").mkdir(parents=True)
        (case / "shear" / "summary.json").write_text((root / "summary.json").read_text())
        shutil.copytree(root / "jenike-dry", case / "shear" / "jenike-dry")
        _write_material(case / "shear", tag, 1.0, 20.0, factor * c, 40.0, law="hertz-adhesion", physics=phys,
                        sample=sample, pres=(0.367, 0.55, 0.733))
        assert jenike_main.main(["--shear", str(case / "shear"), "--results", str(case), "--silo-record", str(silo),
                                  "--figures", str(case), "--outlet-folders"]) == 0
        ka = json.loads((case / "jenike_summary.json").read_text())["known_adhesion"]
        assert ka["material"] == f"{tag}/c*=1" and len(ka["loci"]) == 3
        assert ka["pull_off_N"] == pytest.approx(math.pi * d32 * gamma, rel=JSON_REL)
        assert all(r["ratio"] == pytest.approx(factor, rel=JSON_REL) for r in ka["loci"]), ka["loci"]
        assert ka["ok"] is (factor == 1.0)
        assert ("constant adhesion against Rumpf" in (case / "jenike.md").read_text())


def test_seeds_are_the_replicate_of_each_locus_and_a_seed_under_way_is_left_out(shear, tmp_path):
    """Two dry packings with apparent cohesions of +40 and -40 Pa (exact loci, so each locus's own se is
    ~0): each consolidation's sigma_c is their mean, 0, with the se of their scatter, so the known answer
    holds; a third seed with one locus of three is listed as under way and pooled nowhere."""
    root, silo = shear
    for seed, c in ((1, 40.0), (2, -40.0)):
        _write_material(root, f"jenike-dry-s{seed}", 0.0, 0.0, c, 40.0, steady=1.0, seed=seed)
    _write_material(root, "jenike-dry-s3", 0.0, 0.0, 500.0, 40.0, pres=(0.183,), steady=1.0, seed=3)
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                              "--figures", str(tmp_path), "--outlet-folders"]) == 0
    summary = json.loads((tmp_path / "jenike_summary.json").read_text())
    (dry,) = summary["materials"]
    assert dry["seeds"] == [1, 2] and dry["seeds_in_progress"] == [3] and len(dry["loci"]) == 6
    k = summary["known_answer"]
    per = k["sigma_c_per_consolidation"]
    assert [c["consolidation"] for c in per] == ["pre-0.183kg", "pre-0.367kg", "pre-0.55kg"]
    sc40 = 2 * 40.0 * math.cos(math.radians(40.0)) / (1 - math.sin(math.radians(40.0)))
    for c in per:
        assert c["n_seeds"] == 2 and c["sigma_c_Pa"] == pytest.approx(0.0, abs=1e-6)
        assert c["se_Pa"] == pytest.approx(sc40, rel=JSON_REL)          # sd of (+sc40, -sc40) / sqrt 2
    assert k["sigma_c_ok"] and k["seeds"] == [1, 2]
    text = (tmp_path / "jenike.md").read_text()
    assert "seeds 1, 2 pooled (seeds 3 under way: not all loci yet, left out)" in text
    assert "pre-0.183kg 0 +- " in text and "(2 seeds)" in text


def test_jenike_against_the_dem_verdicts_and_their_bounds():
    """compare(): conservative / unsafe / agree from the two 68 % intervals, an all-flowed cell as the bound
    b_DEM < narrowest width, a c* K without a Jenike b_crit left out; the report's table and counts."""
    def mat(cK, b, lo, hi, law="scholtes"):
        return {"tag": f"m{cK:g}", "cstar_K": cK, "psd": {"d63_m": 0.005}, "law": law,
                "b_crit": {"b_crit": b, "lo": lo, "hi": hi}}
    def cell(cK, fit, counts):
        return {"cstar_K": cK, "arched_of_n": counts, "fit": fit}
    fit = {"b50": 0.045, "lo": 0.04, "hi": 0.05}
    counts = {"0.035": [5, 5], "0.05": [4, 10], "0.06": [0, 5]}
    materials = [mat(5.0, 0.25, 0.20, 0.30), mat(7.5, 0.5, 0.4, 0.6, law="viscel-cap"),   # not the silo's law
                 mat(7.5, 0.02, 0.01, 0.03), mat(10.0, 0.05, 0.03, 0.07),
                 mat(15.0, 0.25, 0.2, 0.3)]
    cells = {"5": cell(5.0, fit, counts), "7.5": cell(7.5, fit, counts), "10": cell(10.0, fit, counts),
             "15": cell(15.0, {"b50": None, "lo": None, "hi": None, "all": "flowed"}, counts),
             "20": cell(20.0, fit, counts)}
    rows = jenike_study.compare(materials, cells)
    few = jenike_study.compare(materials, {"5": cell(5.0, fit, {**counts, "0.06": [0, 4]})})
    assert few[0]["verdict"] == "pending (6 cm has 4 of its 5 seeds; so far: conservative)"
    mixed = jenike_study.compare(materials, {"5": cell(5.0, fit, {**counts, "0.05": [2, 5], "0.06": [1, 8]})})
    assert mixed[0]["verdict"] == "pending (5 cm has 5 of its 10 seeds, 6 cm has 8 of its 10 seeds; so far: conservative)"
    assert jenike_report.short_verdict(mixed[0]["verdict"]) == "pending, so far conservative"
    # a width the table plans but no record has yet: the verdict waits for it too
    planned = jenike_study.compare(materials, {"5": cell(5.0, fit, counts)}, planned={5.0: {0.025, 0.035}})
    assert planned[0]["verdict"] == "pending (2.5 cm has 0 of its 5 seeds; so far: conservative)"
    assert jenike_report.short_verdict(rows[1]["verdict"]) == "unsafe"
    assert [r["cstar_K"] for r in rows] == [5.0, 7.5, 10.0, 15.0]
    assert [r["verdict"] for r in rows] == ["conservative", "unsafe", "agree within the intervals", "conservative"]
    assert rows[0]["ratio"] == pytest.approx(0.25 / 0.045)
    assert rows[0]["ratio_range"] == pytest.approx([0.20 / 0.05, 0.30 / 0.04])
    assert rows[0]["b_DEM_over_d63"] == pytest.approx(9.0)
    assert rows[3]["b_DEM_m"] is None and rows[3]["b_DEM_68_m"] == [0.0, 0.035]
    # every width arched: b_DEM > 6 cm only, so an overlap says the interval is open
    open_above = jenike_study.compare(materials, {"10": cell(10.0, {"b50": None, "lo": None, "hi": None,
                                                                    "all": "arched"}, counts)})
    assert open_above[0]["verdict"] == "agree within the intervals (b_DEM's is open above)"
    assert open_above[0]["b_DEM_68_m"] == [0.06, math.inf]
    assert jenike_report.short_verdict(f"pending (7 cm has 0 of its 5 seeds; so far: {open_above[0]['verdict']})") \
        == "pending, so far agree within the intervals (b_DEM's is open above)"
    assert rows[3]["ratio_range"][1] == math.inf
    text = "\n".join(jenike_report.comparison_section(clean(rows)))
    assert "| 5 | m5 | 25.00 [20.00, 30.00] | 4.50 [4.00, 5.00] | 5.6 [4.0, 7.5] | 9.0 | 50.0 | - | conservative |" in text
    assert "| 15 | m15 | 25.00 [20.00, 30.00] | - [0.00, 3.50] | - [5.7, open] |" in text
    assert "2 of 4 c* K conservative, 1 unsafe, 0 pending." in text
    assert "no trend can be claimed" in text
    assert "b_crit / b_DEM 5.6 at b_DEM = 9.0 d63 (below 10 d63, where discreteness dominates)" in text
    assert "Where every width arched" not in text
    # an all-arched cell: b_DEM above the widest width, which the silo's section caps
    arched = jenike_study.compare(materials, {"15": cell(15.0, {"b50": None, "lo": None, "hi": None, "all": "arched"},
                                                         counts)})
    assert arched[0]["b_DEM_68_m"] == [0.06, math.inf]
    text = "\n".join(jenike_report.comparison_section(clean(arched)))
    assert "Where every width arched (c* K 15), b_DEM lies above the widest width tried" in text
    assert "its section is 7.3 cm wide" in text


def test_adhesion_ratio_se_carries_the_dry_seeds_scatter():
    """One adhesion packing against two dry seeds 200 Pa apart: the part's se is the spread of one packing
    (their sd) and the se of their mean, over Rumpf's sigma_c; the adhesion's own fit se wins when larger."""
    def locus(label, sc, se):
        return {"label": label, "ok": True, "values": {"sigma_c": sc, "phi_i_deg": 40.0}, "se": {"sigma_c": se}}
    dry = {"tag": "jenike-dry", "loci": [locus("s1 pre-0.367kg", 100.0, 10.0), locus("s2 pre-0.367kg", 300.0, 10.0)]}
    for own_se in (10.0, 500.0):
        wet = {"tag": "jenike-adh", "law": "hertz-adhesion", "cstar": 1.0, "cstar_K": 10.0, "seeds": [1],
               "gamma_eff_N_m": 1.0, "psd": {"d63_m": 0.0071, "n": 18.0}, "porosity_per_locus": [0.48],
               "loci": [locus("pre-0.367kg", 2000.0, own_se)]}
        (r,) = jk_materials.adhesion_known_answer([wet], dry)["loci"]
        sd = math.sqrt(2.0) * 100.0                       # the dry seeds' sd: 141 Pa
        one = max(own_se, sd)
        assert r["dry_sigma_c_Pa"] == pytest.approx(200.0)
        assert r["ratio_se"] == pytest.approx(math.sqrt(one ** 2 + sd ** 2 / 2) / r["rumpf_sigma_c_Pa"])


def test_b_crit_less_the_dry_packings_strength(shear, tmp_path):
    """A wet material whose loci are the dry packing's plus a cohesion: b_crit_net is computed from the flow
    function less the dry one's, so a dry packing with an apparent strength lowers it, one with none does not."""
    root, silo = shear
    _write_material(root, "jenike-dry", 0.0, 0.0, 0.0, 40.0, steady=1.0)
    _write_material(root, "jenike-sch-K10", 0.75, 10.0, 400.0, 40.0, steady=1.0)
    args = ["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo), "--figures", str(tmp_path),
            "--outlet-folders"]
    assert jenike_main.main(args) == 0
    (wet,) = [m for m in json.loads((tmp_path / "jenike_summary.json").read_text())["materials"] if m["cstar_K"] > 0]
    assert wet["b_crit_net"]["b_crit"] == pytest.approx(wet["b_crit"]["b_crit"], rel=1e-3)
    shutil.rmtree(root / "jenike-dry")
    _write_material(root, "jenike-dry", 0.0, 0.0, 200.0, 40.0, steady=1.0)     # an apparent strength of its own
    assert jenike_main.main(args) == 0
    (wet2,) = [m for m in json.loads((tmp_path / "jenike_summary.json").read_text())["materials"] if m["cstar_K"] > 0]
    assert wet2["b_crit"]["b_crit"] == pytest.approx(wet["b_crit"]["b_crit"])
    assert 0.3 * wet["b_crit"]["b_crit"] < wet2["b_crit_net"]["b_crit"] < 0.7 * wet["b_crit"]["b_crit"]
    assert "Less the cohesionless packing's apparent strength" in (tmp_path / "jenike.md").read_text()


@pytest.mark.parametrize("c_b100, n_seeds, reading", [(0.0, 3, "box"), (200.0, 3, "procedure"),
                                                      (50.0, 3, "partly the box"), (0.0, 2, "pending")])
def test_the_larger_box_reads_the_known_answers_failure(shear, tmp_path, c_b100, n_seeds, reading):
    """A 60 mm packing with an apparent cohesion of 200 Pa fails its known answer; the 100 mm box's seeds
    say why, by the rule fixed before they ran: no strength there (the box's), as much (the procedure's),
    a quarter of it (partly the box), or too few seeds to say."""
    root, silo = shear
    (root / "summary.json").write_text(json.dumps({"series": [
        {"tag": "low-dry", "cstar": 0.0, "box_m": 0.06, "peak": {"phi_deg": 40.0, "phi_se_deg": 1.0}},
        {"tag": "low-dry-b100", "cstar": 0.0, "box_m": 0.1, "peak": {"phi_deg": 40.0, "phi_se_deg": 1.0}}]}))
    for seed in range(1, 6):
        _write_material(root, "jenike-dry" + ("" if seed == 1 else f"-s{seed}"), 0.0, 0.0, 200.0, 40.0,
                        steady=1.0, seed=seed)
    for seed in range(1, n_seeds + 1):
        _write_material(root, "jenike-dry-b100" + ("" if seed == 1 else f"-s{seed}"), 0.0, 0.0, c_b100, 40.0,
                        steady=1.0, box=0.1, seed=seed,
                        pres=tuple(round(x * (100 / 60) ** 2, 3) for x in (0.183, 0.367, 0.55)))
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                              "--figures", str(tmp_path), "--outlet-folders"]) == 0
    s = json.loads((tmp_path / "jenike_summary.json").read_text())
    assert s["known_answer"]["box_m"] == 0.06 and not s["known_answer"]["sigma_c_ok"]
    (other,) = s["known_answer_other_boxes"]
    assert other["reading"]["reading"] == reading
    assert "What it says of the 60 mm box" in (tmp_path / "jenike.md").read_text()


def test_a_cohesionless_packing_in_another_box_gets_its_own_known_answer(shear, tmp_path):
    """jenike-dry (60 mm, peak series low-dry) and jenike-dry-b100 (100 mm, low-dry-b100): each is checked
    against its own box's peak; the one with the most seeds stays the known answer."""
    root, silo = shear
    (root / "summary.json").write_text(json.dumps({"series": [
        {"tag": "low-dry", "cstar": 0.0, "box_m": 0.06, "peak": {"phi_deg": 40.0, "phi_se_deg": 1.0}},
        {"tag": "low-dry-b100", "cstar": 0.0, "box_m": 0.1, "peak": {"phi_deg": 30.0, "phi_se_deg": 1.0}}]}))
    for seed in (1, 2):
        _write_material(root, "jenike-dry" + ("" if seed == 1 else f"-s{seed}"), 0.0, 0.0, 0.0, 40.0, steady=1.0,
                        seed=seed)
    _write_material(root, "jenike-dry-b100", 0.0, 0.0, 0.0, 40.0, steady=1.0, box=0.1,
                    pres=tuple(round(x * (100 / 60) ** 2, 3) for x in (0.183, 0.367, 0.55)))
    assert jenike_main.main(["--shear", str(root), "--results", str(tmp_path), "--silo-record", str(silo),
                              "--figures", str(tmp_path), "--outlet-folders"]) == 0
    s = json.loads((tmp_path / "jenike_summary.json").read_text())
    assert s["known_answer"]["box_m"] == 0.06 and s["known_answer"]["delta_ok"]
    (other,) = s["known_answer_other_boxes"]
    assert other["box_m"] == 0.1 and other["peak_series"] == "low-dry-b100"
    assert other["d_delta_deg"] == pytest.approx(10.0, abs=0.5) and not other["delta_ok"]
    assert "## The procedure on a material with a known answer (cohesionless packing, 100 mm box)" in \
        (tmp_path / "jenike.md").read_text()


def test_the_findings_sentence_pairs_each_b_crit_with_its_b_dem():
    """With a comparison, the sentence gives each c* K's b_crit beside its b_DEM (a value, or the bound where
    every width had one outcome) and its verdict; without one, the range of b_crit."""
    mat = {"tag": "m", "law": "scholtes", "cstar_K": 7.5, "b_crit": {"b_crit": 0.2}}
    rows = [{"cstar_K": 7.5, "b_crit_m": 0.2026, "b_DEM_m": None, "b_DEM_68_m": [0.0, 0.035], "ratio": None,
             "verdict": "pending (2 of 5 seeds at 3.5 cm; so far: conservative)"},
            {"cstar_K": 11.25, "b_crit_m": 0.2421, "b_DEM_m": 0.0472, "b_DEM_68_m": [0.0447, 0.0501], "ratio": 5.13,
             "verdict": "conservative"},
            {"cstar_K": 15.0, "b_crit_m": 0.283, "b_DEM_m": None, "b_DEM_68_m": [0.06, None], "ratio": None,
             "verdict": "agree within the intervals"}]
    summary = {"materials": [mat], "hopper": {"b_outlet_m": 0.0425}, "comparison": rows}
    text = jenike_report.sentence(summary)
    assert ("asks, against the DEM silo's critical outlet b_DEM, for 20.26 cm at c* K 7.5 against < 3.50 cm "
            "(pending, so far conservative), 24.21 cm at c* K 11.25 against 4.72 cm (5.1 times b_DEM; conservative), "
            "28.30 cm at c* K 15 against > 6.00 cm (agree within the intervals).") in text
    assert "asks for an outlet of 20.00-20.00 cm at c* K = 7.5-7.5" in jenike_report.sentence(dict(summary, comparison=[]))
    dry = {"width_m": 0.025, "cstar_K": 7.5, "dry": [4, 5, 0.5, 0.95], "wet": [5, 5, 0.69, 1.0], "fisher_p": 0.5,
           "reading": "discrete clogging: the dry packing arches as often"}
    assert ("(agree within the intervals); the dry packing at 2.5 cm arched in 4 of 5 seeds against 5 of 5 at "
            "c* K 7.5 (p = 0.50: discrete clogging).") in jenike_report.sentence(dict(summary, dry_control=[dry]))


def test_b_crit_at_each_tried_widths_own_half_angle():
    """The silo keeps its section (7.3 cm) and hopper height (10 cm), so a width b has the half-angle
    atan((W - b) / 2 h); at the Fig. 1 outlet the estimate is the verdict's b_crit, and the report's line
    gives the span."""
    geom = silo_theory.Geometry()
    ff = {"sigma_c0": 1500.0, "a": 0.1, "cov": [[1e4, 0.0], [0.0, 1e-4]]}
    m = {"tag": "m", "law": "scholtes", "cstar_K": 11.25, "flow_function": ff, "delta_deg": 50.0,
         "delta_se_deg": 1.0, "phi_x_deg": 18.7}
    m["b_crit"] = jenike.b_crit(ff, 50.0, 1.0, 18.7, 750.0, geom.theta_deg, geom.b_outlet, draws=2)
    cells = {"11.25": {"cstar_K": 11.25, "arched_of_n": {"0.035": [5, 5], "0.0425": [6, 10], "0.06": [0, 5]}}}
    (row,) = jenike_study.b_crit_at_own_half_angles([m], cells, 750.0, geom)
    thetas = [w["theta_deg"] for w in row["widths"]]
    assert thetas == pytest.approx([math.degrees(math.atan((0.073 - b) / 0.2)) for b in (0.035, 0.0425, 0.06)])
    assert row["widths"][1]["b_crit_m"] == pytest.approx(m["b_crit"]["b_crit"])
    assert row["widths"][0]["b_crit_m"] != row["widths"][2]["b_crit_m"]          # the angle enters
    text = "\n".join(jenike_report.half_angle_lines([row]))
    assert "c* K 11.25: " in text and "at half-angles 3.7-10.8 deg" in text
    assert jenike_report.half_angle_lines([]) == []


def test_planned_widths_come_from_the_outlet_table(tmp_path, capsys):
    """The table's rows at the campaign's c* give {c* K: widths}; a missing table gives none; a broken one
    is named in one line before the analysis starts (exit 2)."""
    table = tmp_path / "t.table"
    table.write_text("description cstar seed force_factor outlet\n"
                     "a-s1 0.75 1 10 0.03\na-s2 0.75 2 10 0.03\nb-s1 0.75 1 20 0.07\nc-s1 1.0 1 10 0.05\n")
    assert jk_outlets.planned_widths(table) == {7.5: {0.03}, 15.0: {0.07}}
    assert jk_outlets.planned_widths(tmp_path / "none.table") == {}
    bad = tmp_path / "bad.table"
    bad.write_text("description cstar seed force_factor outlet\na-s1 0.75 1\n")
    assert jenike_main.main(["--outlet-table", str(bad), "--results", str(tmp_path), "--figures", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--outlet-table" in err and len(err.strip().splitlines()) == 1 and not list(tmp_path.glob("*.json"))


def test_the_comparison_takes_b_crit_from_the_box_whose_known_answer_is_met():
    """At one c* K with a 60 mm and a 100 mm material: the smallest box while the preferred box has fewer than
    KNOWN_BOX_SEEDS seeds, the preferred one once it has them; the other is kept beside it and named."""
    def mat(box, seeds, b):
        return {"tag": f"m{box * 1000:g}", "cstar_K": 11.25, "law": "scholtes", "box_m": box, "seeds": seeds,
                "psd": {"d63_m": 0.007}, "b_crit": {"b_crit": b, "lo": b - 0.05, "hi": b + 0.05}}
    cells = {"11.25": {"cstar_K": 11.25, "arched_of_n": {"0.035": [5, 5], "0.06": [0, 5]},
                       "fit": {"b50": 0.047, "lo": 0.045, "hi": 0.05}}}
    small, large = mat(0.06, [1, 2, 3], 0.11), mat(0.1, [1, 2], 0.2)
    (r,) = jenike_study.compare([small, large], cells, prefer_box=0.1)
    assert r["material"] == "m60" and [x["material"] for x in r["other_boxes"]] == ["m100"]
    large["seeds"] = [1, 2, 3]
    (r,) = jenike_study.compare([small, large], cells, prefer_box=0.1)
    assert r["material"] == "m100" and r["b_crit_m"] == 0.2 and r["other_boxes"][0]["material"] == "m60"
    assert jenike_study.compare([small, large], cells)[0]["material"] == "m60"        # no preference: smallest
    text = "\n".join(jenike_report.comparison_section(clean([r])))
    assert "c* K 11.25 takes m100 (100 mm box), and m60 (60 mm box, seeds 1, 2, 3) gives 11.00 [6.00, 16.00] cm" in text


def test_beverloo_on_the_emptied_outlet_cases(tmp_path):
    """Emptied cases' record.csv discharged at Beverloo's rate (b0 = 9 mm, C = 0.6): the fit over their steady
    rates recovers b0 and C; arched cases and a width of one seed add nothing to it; the report gives b0 in
    d63 units."""
    rec = tmp_path / "outlet"
    rho_b, mass = 751.0, 0.68
    for b in (0.035, 0.0425, 0.05):
        for seed in (1, 2):
            _silo_case(rec, f"OUT-K10-b{b}-s{seed}", 10.0, b, seed, False)
            rate = 0.6 * rho_b * math.sqrt(silo_theory.paper.G) * (b - 0.009) ** 2.5
            t = np.linspace(0.0, mass / rate, 50)
            rows = "".join(f"{x:.6f},0.2,{max(mass - rate * x, 0.0):.6f},{round(3000 * max(1 - rate * x / mass, 0))}\n"
                           for x in t)
            case = rec / f"OUT-K10-b{b}-s{seed}"
            (case / "record.csv").write_text("t_s,h_m,mass_in_silo_kg,n_in_silo\n" + rows)
            meta = json.loads((case / "meta.json").read_text())
            meta["sim_end_s"] = meta["T_d_s"] = round(float(t[-1]), 6) + 1e-6
            (case / "meta.json").write_text(json.dumps(meta))
    _silo_case(rec, "OUT-K10-b0.03-s1", 10.0, 0.03, 1, True)
    cell = jk_outlets.dem_critical_outlets(jk_outlets.outlet_outcomes([rec]), (7.5,), rho_b)["7.5"]
    f = cell["beverloo"]
    assert f["b0_m"] == pytest.approx(0.009, rel=1e-3) and f["C"] == pytest.approx(0.6, rel=1e-3)
    assert (f["n"], f["widths"]) == (6, 3)
    line = jenike_report.beverloo_lines({"materials": [{"psd": {"d63_m": 0.006}}], "dem_critical_outlet": {"7.5": cell}})
    assert "c* K 7.5: b0 = 9.0 mm [9.0, 9.0] = 1.50 d63 [1.50, 1.50], C = 0.60" in line[0]
    assert jenike_report.beverloo_lines({"materials": [], "dem_critical_outlet": {"7.5": {"beverloo": None}}}) == []


@pytest.mark.parametrize("k_wet, k_dry, n_dry, reading", [
    (5, 0, 5, "the arch needs the bridges"),
    (3, 4, 5, "discrete clogging: the dry packing arches as often"),
    (3, 1, 5, "undecided"),
    (5, 0, 4, "pending")])
def test_the_dry_control_reads_by_its_rule(tmp_path, k_wet, k_dry, n_dry, reading):
    """The dry packing's records (c* = 0) form the c* K 0 cell; against c* K 7.5 at a width where the wet one
    arched: bridges needed when the wet one arches more often (one-sided Fisher p < 0.05), discrete clogging when
    the dry one arches as often, else undecided; pending below 5 seeds; a width where the wet one never arched is
    left out."""
    rec = tmp_path / "outlet"
    for seed in range(1, 6):
        _silo_case(rec, f"OUT-K10-b0.025-s{seed}", 10.0, 0.025, seed, seed <= k_wet)
        _silo_case(rec, f"OUT-K10-b0.035-s{seed}", 10.0, 0.035, seed, False)
        _silo_case(rec, f"OUT-K0-b0.035-s{seed}", 1.0, 0.035, seed, False, cstar=0.0)
    for seed in range(1, n_dry + 1):
        _silo_case(rec, f"OUT-K0-b0.025-s{seed}", 1.0, 0.025, seed, seed <= k_dry, cstar=0.0)
    cells = jk_outlets.outlet_outcomes([rec])
    dry = jk_outlets.dem_critical_outlets(cells, (0.0,), 751.0)
    wet = jk_outlets.dem_critical_outlets(cells, (7.5,), 751.0)
    assert dry["0"]["arched_of_n"] == {"0.025": [k_dry, n_dry], "0.035": [0, 5]}
    (row,) = jk_outlets.dry_control(dry, wet)
    assert row["width_m"] == 0.025 and row["reading"] == reading
    assert row["dry"][:2] == [k_dry, n_dry] and row["wet"][:2] == [k_wet, 5]
    assert row["dry"][2] <= k_dry / n_dry <= row["dry"][3]
    line = jenike_report.dry_control_lines([row])[0]
    assert f"either side. At 2.5 cm the dry packing arched in {k_dry}/{n_dry} (" in line and line.endswith(reading + ".")


def test_figure_marks_a_b_crit_wider_than_the_silo_as_off_it(tmp_path, monkeypatch):
    """fig_jenike's axis ends a little above the section width (the widest outlet the silo can have); a
    b_crit above the frame is an arrow at its top with the value printed, never a point far off the silo."""
    from analysis.core import paper
    got = {}
    monkeypatch.setattr(jenike_report, "save_figure", lambda fig, *a, **k: got.setdefault("fig", fig))
    bc = lambda b, lo, hi: {"b_crit": b, "lo": lo, "hi": hi}           # noqa: E731
    law = sorted(jk_materials.SCENE_LAWS)[0]
    summary = {"materials": [{"law": law, "box_m": 0.06, "cstar_K": 7.5, "b_crit": bc(0.284, 0.21, 0.34)},
                             {"law": law, "box_m": 0.06, "cstar_K": 10.5, "b_crit": bc(0.042, 0.0, 0.23)}],
               "dem_critical_outlet": {"7.5": {"cstar_K": 7.5, "fit": {"b50": 0.03, "lo": 0.029, "hi": 0.031}}},
               "hopper": {"b_outlet_m": 0.0425}}
    jenike_report.figure(summary, tmp_path / "fig_jenike.png")
    ax = got["fig"].axes[0]
    top = ax.get_ylim()[1]
    assert 100 * paper.W_SECTION_M < top <= 2 * 100 * paper.W_SECTION_M
    assert "28.4 cm" in [t.get_text() for t in ax.texts]
    ys = [y for line in ax.get_lines() for y in line.get_ydata()]
    assert max(ys) <= top
    labels = [t.get_text() for t in got["fig"].legends[0].get_texts()]
    assert any("off the silo" in t for t in labels) and any("above the frame" in t for t in labels)
