"""Jenike's design rule against the DEM silo: flow functions from the virtual shear tests, b_crit(c* K).

Reads the yield-locus tests (yade_scripts/calibration.py yield-loci) under results/shear/jenike-*/:
one material per <tag>/cstar-<c>/ folder (the packing seeds <tag>-s<N> of one box side pooled into one),
one yield locus per pre-<P>kg/ folder, one failure point per load-<L>kg/meta.json. Writes
results/jenike_summary.json (compute), results/jenike.md and figures/fig_jenike.png (rendered by render.py from the
summary only):

* per locus: sigma_pre, tau_pre and the failure points (normal stresses include the weight of the
  sample above the shear plane), c, phi_i, sigma_1, sigma_c, delta with standard errors (theory.py);
* per material: the flow function sigma_c = sigma_c0 + a sigma_1, and Jenike's b_crit for the Fig. 1
  hopper with its 68 % interval;
* the DEM's critical outlet b_DEM per c* K from the outlet campaign's P(arch), and beside it Beverloo's law
  fitted to the emptied cases' steady discharge rates;
* the known-answer check of the procedure on the cohesionless material: sigma_c within 2 se of 0 and
  delta within 2 deg of the peak friction angle of the direct-shear series at the same stresses
  (results/shear/summary.json, series `low-dry`).

Inputs of b_crit not measured here are named in the summary ("assumed"): the wall friction angle
phi_x is from the material's wall yield locus (shear_box.py --wall-plate, a jenike-wall* series) or, where
none was run, the contact's wall friction (params' phi_w of the record); the bulk density is the DEM silo's (mass / bed volume of the c* = 0 record).
Run: python3 -m analysis.jenike [--shear results/shear] [--results results]
"""
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np

from ..core import records, silo_theory
from ..core.stats import clopper_pearson
from . import theory as jenike
from .materials import (KNOWN_ADHESION_FACTOR, KNOWN_BOX_SEEDS, KNOWN_DELTA_TOL_DEG, KNOWN_SIGMA_C_SE, SCENE_LAWS,
                        adhesion_known_answer, box_reading, known_answer, load_materials, seeds_flow_function,
                        wall_friction, weighted_mean)
from .outlets import (DRY_SILO_RECORD, OUTLET_CSTAR_K, OUTLET_FOLDERS, OUTLET_MIN_SEEDS, OUTLET_MIXED_SEEDS,
                      OUTLET_TABLE, dem_critical_outlets, dem_outlet_bounds, dry_bulk_density, dry_control,
                      outlet_outcomes, planned_widths)


#: the bridge-model designs (results/bridge_model.md) as (contact law, walls), read against Jenike at the Fig. 1
#: outlet at DESIGNS_CSTAR_K (c* 0.75, K 14), where each has its seeds (rule: results/shear/README.md)
DESIGNS = {"SD": ("scholtes", "dry"), "SW": ("scholtes", "wet"), "VD": ("viscel-cap", "dry"),
           "VW": ("viscel-cap", "wet")}
DESIGNS_CSTAR_K = 10.5
DESIGN_MIN_SEEDS = 5
BRIDGE_SUMMARY = "results/bridge_model_summary.json"


