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
import collections
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np

from ..core import classify, records, silo_theory
from ..core.records import case_io
from ..core.stats import clopper_pearson
from . import theory as jenike

KNOWN_DELTA_TOL_DEG = 2.0     # the procedure's known answer: delta of a cohesionless packing vs its peak phi
KNOWN_SIGMA_C_SE = 2.0        # ... and sigma_c within this many standard errors of 0
KNOWN_ADHESION_FACTOR = 2.0   # the second known case: constant adhesion's sigma_c within this factor of Rumpf's
PEAK_SERIES = "low-dry"       # the direct-shear series at the same box and stresses (results/shear)
DRY_SILO_RECORD = "results/transition/K1-c0.00-s1/meta.json"
#: the c* K of the outlet campaign (yade_scripts/tables/jenike-outlet.table: c* = 0.75, K = 10, 15, 20; widths 2.5-7 cm)
OUTLET_CSTAR = 0.75
OUTLET_CSTAR_K = (7.5, 11.25, 15.0)
OUTLET_FOLDERS = ("results/jenike-outlet", "results/transition")
OUTLET_TABLE = "yade_scripts/tables/jenike-outlet.table"    # the campaign's planned widths (a verdict waits for them)
#: the dry control: the dry packing (c* = 0) at the narrowest width against c* K 7.5 there. Rule (written here on
#: 2026-12-24, before the dry seeds ran): the arch needs the bridges where c* K 7.5 arches more often than the dry
#: packing, Fisher's exact test one-sided p < DRY_CONTROL_P; it is the discrete clogging of the narrow outlet where
#: the dry packing arches in at least as large a share of its seeds; else undecided
DRY_CONTROL_CSTAR_K = 7.5
DRY_CONTROL_P = 0.05
KNOWN_BOX_SEEDS = 3           # packing seeds of a larger box's known answer before it is read (box_reading)
#: the bridge-model designs (results/bridge_model.md) as (contact law, walls), read against Jenike at the Fig. 1
#: outlet at DESIGNS_CSTAR_K (c* 0.75, K 14), where each has its seeds (rule: results/shear/README.md)
DESIGNS = {"SD": ("scholtes", "dry"), "SW": ("scholtes", "wet"), "VD": ("viscel-cap", "dry"),
           "VW": ("viscel-cap", "wet")}
DESIGNS_CSTAR_K = 10.5
DESIGN_MIN_SEEDS = 5
BRIDGE_SUMMARY = "results/bridge_model_summary.json"
OUTLET_MIN_SEEDS = 5          # seeds at every width before the comparison's verdict is given,
OUTLET_MIXED_SEEDS = 10       # ... and at a width whose outcomes are mixed (0 < P(arch) < 1)
SCENE_LAWS = ("scholtes", "hertz")   # the silo's own contact laws (wet, dry); others are known cases
#: a series tag's packing-seed suffix: jenike-dry-s2 is seed 2 of the material jenike-dry
SEED_SUFFIX = re.compile(r"-s(\d+)$")
#: one silo record of the outlet campaign: width b (m), arched (0/1), case name, T_d (s, None unless it emptied),
#: censored (still flowing at t_max: counted as not arched, as in transition) and the steady discharge rate
#: (kg/s, between 10 and 90 % of the mass gone: records.startup_and_steady; None unless it emptied)
OutletCase = collections.namedtuple("OutletCase", "b arched case T_d_s censored rate_kg_s")


def base_tag(tag):
    """The material's tag without its packing-seed suffix (jenike-dry-s2 -> jenike-dry)."""
    return SEED_SUFFIX.sub("", tag)


def load_material(folder):
    """(info, [YieldLocus]) of one material folder <tag>/cstar-<c>/; info: tag, c*, K, c* K, law, phi_w."""
    loci, info = [], None
    for pre in sorted(Path(folder).glob("pre-*kg"), key=lambda p: float(p.name[4:-2])):
        metas = []
        paths = []
        for path in sorted(pre.glob("load-*kg/meta.json")):
            m = json.loads(path.read_text())
            if m.get("status") == "complete" and "preshear" in m:
                metas.append(m)
                paths.append(path)
        if len(metas) < 3:
            continue
        m0 = metas[0]
        if info is None:
            K = shear_force_factor(m0)
            info = {"tag": Path(folder).parent.name, "cstar": m0["cstar"], "K": K, "cstar_K": m0["cstar"] * K,
                    "law": m0["physics"]["contact_law"], "phi_w_deg": m0["physics"]["friction"]["phi_w_deg"],
                    "box_m": m0["box_m"], "seed": m0["seed"], "psd": m0["physics"].get("psd"),
                    "gamma_eff_N_m": (m0["physics"].get("capillary") or {}).get("gamma_eff_N_m")}
        pres = [m["preshear"] for m in metas]
        ob = [m.get("sigma_overburden_Pa") or 0.0 for m in metas]
        sigma_pre = sum(p["sigma_n_steady_Pa"] + o for p, o in zip(pres, ob)) / len(metas)
        tau_pre = sum(p["tau_steady_Pa"] for p in pres) / len(metas)
        # the pre-shear is repeated in every test of the locus: their mean, with the scatter of the means
        se = [p["tau_steady_se_Pa"] or 0.0 for p in pres]
        tau_pre_se = math.sqrt(sum(s * s for s in se)) / len(se)
        porosity = [sample_porosity(m) for m in metas]
        info.setdefault("porosity_per_locus", []).append(
            sum(porosity) / len(porosity) if all(x is not None for x in porosity) else None)
        info.setdefault("psi_peak_deg", []).extend(
            x for x in (dilation_at_peak(path.parent, m) for path, m in zip(paths, metas)) if x is not None)
        loci.append(jenike.YieldLocus(sigma_pre, tau_pre,
                                      tuple(m["sigma_n_at_peak_Pa"] + o for m, o in zip(metas, ob)),
                                      tuple(m["tau_peak_Pa"] for m in metas), tau_pre_se=tau_pre_se,
                                      label=pre.name))
    return info, loci


