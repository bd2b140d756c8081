"""The DEM side of the Jenike study: the outlet campaign's records per width (arched or not, T_d, steady rate),
the DEM's critical outlet per c* K from P(arch), the dry control at the narrowest width, and the dry silo's bulk
density.
"""
import collections
import json
import math
from pathlib import Path

import numpy as np

from ..core import classify, records, silo_theory
from ..core.records import case_io
from ..core.stats import clopper_pearson
from . import theory as jenike
from .materials import SCENE_LAWS, SEED_SUFFIX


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
OUTLET_MIN_SEEDS = 5          # seeds at every width before the comparison's verdict is given,
OUTLET_MIXED_SEEDS = 10       # ... and at a width whose outcomes are mixed (0 < P(arch) < 1)
#: one silo record of the outlet campaign: width b (m), arched (0/1), case name, T_d (s, None unless it emptied),
#: censored (still flowing at t_max: counted as not arched, as in transition) and the steady discharge rate
#: (kg/s, between 10 and 90 % of the mass gone: records.startup_and_steady; None unless it emptied)
OutletCase = collections.namedtuple("OutletCase", "b arched case T_d_s censored rate_kg_s")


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


def dry_bulk_density(path=DRY_SILO_RECORD):
    """Bulk density of the DEM silo's bed (kg/m3): its mass over the volume of the Fig. 1 silo up to h_bed."""
    m = json.loads(Path(path).read_text())
    g = silo_theory.Geometry()
    b, W, hh = g.b_outlet, g.w_section, g.h_hopper
    volume = hh / 3.0 * (b * b + W * W + b * W) + W * W * (m["h_bed_m"] - hh)
    return m["mass_total_kg"] / volume