def design_rows(materials, shear, cells, rho_b, geom):
    """Jenike against each bridge-model design (DESIGNS) at DESIGNS_CSTAR_K and the Fig. 1 outlet b, by the rule
    fixed before the runs (results/shear/README.md): Jenike predicts arching when b_crit's 68 % interval (the
    design's material, its own wall's phi_x) lies wholly above b, flow when wholly below; the DEM arches when
    the 68 % Clopper-Pearson interval of the cell's P(arch) lies wholly above 0.5, flows when wholly below;
    agree / conservative (Jenike arching, DEM flowing) / unsafe (the reverse) / undecided; pending while an
    input is missing or the cell has fewer than DESIGN_MIN_SEEDS seeds. `cells` are bridge_model_summary's."""
    b, rows = geom.b_outlet, []
    for design, (law, walls) in DESIGNS.items():
        m = next((m for m in materials if m["law"] == law and abs(m["cstar_K"] - DESIGNS_CSTAR_K) < 1e-9
                  and m.get("flow_function") and "delta_deg" in m), None)
        wall = wall_friction(shear, m["cstar"], m["K"], walls, law) if m else None
        bc = jenike.b_crit(m["flow_function"], m["delta_deg"], m["delta_se_deg"], wall["phi_x_deg"], rho_b,
                           geom.theta_deg, b, phi_x_se=wall["phi_x_se_deg"]) if wall else None
        jen = None if bc is None else "arching" if bc["lo"] > b else "flow" if bc["hi"] < b else "undecided"
        # beside the rule: whether Jenike puts this hopper in mass flow, the regime his arching rule is for
        theta_c = jenike.mass_flow_theta_c(m["delta_deg"], min(wall["phi_x_deg"], m["delta_deg"])) if wall else None
        cell = cells.get(f"{design}|{DESIGNS_CSTAR_K:g}|0")
        k = sum(cell["outcomes"].get(o, 0) for o in records.ARCHED) if cell else 0
        n = cell["n"] if cell else 0
        p, lo, hi = clopper_pearson(k, n, 0.68)
        dem = None if n < DESIGN_MIN_SEEDS else "arches" if lo > 0.5 else "flows" if hi < 0.5 else "undecided"
        missing = [what for what, x in (("the material's loci", m), ("its wall locus", wall),
                                        (f"{DESIGN_MIN_SEEDS} DEM seeds ({n} so far)", dem)) if x is None]
        verdict = (f"pending ({', '.join(missing)})" if missing else
                   "undecided" if "undecided" in (jen, dem) else
                   "agree" if (jen == "arching") == (dem == "arches") else
                   "conservative" if jen == "arching" else "unsafe")
        cell_cstar = sorted({float(c) for c in re.findall(r"-c([0-9.]+)-", " ".join(cell["cases"]))}) if cell else []
        rows.append({"design": design, "law": law, "walls": walls, "cstar_K": DESIGNS_CSTAR_K, "cell_cstar": cell_cstar,
                     "material": m["tag"] if m else None, "phi_x_deg": wall["phi_x_deg"] if wall else None,
                     "phi_x_se_deg": wall["phi_x_se_deg"] if wall else None, "b_crit": bc, "jenike": jen,
                     "mass_flow_theta_c_deg": theta_c,
                     "mass_flow": None if theta_c is None else geom.theta_deg < theta_c,
                     "arched_of_n": [k, n], "p_arch": p, "p_arch_68": [lo, hi], "dem": dem, "verdict": verdict})
    return rows