PSI_WINDOW_M = 0.0005        # the dilation angle at the peak: the plate's rise over +- this shear displacement


def dilation_at_peak(folder, meta):
    """The dilation angle psi = atan(dz / dx) (deg) of a shear-to-failure test at its peak: the slope of the
    lid's height plate_z_m against the displacement (shear.csv) over +- PSI_WINDOW_M about disp_peak_m;
    positive when the sample expands. None without the record's columns."""
    try:
        rows = np.genfromtxt(Path(folder) / "shear.csv", delimiter=",", names=True)
        x, z = rows["disp_m"], rows["plate_z_m"]
    except (OSError, ValueError, KeyError):
        return None
    near = np.abs(x - meta.get("disp_peak_m", np.nan)) <= PSI_WINDOW_M
    if near.sum() < 3:
        return None
    return math.degrees(math.atan(np.polyfit(x[near], z[near], 1)[0]))


def sauter_diameter(psd):
    """The Sauter mean diameter d32 (m) of the Rosin-Rammler size distribution of a record's physics.psd
    (d63, n): d63 Gamma(1 + 3/n) / Gamma(1 + 2/n), the tails of the sampled quantiles ignored."""
    return psd["d63_m"] * math.gamma(1.0 + 3.0 / psd["n"]) / math.gamma(1.0 + 2.0 / psd["n"])


def sample_porosity(meta):
    """Porosity of a shear test's consolidated sample: 1 - n E[V] / (box^2 h_consolidated), E[V] from the
    Rosin-Rammler distribution (pi / 6 d63^3 Gamma(1 + 3/n)); None when the record lacks an input."""
    psd = (meta.get("physics") or {}).get("psd") or {}
    if not (meta.get("n_particles") and meta.get("box_m") and meta.get("h_consolidated_m") and psd.get("d63_m")):
        return None
    solid = meta["n_particles"] * math.pi / 6.0 * psd["d63_m"] ** 3 * math.gamma(1.0 + 3.0 / psd["n"])
    return 1.0 - solid / (meta["box_m"] ** 2 * meta["h_consolidated_m"])


def adhesion_known_answer(materials, dry):
    """The second known case: a constant-adhesion material (law hertz-adhesion, YADE's DMT pull-off
    F = 4 pi R* gamma_eff, R* = d32 / 4 for equal spheres) against Rumpf's estimate (jenike.rumpf_sigma_c at
    the locus's own phi_i and the sample's porosity): per locus the adhesion's part of sigma_c (its sigma_c
    less the cohesionless packing's at the same consolidation, the box's own apparent strength) over Rumpf's,
    ok within a factor KNOWN_ADHESION_FACTOR. None without such a material or the dry one."""
    wet = [m for m in materials if m["law"] == "hertz-adhesion" and m["cstar"] > 0 and m.get("gamma_eff_N_m")]
    if not wet or dry is None:
        return None
    m = max(wet, key=lambda x: (len(x["seeds"]), x["cstar_K"]))
    d32 = sauter_diameter(m["psd"])
    pull_off = 4.0 * math.pi * (d32 / 4.0) * m["gamma_eff_N_m"]
    pre = lambda lc: lc["label"].split()[-1]       # the consolidation (pre-<P>kg), whatever the seed
    dry_sc = {c: (sigma_c, n, se) for c, n, sigma_c, se in consolidation_sigma_c(dry["loci"])}   # over the dry seeds
    rows = []
    for lc, eps in zip(m["loci"], m["porosity_per_locus"]):
        if not lc["ok"] or eps is None or pre(lc) not in dry_sc:
            continue
        r = jenike.rumpf_sigma_c(pull_off, d32, eps, lc["values"]["phi_i_deg"])
        dry_mean, n_dry, dry_se = dry_sc[pre(lc)]
        part = lc["values"]["sigma_c"] - dry_mean
        # se of the part: one packing of the adhesion material, whose scatter between packings is taken as
        # the dry seeds' (n_dry se^2, the spread of one packing about their mean) when that exceeds its own
        # fit's se, and the se of the dry mean
        part_se = math.sqrt(max(lc["se"].get("sigma_c", 0.0) ** 2, n_dry * dry_se ** 2) + dry_se ** 2)
        ratio = part / r["sigma_c"] if r["sigma_c"] > 0 else math.inf
        rows.append({"label": lc["label"], "porosity": eps, "rumpf_sigma_c_Pa": r["sigma_c"],
                     "sigma_c_Pa": lc["values"]["sigma_c"], "dry_sigma_c_Pa": dry_mean,
                     "ratio": ratio, "ratio_se": part_se / r["sigma_c"] if r["sigma_c"] > 0 else math.inf,
                     "ok": 1.0 / KNOWN_ADHESION_FACTOR <= ratio <= KNOWN_ADHESION_FACTOR})
    return {"material": f"{m['tag']}/c*={m['cstar']:g}", "dry_material": dry["tag"], "d32_m": d32,
            "pull_off_N": pull_off, "gamma_eff_N_m": m["gamma_eff_N_m"], "loci": rows,
            "ok": bool(rows) and all(r["ok"] for r in rows)}


def shear_force_factor(meta):
    """The bridge force factor K of a shear test's record (physics.capillary.calibration); 0 when dry."""
    if not meta.get("cstar"):
        return 0.0
    cap = (meta.get("physics") or {}).get("capillary") or {}
    return float((cap.get("calibration") or {}).get("bridge_force_factor", 0.0))


def wall_friction(shear, c_star, K=0.0, walls="dry", law=None):
    """Jenike's wall friction angle phi_x (deg) of the material (c_star, bridge force factor K, contact law:
    any when None) against a dry or wet wall from its wall yield locus (shear_box.py --wall-plate [--walls
    wet], series <shear>/jenike-wall*/cstar-<c>/load-*kg; a record without "walls" is dry): the mean of
    atan(tau_peak / sigma_wall_at_peak) over the loads, its standard error, the points; None when absent."""
    pts = []
    for path in sorted(Path(shear).glob(f"jenike-wall*/cstar-{c_star:g}/load-*kg/meta.json")):
        m = json.loads(path.read_text())
        if m.get("walls", "dry") != walls or abs(shear_force_factor(m) - K) > 1e-9 or \
                (law is not None and (m.get("physics") or {}).get("contact_law", law) != law):
            continue
        if m.get("status") == "complete" and m.get("wall_plate") and m.get("sigma_wall_at_peak_Pa"):
            pts.append((m["sigma_wall_at_peak_Pa"], m["tau_peak_Pa"]))
    if len(pts) < 2:
        return None
    angles = [math.degrees(math.atan(t / s_)) for s_, t in pts]
    mean = sum(angles) / len(angles)
    sd = math.sqrt(sum((a - mean) ** 2 for a in angles) / (len(angles) - 1))
    return {"phi_x_deg": mean, "phi_x_se_deg": sd / math.sqrt(len(angles)), "n": len(pts),
            "points": [{"sigma_wall_Pa": s_, "tau_Pa": t} for s_, t in pts]}


def outlet_outcomes(folders):
    """{c* K: [OutletCase]} of the silo records (meta.json with an outcome) of
    the scene's own design (Scholtes bridges, dry walls, no vibration) at c* = OUTLET_CSTAR, and of the dry packing
    (c* = 0, keyed c* K 0: the dry control), in `folders`: one record per
    (c* K, width, seed), the one with the shortest stall window (a stop-rule rerun is not a new seed). Arched is
    the classifier's outcome (analysis.core.classify)."""
    cells, seen = {}, {}
    for folder in folders:
        for path in sorted(Path(folder).glob("*/meta.json")):
            m = json.loads(path.read_text())
            inputs = m.get("inputs") or {}
            if m.get("status") != "complete" or "outcome" not in m or inputs.get("contact_law", "scholtes") not in \
                    SCENE_LAWS or inputs.get("walls", "dry") != "dry" or inputs.get("vib_gamma"):
                continue
            cap = inputs.get("capillary") or {}
            K = float((cap.get("calibration") or {}).get("bridge_force_factor", 0.0)) if m["cstar"] > 0 else 0.0
            b = float((inputs.get("geometry") or {}).get("outlet_w_m", silo_theory.Geometry().b_outlet))
            if m["cstar"] not in (0.0, OUTLET_CSTAR):      # c* = 0: the dry control, c* K 0
                continue
            key = (round(m["cstar"] * K, 6), b, inputs.get("seed", m.get("seed")))
            stall = (inputs.get("record") or {}).get("stall_t_s", 0.0)
            if key not in seen or stall < seen[key][0]:
                rec = records.read_case(path.parent)
                outcome = classify.outcome_of(rec, classify.wall_share(path.parent)[0])
                seen[key] = (stall, OutletCase(b, int(outcome == "arched"), m["case"], m.get("T_d_s"),
                                               outcome == "still flowing", steady_rate(path.parent, m)))
    for (cK, _, _), (_, row) in sorted(seen.items(), key=lambda kv: kv[1][1].case):
        cells.setdefault(cK, []).append(row)
    return cells