def compare(materials, dem_cells, planned=None, prefer_box=None):
    """Jenike's b_crit against the DEM's b_DEM at each c* K that has both, with the verdict fixed before the
    outlet campaign: Jenike is conservative where his 68 % interval lies wholly above b_DEM's (the rule asks for a
    wider outlet than the silo needs), unsafe where wholly below, else the two agree within their intervals;
    pending while a width has fewer than OUTLET_MIN_SEEDS seeds, or OUTLET_MIXED_SEEDS where its outcomes are
    mixed, or a width of `planned` ({c* K: widths}, planned_widths) has no record yet; an agreement with a b_DEM
    known only as a bound (one outcome at every width) says its interval is open. The material is
    compared_material's (prefer_box); another box's b_crit at the same c* K is kept beside it. The
    gap is b_crit / b_DEM (its range from the two intervals); the widths also in units of the particles' d63."""
    rows = []
    for cell in dem_cells.values():
        dem = dem_outlet_bounds(cell)
        m = compared_material(materials, cell["cstar_K"], prefer_box)
        if dem is None or m is None:
            continue
        others = [{"material": x["tag"], "box_m": x.get("box_m"), "seeds": x.get("seeds"), "b_crit_m": x["b_crit"]["b_crit"],
                   "b_crit_68_m": [x["b_crit"]["lo"], x["b_crit"]["hi"]]}
                  for x in scene_materials_at(materials, cell["cstar_K"]) if x is not m]
        b50, lo, hi = dem
        bc = m["b_crit"]
        verdict = "conservative" if bc["lo"] > hi else "unsafe" if bc["hi"] < lo else "agree within the intervals"
        if verdict.startswith("agree") and b50 is None:     # one outcome at every width: b_DEM is a bound only
            verdict += f" (b_DEM's is open {'above' if hi == math.inf else 'below'})"
        counts = {f"{b:g}": [0, 0] for b in (planned or {}).get(round(cell["cstar_K"], 6), ())}
        counts.update(cell["arched_of_n"])
        need = {b: OUTLET_MIXED_SEEDS if 0 < k < n else OUTLET_MIN_SEEDS for b, (k, n) in counts.items()}
        short = [f"{float(b) * 100:g} cm has {n} of its {need[b]} seeds" for b, (_, n) in
                 sorted(counts.items(), key=lambda kv: float(kv[0])) if n < need[b]]
        if short:
            verdict = f"pending ({', '.join(short)}; so far: {verdict})"
        d63 = (m.get("psd") or {}).get("d63_m")
        rows.append({"cstar_K": cell["cstar_K"], "material": m["tag"], "box_m": m.get("box_m"), "other_boxes": others,
                     "b_crit_m": bc["b_crit"],
                     "b_crit_68_m": [bc["lo"], bc["hi"]], "b_DEM_m": b50, "b_DEM_68_m": [lo, hi], "verdict": verdict,
                     "ratio": bc["b_crit"] / b50 if b50 else None,
                     "ratio_range": [bc["lo"] / hi if hi > 0 else 0.0, bc["hi"] / lo if lo > 0 else math.inf],
                     "b_crit_net_m": (m.get("b_crit_net") or {}).get("b_crit"),
                     "d63_m": d63, "b_DEM_over_d63": b50 / d63 if b50 and d63 else None,
                     "b_crit_over_d63": bc["b_crit"] / d63 if d63 else None})
    return rows


def scene_materials_at(materials, cstar_K):
    """The materials of the scene's own law at cstar_K that have a b_crit (one per shear box)."""
    return [m for m in materials if m.get("b_crit") and abs(m["cstar_K"] - cstar_K) < 1e-9 and m["law"] in SCENE_LAWS]


def compared_material(materials, cstar_K, prefer_box=None):
    """The material whose b_crit the comparison at cstar_K takes: the scene's own law at that c* K, from the
    box `prefer_box` (m; the one whose cohesionless known answer is met) once it has KNOWN_BOX_SEEDS packing
    seeds complete, else from the smallest box; None when no such material has a b_crit."""
    ms = scene_materials_at(materials, cstar_K)
    if not ms:
        return None
    return min(ms, key=lambda m: (not (prefer_box is not None and abs(m.get("box_m", 0.0) - prefer_box) < 1e-9
                                       and len(m.get("seeds", ())) >= KNOWN_BOX_SEEDS), m.get("box_m", 0.0)))


def b_crit_at_own_half_angles(materials, dem_cells, rho_b, geom, prefer_box=None):
    """Beside the verdicts: the DEM's hopper keeps its section and height, so each outlet width b tried has its
    own half-angle. Per compared c* K: Jenike's b_crit estimate (m) at each tried width's half-angle, against
    the one at the Fig. 1 half-angle that the verdict uses. [{cstar_K, widths: [{b_m, theta_deg, b_crit_m}]}]"""
    rows = []
    for cell in dem_cells.values():
        m = compared_material(materials, cell["cstar_K"], prefer_box)
        if m is None:
            continue
        widths = []
        for b in sorted(float(x) for x in cell["arched_of_n"]):
            theta = dataclasses.replace(geom, b_outlet=b).theta_deg
            est = jenike.b_crit(m["flow_function"], m["delta_deg"], m["delta_se_deg"], m["phi_x_deg"], rho_b, theta,
                                geom.b_outlet, draws=2)["b_crit"]          # the estimate: no interval needed
            widths.append({"b_m": b, "theta_deg": theta, "b_crit_m": est})
        rows.append({"cstar_K": cell["cstar_K"], "b_crit_m": m["b_crit"]["b_crit"], "theta_deg": geom.theta_deg,
                     "widths": widths})
    return rows