def steady_rate(folder, meta):
    """The steady discharge rate (kg/s) of an emptied silo record's record.csv, else None."""
    if meta.get("T_d_s") is None or not (folder / "record.csv").is_file():
        return None
    cols = records.read_columns(folder / "record.csv", ("t_s", "mass_in_silo_kg"))
    return records.startup_and_steady(cols["t_s"], cols["mass_in_silo_kg"])["steady_rate_kg_s"]


def row_cstar_K(row):
    """c* K of an outlet table's row (columns cstar, force_factor), rounded as outlet_outcomes keys it."""
    return round(float(row["cstar"]) * float(row["force_factor"]), 6)


def planned_widths(table):
    """{c* K: {outlet width m}} of the outlet table's rows at c* = OUTLET_CSTAR; {} when there is no table."""
    if not Path(table).is_file():
        return {}
    out = {}
    for _, row in case_io.read_rows(table)[2]:
        if float(row["cstar"]) == OUTLET_CSTAR:
            out.setdefault(row_cstar_K(row), set()).add(float(row["outlet"]))
    return out


def mixed_followups(cells, table):
    """The outlet table's rows to add by the rule fixed before the campaign: a (c* K, width) whose first
    OUTLET_MIN_SEEDS seeds have mixed outcomes gets new seeds up to OUTLET_MIXED_SEEDS. `cells`: outlet_outcomes';
    `table`: the outlet table's path (sweep.table format, read by case_io.read_rows: columns description, cstar,
    seed, force_factor, outlet, ...), whose row at that point is the template. Returns the header and the new
    rows as a table's text."""
    _, header, rows = case_io.read_rows(table)
    out, done = [], set()
    for _, row in rows:
        cK, b = row_cstar_K(row), float(row["outlet"])
        if float(row["cstar"]) != OUTLET_CSTAR or (cK, b) in done:
            continue
        done.add((cK, b))
        here = [(r.arched, r.case) for r in cells.get(cK, []) if r.b == b]
        arched = sum(a for a, _ in here)
        if len(here) < OUTLET_MIN_SEEDS or arched in (0, len(here)):
            continue
        seeds = {int(m.group(1)) for _, case in here if (m := SEED_SUFFIX.search(case))}
        new = [s for s in range(1, 10 * OUTLET_MIXED_SEEDS) if s not in seeds][:OUTLET_MIXED_SEEDS - len(here)]
        stem = SEED_SUFFIX.sub("", row["description"])
        out += [[{"description": f"{stem}-s{seed}", "seed": str(seed)}.get(c, row[c]) for c in header] for seed in new]
    width = [max(len(r[i]) for r in [header] + out) for i in range(len(header))]
    return "".join("  ".join(f.ljust(w) for f, w in zip(r, width)).rstrip() + "\n" for r in [header] + out)


def dem_critical_outlets(cells, cstar_K_values, rho_b):
    """{c* K: critical_outlet(...) with the counts per width} of outlet_outcomes' `cells` at `cstar_K_values`; beside them,
    per width, the emptied cases' T_d (s: mean, sample sd, n) and the number of censored cases, and Beverloo's
    law fitted to the emptied cases' steady rates (silo_theory.beverloo_fit, C with the bulk density rho_b kg/m3)."""
    out = {}
    for cK, rows in sorted(cells.items()):
        if cK not in cstar_K_values:
            continue
        widths = sorted({r.b for r in rows})
        at = {b: [r for r in rows if r.b == b] for b in widths}
        counts = {f"{b:g}": [sum(r.arched for r in at[b]), len(at[b])] for b in widths}
        t_d = {f"{b:g}": [float(np.mean(t)), float(np.std(t, ddof=1)) if len(t) > 1 else None, len(t)]
               for b in widths if (t := [r.T_d_s for r in at[b] if r.T_d_s is not None])}
        fit = jenike.critical_outlet([r.b for r in rows], [r.arched for r in rows]) if len(widths) >= 2 else None
        flowed = [r for r in rows if r.rate_kg_s]
        out[f"{cK:g}"] = {"cstar_K": cK, "arched_of_n": counts, "fit": fit, "T_d_s": t_d,
                          "beverloo": silo_theory.beverloo_fit([r.b for r in flowed], [r.rate_kg_s for r in flowed],
                                                               rho_b),
                          "censored": {f"{b:g}": n for b in widths if (n := sum(r.censored for r in at[b]))}}
    return out


def dem_outlet_bounds(cell):
    """(b_DEM, lo, hi) in m of a critical-outlet cell, an unbounded side as 0 or inf: all outcomes flowed puts
    b_DEM below the narrowest width tried, all arched above the widest. None without a fit."""
    f = cell.get("fit")
    if not f:
        return None
    widths = [float(b) for b in cell["arched_of_n"]]
    if f.get("b50") is None:
        return (None, 0.0, min(widths)) if f.get("all") == "flowed" else (None, max(widths), math.inf)
    return f["b50"], 0.0 if f["lo"] is None else f["lo"], math.inf if f["hi"] is None else f["hi"]


def dry_control(dry_cells, dem_cells):
    """The dry control by its rule (DRY_CONTROL_*): at each width where the dry packing (c* K 0) and c* K
    DRY_CONTROL_CSTAR_K both have cases and the wet one arched at least once, the two P(arch) with their exact 68 %
    intervals, Fisher's one-sided p (wet arches more often) and the reading; [] without such a width."""
    from scipy.stats import fisher_exact
    dry, wet = (dry_cells.get("0") or {}).get("arched_of_n", {}), \
        (dem_cells.get(f"{DRY_CONTROL_CSTAR_K:g}") or {}).get("arched_of_n", {})
    out = []
    for b in sorted(set(dry) & set(wet), key=float):
        (k0, n0), (k1, n1) = dry[b], wet[b]
        if k1 == 0:
            continue
        p = float(fisher_exact([[k1, n1 - k1], [k0, n0 - k0]], alternative="greater")[1])
        short = n0 < OUTLET_MIN_SEEDS or n1 < OUTLET_MIN_SEEDS
        reading = "pending" if short else "the arch needs the bridges" if p < DRY_CONTROL_P else \
            "discrete clogging: the dry packing arches as often" if k0 / n0 >= k1 / n1 else "undecided"
        out.append({"width_m": float(b), "cstar_K": DRY_CONTROL_CSTAR_K,
                    "dry": [k0, n0, *clopper_pearson(k0, n0, 0.68)[1:]],
                    "wet": [k1, n1, *clopper_pearson(k1, n1, 0.68)[1:]], "fisher_p": p,
                    "reading": reading})
    return out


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


def dry_bulk_density(path=DRY_SILO_RECORD):
    """Bulk density of the DEM silo's bed (kg/m3): its mass over the volume of the Fig. 1 silo up to h_bed."""
    m = json.loads(Path(path).read_text())
    g = silo_theory.Geometry()
    b, W, hh = g.b_outlet, g.w_section, g.h_hopper
    volume = hh / 3.0 * (b * b + W * W + b * W) + W * W * (m["h_bed_m"] - hh)
    return m["mass_total_kg"] / volume


def peak_friction(shear, box_m=None):
    """The peak and residual Mohr-Coulomb fits of the dry direct-shear series PEAK_SERIES (results/shear/
    summary.json) in the box of side box_m (m; PEAK_SERIES-b<mm> for another box than its own), its seeds
    (-s<N>) pooled: (peak, residual, [tags]), or (None, None, []). One series: its own fits; several: one
    line through all their points (phi_deg, phi_se_deg, c_Pa, c_se_Pa, n)."""
    names = {PEAK_SERIES} | ({f"{PEAK_SERIES}-b{box_m * 1000:g}"} if box_m else set())
    series = [s for s in json.loads((Path(shear) / "summary.json").read_text())["series"]
              if base_tag(s["tag"]) in names and s["cstar"] == 0.0 and "peak" in s
              and (box_m is None or s.get("box_m", box_m) == box_m)]
    if len(series) <= 1:
        return (series[0]["peak"], series[0].get("residual"), [series[0]["tag"]]) if series else (None, None, [])
    fits = []
    for at in ("at_peak", "residual"):
        pts = [(p[f"sigma_n_{at}_Pa"] + (p.get("sigma_overburden_Pa") or 0.0),
                p["tau_peak_Pa" if at == "at_peak" else "tau_residual_Pa"]) for s in series for p in s["points"]]
        c, mu, rss, xtx_inv = jenike.line_fit([a for a, _ in pts], [b for _, b in pts])
        s2 = rss / (len(pts) - 2)
        fits.append({"phi_deg": math.degrees(math.atan(mu)),
                     "phi_se_deg": math.degrees(math.sqrt(s2 * xtx_inv[1, 1]) / (1.0 + mu * mu)),
                     "c_Pa": c, "c_se_Pa": math.sqrt(s2 * xtx_inv[0, 0]), "n": len(pts)})
    return fits[0], fits[1], sorted(s["tag"] for s in series)