def material_entry(info, loci, locus_seed, shear, rho_b, geom):
    """One material of the summary: its loci (theory.analyse_loci), flow function (pooled over its packing
    seeds), delta with its se, wall friction phi_x (deg) and Jenike's b_crit (m) for the Fig. 1 hopper, given
    when the flow function exists and the last packing seed has usable loci."""
    results, s2, dof = jenike.analyse_loci(loci)
    several = len(info["seeds"]) > 1
    ff = seeds_flow_function(results, locus_seed) if several else jenike.flow_function(results)
    entry = {**info, "pooled_residual_sd_Pa": math.sqrt(s2) if math.isfinite(s2) else None, "dof": dof,
             "loci": [{"label": L.label, "sigma_pre_Pa": L.sigma_pre, "tau_pre_Pa": L.tau_pre,
                       "tau_pre_se_Pa": L.tau_pre_se, "sigma_Pa": list(L.sigma), "tau_Pa": list(L.tau),
                       "ok": r.ok, "values": r.values, "se": r.se} for L, r in zip(loci, results)],
             "flow_function": ff}
    # delta: the weighted mean of the loci's (per seed), its se scaled by the Birge ratio when they
    # disagree by more than their errors; over several seeds the seeds' means combined the same way
    per_seed, ok = [], []
    for seed in info["seeds"]:
        ok = [r for r, s_ in zip(results, locus_seed) if s_ == seed and r.ok]
        if ok:
            per_seed.append(weighted_mean([r.values["delta_deg"] for r in ok],
                                          [r.se.get("delta_deg", 0.0) for r in ok]))
    if per_seed:
        delta, se, birge = per_seed[0] if len(per_seed) == 1 else \
            weighted_mean([d for d, _, _ in per_seed], [e for _, e, _ in per_seed])
        entry["delta_deg"], entry["delta_se_deg"], entry["delta_birge_ratio"] = delta, se, birge
        if several:
            entry["delta_per_seed_deg"] = [d for d, _, _ in per_seed]
    wall = wall_friction(shear, info["cstar"], info["K"], law=info["law"])   # the scene's design: dry walls
    entry["wall"] = wall
    entry["phi_x_deg"] = wall["phi_x_deg"] if wall else info["phi_w_deg"]
    entry["phi_x_source"] = "wall yield locus" if wall else "assumed: the contact wall friction phi_w"
    entry["phi_x_se_deg"] = wall["phi_x_se_deg"] if wall else 0.0
    if ff is not None and ok:
        entry["b_crit"] = jenike.b_crit(ff, entry["delta_deg"], entry["delta_se_deg"], entry["phi_x_deg"], rho_b,
                                        geom.theta_deg, geom.b_outlet, phi_x_se=entry["phi_x_se_deg"])
    return entry


def add_net_b_crit(materials, dry, rho_b, geom):
    """Beside Jenike's b_crit: the material's strength less the cohesionless packing's apparent one (the
    box's and procedure's own, which the known answer measures, in the same box), how much of b_crit that
    could explain (b_crit_net)."""
    for m in materials:
        same_box = next((x for x in dry if x["box_m"] == m["box_m"] and x["flow_function"]), None)
        if same_box and m["cstar_K"] > 0 and m.get("b_crit"):
            w, d = m["flow_function"], same_box["flow_function"]
            net = {"sigma_c0": w["sigma_c0"] - d["sigma_c0"], "a": w["a"] - d["a"],
                   "cov": (np.asarray(w["cov"]) + np.asarray(d["cov"])).tolist()}
            m["b_crit_net"] = jenike.b_crit(net, m["delta_deg"], m["delta_se_deg"], m["phi_x_deg"], rho_b,
                                            geom.theta_deg, geom.b_outlet, phi_x_se=m["phi_x_se_deg"])