def load_materials(shear):
    """[(info, [YieldLocus], [the seed of each locus])] of every material under <shear>/jenike-*/cstar-*/:
    the seeds of a material (tags <tag>-s<N>, one box side) pooled, their loci labelled s<seed> <pre-...>
    when there are several; info gains "seeds" and the porosity of every locus."""
    groups = {}
    for folder in sorted(Path(shear).glob("jenike-*/cstar-*")):
        info, loci = load_material(folder)
        if loci:
            key = (base_tag(info["tag"]), folder.name, info["box_m"])
            groups.setdefault(key, []).append((info, loci))
    out = []
    for (tag, _, _), members in sorted(groups.items()):
        members.sort(key=lambda m: m[0]["seed"])
        # a seed whose loci are not all complete yet (a campaign under way) is left out of the pool
        n_loci = max(len(loci) for _, loci in members)
        in_progress = [i["seed"] for i, loci in members if len(loci) < n_loci]
        members = [(i, loci) for i, loci in members if len(loci) == n_loci]
        info = {**members[0][0], "tag": tag, "seeds": [i["seed"] for i, _ in members],
                "seeds_in_progress": in_progress,
                "porosity_per_locus": [x for i, _ in members for x in i["porosity_per_locus"]],
                "psi_peak_deg": [x for i, _ in members for x in i.get("psi_peak_deg", [])]}
        relabel = (lambda i, L: dataclasses.replace(L, label=f"s{i['seed']} {L.label}")) if len(members) > 1 \
            else (lambda i, L: L)
        out.append((info, [relabel(i, L) for i, loci in members for L in loci],
                    [i["seed"] for i, loci in members for _ in loci]))
    return out


def weighted_mean(values, ses, floor=0.1):
    """(mean weighted by 1/se^2 (se floored at `floor`), its se scaled by the Birge ratio when that is
    above 1 (scatter the errors do not hold), the Birge ratio)."""
    w = [1.0 / max(se, floor) ** 2 for se in ses]
    mean = sum(wi * v for wi, v in zip(w, values)) / sum(w)
    birge = math.sqrt(sum(wi * (v - mean) ** 2 for wi, v in zip(w, values)) / (len(w) - 1)) if len(w) > 1 else 1.0
    return mean, max(1.0, birge) / math.sqrt(sum(w)), birge


def consolidation_sigma_c(loci):
    """[(consolidation pre-<P>kg, n seeds, sigma_c, se)] (Pa) of a material's loci, one per consolidation
    load: one seed, its locus's own; several, the packing is the replicate as for delta and the flow
    function: their mean, se^2 = the larger of their variance and their mean se^2, over n."""
    by_pre = {}
    for lc in loci:
        if lc["ok"]:
            by_pre.setdefault(lc["label"].split()[-1], []).append((lc["values"]["sigma_c"],
                                                                   lc["se"].get("sigma_c", math.inf)))
    out = []
    for pre, vs in sorted(by_pre.items(), key=lambda kv: float(kv[0][4:-2])):
        v, e = np.array([x for x, _ in vs]), np.array([x for _, x in vs])
        if len(vs) == 1:
            out.append((pre, 1, float(v[0]), float(e[0])))
        else:
            var = max(float(np.var(v, ddof=1)), float(np.mean(e ** 2)))
            out.append((pre, len(vs), float(v.mean()), math.sqrt(var / len(vs))))
    return out


def cover_both(between, within):
    """The covariance that is at least both `between` and `within` in every direction of the parameters,
    and no larger: within^1/2 max(I, within^-1/2 between within^-1/2) within^1/2, the max taken on the
    eigenvalues. It does not depend on the parameters' units (sigma_c0 in Pa, a dimensionless), as picking
    one matrix by its trace would."""
    w, v = np.linalg.eigh(within)
    if w.min() <= 0.0:                        # a singular within: clip between - within at 0 instead
        d, u = np.linalg.eigh(between - within)
        return within + (u * np.clip(d, 0.0, None)) @ u.T
    half, inv_half = (v * np.sqrt(w)) @ v.T, (v / np.sqrt(w)) @ v.T
    d, u = np.linalg.eigh(inv_half @ between @ inv_half)
    return half @ ((u * np.maximum(d, 1.0)) @ u.T) @ half


def seeds_flow_function(results, locus_seed):
    """The flow function of a material run on several packing seeds: the mean of each seed's own
    (jenike.flow_function), so that the packing, not the locus, is the replicate; its covariance the
    smallest matrix at least as large as both the seeds' scatter / n and the mean of their covariances / n
    (cover_both). None when a seed has no flow function."""
    seeds = sorted(set(locus_seed))
    per = [jenike.flow_function([r for r, s_ in zip(results, locus_seed) if s_ == seed]) for seed in seeds]
    if any(f is None for f in per):
        return None
    n = len(per)
    coef = np.array([[f["sigma_c0"], f["a"]] for f in per])
    within = sum(np.array(f["cov"]) for f in per) / n / n
    between = np.cov(coef.T) / n
    cov = cover_both(between, within)
    return {"sigma_c0": float(coef[:, 0].mean()), "a": float(coef[:, 1].mean()), "cov": cov.tolist(),
            "n": sum(f["n"] for f in per), "ff_c": [x for f in per for x in f["ff_c"]],
            "per_seed": [{"seed": seed, "sigma_c0": f["sigma_c0"], "a": f["a"]} for seed, f in zip(seeds, per)]}




def box_reading(main, other):
    """What the known answer in another box says of the main box's failure, by the rule fixed before the
    larger box's tests ran (results/shear/README.md): met on both parts, the failure is the main box's;
    not met with sigma_c at the top consolidation at least half the main box's, or |delta - peak| still over
    the tolerance, it is the procedure's own bias; otherwise partly the box. None when the main box meets it;
    "pending" before KNOWN_BOX_SEEDS seeds."""
    if main["delta_ok"] and main["sigma_c_ok"]:
        return None
    if len(other["seeds"]) < KNOWN_BOX_SEEDS:
        return {"reading": "pending", "text": f"pending ({len(other['seeds'])} of {KNOWN_BOX_SEEDS} packing seeds)"}
    top = [k["sigma_c_per_consolidation"][-1]["sigma_c_Pa"] for k in (main, other)]
    mm = format(main["box_m"] * 1000, "g")
    if other["delta_ok"] and other["sigma_c_ok"]:
        return {"reading": "box", "text": f"met in this box: the {mm} mm box's failure is the box's"}
    if top[1] >= 0.5 * top[0] or not other["delta_ok"]:
        return {"reading": "procedure", "text": (
            f"not met here either (sigma_c at the top consolidation {top[1]:.0f} Pa, against half the {mm} mm "
            f"box's {0.5 * top[0]:.0f} Pa; delta {other['d_delta_deg']:+.1f} deg off): the procedure's own bias")}
    return {"reading": "partly the box", "text": (
        f"not met, but sigma_c at the top consolidation fell to {top[1]:.0f} Pa, below half the {mm} mm box's "
        f"{0.5 * top[0]:.0f} Pa: partly the box, shrinking with its size")}


def _se(values):
    """Standard error of the mean of `values` (their units); inf for fewer than two."""
    return float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.inf


def steady_state_angle(loci):
    """Beside the known answer (not its criterion): the pre-shear's own steady-state angle
    phi_ss = atan(tau_pre / sigma_pre) of a cohesionless material's loci (deg; the mean of the packing seeds'
    means, se over the seeds, or over the loci for one seed), and how far the failure points of the
    consolidated packing lie above that steady line: per shear point (in order of sigma), the mean
    sigma / sigma_pre and the mean excess atan(tau / sigma) - phi_ss (deg) with its se over the loci."""
    loci = [lc for lc in loci if lc["ok"]]
    if not loci:
        return None
    by_seed, excess = {}, []
    for lc in loci:
        phi_ss = math.degrees(math.atan2(lc["tau_pre_Pa"], lc["sigma_pre_Pa"]))
        seed = lc["label"].split()[0] if len(lc["label"].split()) > 1 else "s1"
        by_seed.setdefault(seed, []).append(phi_ss)
        excess.append(sorted((sg / lc["sigma_pre_Pa"], math.degrees(math.atan2(t, sg)) - phi_ss)
                             for sg, t in zip(lc["sigma_Pa"], lc["tau_Pa"])))
    means = np.array([np.mean(v) for v in by_seed.values()])
    spread = means if len(means) > 1 else np.array(by_seed[next(iter(by_seed))])
    se = _se(spread)
    points = []
    for k in range(min(len(e) for e in excess)):
        r, d = np.array([e[k][0] for e in excess]), np.array([e[k][1] for e in excess])
        points.append({"sigma_over_pre": float(r.mean()), "excess_deg": float(d.mean()),
                       "se_deg": _se(d)})
    return {"phi_ss_deg": float(means.mean()), "phi_ss_se_deg": se, "n_loci": len(loci),
            "n_below_locus": sum(not lc["values"]["on_locus"] for lc in loci), "points": points}


def with_dilation(steady, psi):
    """steady_state_angle's result with the tests' dilation angles at the peak (deg): mean, se, n."""
    if steady is None or not psi:
        return steady
    psi = np.asarray(psi, float)
    return {**steady, "psi_peak_deg": float(psi.mean()), "n_psi": len(psi), "psi_peak_se_deg": _se(psi)}