def add_bias_b_crit(materials, checks, rho_b, geom):
    """... and b_crit with delta less the cohesionless packing's excess over its own steady-state angle in the
    same box (the construction's bias the known answer shows): b_crit_delta_less_bias."""
    for m in materials:
        k = next((k for k in checks if k["box_m"] == m["box_m"] and k.get("steady_state")), None)
        if k and m["cstar_K"] > 0 and m.get("b_crit"):
            bias = k["delta_deg"] - k["steady_state"]["phi_ss_deg"]
            m["b_crit_delta_less_bias"] = {**jenike.b_crit(m["flow_function"], m["delta_deg"] - bias,
                                                           m["delta_se_deg"], m["phi_x_deg"], rho_b, geom.theta_deg,
                                                           geom.b_outlet, phi_x_se=m["phi_x_se_deg"]),
                                           "delta_bias_deg": bias}


def analyse(shear="results/shear", silo_record=DRY_SILO_RECORD, outlet_folders=OUTLET_FOLDERS,
            bridge_summary=BRIDGE_SUMMARY, planned=None):
    """The summary (module doc) of every material under <shear>/jenike-*/cstar-*/, the DEM's critical
    outlet at OUTLET_CSTAR_K from the silo records in outlet_folders, and the bridge-model designs against
    Jenike from bridge_summary's cells (skipped when that file is missing). `planned`: the outlet table's widths
    (planned_widths; None reads OUTLET_TABLE)."""
    rho_b = dry_bulk_density(silo_record)
    geom = silo_theory.Geometry()
    materials = [material_entry(info, loci, locus_seed, shear, rho_b, geom)
                 for info, loci, locus_seed in load_materials(shear)]
    # the cohesionless material with the most seeds (then the largest box) answers the known case
    dry = sorted((m for m in materials if m["cstar_K"] == 0.0 and "delta_deg" in m),
                 key=lambda m: (-len(m["seeds"]), -m["box_m"]))
    add_net_b_crit(materials, dry, rho_b, geom)
    checks = [k for k in (known_answer(m, shear) for m in dry) if k]
    known, other_boxes = (checks[0], checks[1:]) if checks else (None, [])
    add_bias_b_crit(materials, checks, rho_b, geom)
    for k in other_boxes:
        k["reading"] = box_reading(known, k)
    # the comparison takes b_crit from a box whose cohesionless known answer is met, when the first box's is not
    met = [k["box_m"] for k in other_boxes if k["delta_ok"] and k["sigma_c_ok"]]
    prefer_box = None if known is None or (known["delta_ok"] and known["sigma_c_ok"]) or not met else max(met)
    cells = outlet_outcomes([f for f in outlet_folders if Path(f).is_dir()])
    dem_cells = dem_critical_outlets(cells, OUTLET_CSTAR_K, rho_b)
    dry_cells = dem_critical_outlets(cells, (0.0,), rho_b)
    return {"materials": materials, "known_answer": known, "known_answer_other_boxes": other_boxes,
            "known_adhesion": adhesion_known_answer(materials, dry[0] if dry else None),
            "dem_critical_outlet": dem_cells, "dem_dry_control": dry_cells,
            "dry_control": dry_control(dry_cells, dem_cells),
            "comparison": compare(materials, dem_cells, planned_widths(OUTLET_TABLE) if planned is None else planned,
                                  prefer_box),
            "comparison_box_m": prefer_box,
            "half_angle_check": b_crit_at_own_half_angles(materials, dem_cells, rho_b, geom, prefer_box),
            "designs": design_rows(materials, shear, json.loads(Path(bridge_summary).read_text())["cells"], rho_b,
                                   geom) if Path(bridge_summary).is_file() else [],
            "tolerances": {"delta_deg": KNOWN_DELTA_TOL_DEG, "sigma_c_se": KNOWN_SIGMA_C_SE,
                           "adhesion_factor": KNOWN_ADHESION_FACTOR},
            "hopper": {"kind": geom.hopper, "theta_deg": geom.theta_deg, "b_outlet_m": geom.b_outlet,
                       "enstad_m": 1, "H": 1.0},
            "assumed": {"rho_b_kg_m3": rho_b, "rho_b_source": f"mass / bed volume of {silo_record}",
                        "phi_x": "from the material's wall yield locus (jenike-wall* series) where one was run, else "
                                 "the contact wall friction phi_w of the shear tests' physics (per material: "
                                 "phi_x_source)"}}