def known_answer(m, shear):
    """The known-answer check of a cohesionless material m against the peak series of its box: |delta - peak
    phi| <= KNOWN_DELTA_TOL_DEG and sigma_c within KNOWN_SIGMA_C_SE se of 0 at every consolidation; None
    without a peak series in that box."""
    peak, residual, peak_tags = peak_friction(shear, m["box_m"])
    if not peak:
        return None
    sc = consolidation_sigma_c(m["loci"])
    return {"material": f"{m['tag']}/c*={m['cstar']:g}", "peak_series": ", ".join(peak_tags),
            "seeds": m["seeds"], "box_m": m["box_m"],
            "peak_phi_deg": peak["phi_deg"], "peak_phi_se_deg": peak["phi_se_deg"],
            "delta_deg": m["delta_deg"], "delta_se_deg": m["delta_se_deg"],
            "d_delta_deg": m["delta_deg"] - peak["phi_deg"],
            "sigma_c_per_consolidation": [{"consolidation": pre, "n_seeds": n, "sigma_c_Pa": v, "se_Pa": e}
                                          for pre, n, v, e in sc],
            "sigma_c_over_se": [v / e if e > 0 else math.inf for _, _, v, e in sc],
            "delta_ok": abs(m["delta_deg"] - peak["phi_deg"]) <= KNOWN_DELTA_TOL_DEG,
            "sigma_c_ok": all(abs(v) <= KNOWN_SIGMA_C_SE * e for _, _, v, e in sc),
            # beside the criterion: Jenike's delta of a cohesionless material is its steady-state angle,
            # which the residual (critical-state) line of the direct shear measures
            "residual_phi_deg": (residual or {}).get("phi_deg"),
            "residual_phi_se_deg": (residual or {}).get("phi_se_deg"),
            # ... and what the box's own steady shear gives, to tell the box from delta's construction
            "steady_state": with_dilation(steady_state_angle(m["loci"]), m.get("psi_peak_deg"))}


def analyse(shear="results/shear", silo_record=DRY_SILO_RECORD, outlet_folders=OUTLET_FOLDERS,
            bridge_summary=BRIDGE_SUMMARY, planned=None):
    """The summary (module doc) of every material under <shear>/jenike-*/cstar-*/, the DEM's critical
    outlet at OUTLET_CSTAR_K from the silo records in outlet_folders, and the bridge-model designs against
    Jenike from bridge_summary's cells (skipped when that file is missing). `planned`: the outlet table's widths
    (planned_widths; None reads OUTLET_TABLE)."""
    rho_b = dry_bulk_density(silo_record)
    geom = silo_theory.Geometry()
    materials = []
    for info, loci, locus_seed in load_materials(shear):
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
        per_seed = []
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
        materials.append(entry)
    known = None
    # the cohesionless material with the most seeds (then the largest box) answers the known case
    dry = sorted((m for m in materials if m["cstar_K"] == 0.0 and "delta_deg" in m),
                 key=lambda m: (-len(m["seeds"]), -m["box_m"]))
    for m in materials:
        # beside Jenike's b_crit: the material's strength less the cohesionless packing's apparent one (the
        # box's and procedure's own, which the known answer measures, in the same box), how much of b_crit that
        # could explain
        same_box = next((x for x in dry if x["box_m"] == m["box_m"] and x["flow_function"]), None)
        if same_box and m["cstar_K"] > 0 and m.get("b_crit"):
            w, d = m["flow_function"], same_box["flow_function"]
            net = {"sigma_c0": w["sigma_c0"] - d["sigma_c0"], "a": w["a"] - d["a"],
                   "cov": (np.asarray(w["cov"]) + np.asarray(d["cov"])).tolist()}
            m["b_crit_net"] = jenike.b_crit(net, m["delta_deg"], m["delta_se_deg"], m["phi_x_deg"], rho_b,
                                            geom.theta_deg, geom.b_outlet, phi_x_se=m["phi_x_se_deg"])
    checks = [k for k in (known_answer(m, shear) for m in dry) if k]
    known, other_boxes = (checks[0], checks[1:]) if checks else (None, [])
    for m in materials:
        # ... and with delta less the cohesionless packing's excess over its own steady-state angle in the same
        # box (the construction's bias the known answer shows), how much of b_crit that could explain
        k = next((k for k in checks if k["box_m"] == m["box_m"] and k.get("steady_state")), None)
        if k and m["cstar_K"] > 0 and m.get("b_crit"):
            bias = k["delta_deg"] - k["steady_state"]["phi_ss_deg"]
            m["b_crit_delta_less_bias"] = {**jenike.b_crit(m["flow_function"], m["delta_deg"] - bias,
                                                           m["delta_se_deg"], m["phi_x_deg"], rho_b, geom.theta_deg,
                                                           geom.b_outlet, phi_x_se=m["phi_x_se_deg"]),
                                           "delta_bias_deg": bias}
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
