"""The bridge-model study (results/bridge-model/README.md): four designs, the irregular-regime criteria
and one verdict per hypothesis, generated from the records.

    .venv/bin/python -m analysis.bridge_model [--bridge-model results/bridge-model]
        [--transition results/transition] [--results results] [--figures figures]
    .venv/bin/python -m analysis.bridge_model --plan yade_scripts/tables/bridge-model-2-band-coarse.table

Designs: SD = Scholtès + dry walls (results/transition), SW = Scholtès + wet walls, VD = viscel-cap
(constant-volume bridges) + dry walls, VW = viscel-cap + wet walls; a record's design comes from its
meta.json (contact_law, inputs.wall_bridges), its vibration from inputs.vibration. Each design is
measured against its own dry control (SD, SW: Hertz-Mindlin at c* = 0 in results/transition; VD, VW:
viscel-cap at c* = 0 in results/bridge-model), so a change of contact law is not read as a bridge effect.

Per record: outcome, T_d against the dry T_d, the start-up delay (time to 10 % of the mass) and the
steady rate (10-90 % of the mass) against dry, t90 (the time to 90 % of the mass that left) against
dry, which tells a slow body from a tail of late spheres, the slow fraction (records.slow_fraction: 0.05 s windows
below 25 % of the dry rate, restart required), the stalls, the arrest time of an arched record, CPU.
Per cell (design, c* K, vibration Gamma): outcome counts, P(arch) with its Clopper-Pearson interval,
and whether the cell shows the irregular regime. Alpha (fracosc.fit, analysis.observables) of every
SW, VD and VW record and their dry controls, with the README's two alpha answers per design; the fits
are kept in the summary and reused per record by input key. Writes results/bridge_model_summary.json,
results/bridge_model.md and figures/fig_bridge_model_map.png.
"""
from pathlib import Path

import numpy as np

from ..alpha import fitting, observables
from ..core import paper, records
from ..core.records import arrest_time
from ..core.stats import clopper_pearson, spread

DESIGNS = ("SD", "SW", "VD", "VW")
LAW_LETTER = {"scholtes": "S", "viscel-cap": "V"}
# the criteria of results/bridge-model/README.md (fixed before the runs)
MIN_SEEDS = 5                # a cell is judged with at least this many seeds ...
MIN_IRREGULAR = 3            # ... of which at least this many empty (or flow on at t_max >= LONG_T_MAX) and
SLOW_TD = 3.0                # ... take T_d >= SLOW_TD x dry, or
SLOW_FRACTION = 0.20         # ... spend >= SLOW_FRACTION of the flowing time below 25 % of the dry rate
LONG_T_MAX = 30.0            # s
STUDY_STALL_S = 1.0          # the study's stop-rule window (s); records with another are stop-rule reruns
FAST_ARCH_S = 0.5            # refuted: every seed in the band arches within this of the opening ...
FAST_EMPTY = 2.0             # ... or empties within FAST_EMPTY x the dry T_d
HYPOTHESES = {"wall bridges": [("SW", "SD"), ("VW", "VD")],
              "bridge range (constant volume)": [("VD", "SD"), ("VW", "SW")]}


def design_of(meta):
    """(design code or "dry-S"/"dry-V" for a dry control, vibration Gamma) of a record's meta."""
    inputs = meta.get("inputs") or {}
    law = meta.get("contact_law") or inputs.get("contact_law")
    gamma_vib = (inputs.get("vibration") or {}).get("Gamma", 0.0)
    if float(meta["cstar"]) == 0.0:
        return ("dry-V" if law == "viscel-cap" else "dry-S"), gamma_vib
    walls = "W" if inputs.get("wall_bridges") else "D"
    return LAW_LETTER.get(law, "?") + walls, gamma_vib


def force_factor(meta):
    """K of a wet record (inputs.capillary.force_factor, else its calibration's)."""
    cap = (meta.get("inputs") or {}).get("capillary") or {}
    if "force_factor" in cap:
        return float(cap["force_factor"])
    return float((cap.get("calibration") or {})["bridge_force_factor"])


def read_folder(folder, want=None):
    """Records of a folder (every case dir with a complete meta.json); want: case-name filter."""
    out, refused = [], {}
    folder = Path(folder)
    if not folder.is_dir():
        return out, refused
    for d in sorted(p for p in folder.iterdir() if (p / "meta.json").exists()):
        if want is not None and not want(d.name):
            continue
        try:
            out.append(records.read_case(d))
        except records.RecordError as err:
            refused[d.name] = str(err)
    return out, refused


def dry_reference(recs):
    """Dry T_d, start-up time, steady rate and time to 90 % of the mass (t90) of a design family's dry
    controls (medians)."""
    rows = [records.startup_and_steady(r.t, r.mass) | {"T_d": r.meta.get("T_d_s"), "t90_s": records.startup_and_steady(
        r.t, r.mass, first=0.9, last=1.0)["t_first_s"]} for r in recs]        # dry controls empty: 90 % of the bed
    med = lambda k: spread([x[k] for x in rows])["median"]
    td = spread([x["T_d"] for x in rows])
    return {"n": len(rows), "T_d_s": td["median"], "T_d_min_s": td["min"], "T_d_max_s": td["max"],
            "t10_s": med("t_first_s"), "steady_rate_kg_s": med("steady_rate_kg_s"), "t90_s": med("t90_s"),
            "cases": [r.case for r in recs]}


def t90(rec):
    """Time (s) until 90 % of the mass that left the silo had left (of the initial mass when it emptied):
    how long the body of a discharge took, apart from a tail of late spheres. None for an arch or a
    record still flowing at its end."""
    if not rec.emptied:
        return None
    return records.startup_and_steady(rec.t, rec.mass, first=0.9 * (rec.discharged_fraction if rec.residue else 1.0),
                                      last=1.0)["t_first_s"]


def stop_rule_pairs(rows):
    """(the study's rows, the stop-rule reruns beside their twins). A rerun is a record with another stall window
    than STUDY_STALL_S, or one made under the outlet-crossing exit rule (silo.LeavingClock) whose twin was made
    under the older erasure rule (a sphere left only once erased 6 cm under the outlet); its twin is the study's
    record of the same design, c* K, Gamma and seed. The older rule could stop a flow while spheres still left the
    silo, so a crossing-rule rerun with the study's window replaces its twin in the study's rows (one capped at a
    shorter t_max only if it ended before the cap). A rerun whose spheres left equal its twin's lost nothing to
    the shorter window (no sphere left after it)."""
    key = lambda r: (r["design"], r["cstarK"], r["vib_gamma"], r["seed"])
    longer = [r for r in rows if (r["stall_t_s"] or STUDY_STALL_S) != STUDY_STALL_S]
    rows = [r for r in rows if r not in longer]
    erasure = {key(r): r for r in rows if r["exit_rule"] == "erasure"}
    crossing = [r for r in rows if r["exit_rule"] == "crossing" and key(r) in erasure]
    # a rerun capped shorter than its twin replaces it only if it ended before its cap (t_max only caps a run)
    taking = [r for r in crossing if r["outcome"] != records.CENSORED
              or (r["t_max_s"] or 0) >= (erasure[key(r)]["t_max_s"] or 0)]
    replaced = {key(x) for x in taking}
    rows = [r for r in rows if r not in crossing and not (r["exit_rule"] == "erasure" and key(r) in replaced)]
    twins = {key(r): r for r in rows} | {key(r): erasure[key(r)] for r in crossing}
    pairs = []
    for r in longer + crossing:
        t = twins.get(key(r)) or {}
        pairs.append({"case": r["case"], "stall_t_s": r["stall_t_s"], "exit_rule": r["exit_rule"],
                      "outcome": r["outcome"], "T_d_over_dry": r["T_d_over_dry"],
                      "sim_end_s": r["sim_end_s"], "n_left": r.get("n_left"), "twin": t.get("case"),
                      "twin_outcome": t.get("outcome"), "twin_n_left": t.get("n_left"),
                      # a rerun replays its twin only from the same packing (older code made other fills)
                      "replay": t.get("h_bed_m") is not None and r.get("h_bed_m") == t.get("h_bed_m"),
                      "restarted": None if r.get("n_left") is None or t.get("n_left") is None
                      or r.get("h_bed_m") != t.get("h_bed_m") else r["n_left"] < t["n_left"]})
    return rows + taking, pairs


def ended_early(rows):
    """The erasure-rule records the stop rule ended less than a window after a sphere last crossed the outlet
    plane (the crossing rule would have run them on), with the spheres that crossed in that last window; the
    ones that arched at the opening (every crossing within FAST_ARCH_S of it) apart."""
    out = []
    for r in rows:
        if r["exit_rule"] != "erasure" or r["outcome"] not in ("arched", "empty-with-residue") or r["t_crossed_s"] is None:
            continue
        window = r["stall_t_s"] or STUDY_STALL_S
        if r["sim_end_s"] - r["t_crossed_s"] < window - 1e-9:
            out.append({"case": r["case"], "design": r["design"], "cstarK": r["cstarK"], "outcome": r["outcome"],
                        "sim_end_s": r["sim_end_s"], "since_crossing_s": round(r["sim_end_s"] - r["t_crossed_s"], 4),
                        "crossed_in_window": r["crossed_in_window"], "n_left": r["n_left"],
                        "at_opening": r["t_crossed_s"] <= FAST_ARCH_S})
    return out


def _mid_flow_clause(early, slowest=None):
    """The summary sentence's note on the records the older exit rule stopped after a flow ('' if none)."""
    late = [x for x in early if not x["at_opening"] and x.get("in_cells", True)]
    if not late:
        return ""
    among = slowest is not None and slowest["case"] in {x["case"] for x in late}
    return (f"; {len(late)} record(s) of {', '.join(sorted({x['design'] for x in late}))} in the cells"
            + (", the slowest among them," if among else "")
            + " were stopped by the older exit rule while spheres still crossed the outlet, so their T_d is a lower bound")


def record_row(rec, folder, dry):
    """The study's measures of one record (dry: its design's dry_reference)."""
    meta = rec.meta
    design, vib = design_of(meta)
    # steady rate over 10-90 % of the mass; of the mass that left when a residue stays on the walls
    su = records.startup_and_steady(rec.t, rec.mass, last=0.9 * rec.discharged_fraction if rec.residue else 0.9)
    slow = records.slow_fraction(rec.t, rec.mass, dry["steady_rate_kg_s"] or 0.0)
    td, body_s = meta.get("T_d_s"), t90(rec)
    row = {"case": f"{folder}/{rec.case}", "design": design, "vib_gamma": vib,
           "vib_freq_Hz": ((meta.get("inputs") or {}).get("vibration") or {}).get("freq_Hz"),
           "cstar": rec.cstar, "K": force_factor(meta) if rec.cstar > 0 else 0.0, "seed": meta["seed"],
           "outcome": rec.outcome, "T_d_s": td, "T_d_over_dry": td / dry["T_d_s"] if td and dry["T_d_s"] else None,
           "t_max_s": (meta.get("inputs") or {}).get("t_max_s"), "sim_end_s": meta["sim_end_s"],
           "arrest_s": arrest_time(rec) if rec.blocked else None,
           "startup_over_dry": su["t_first_s"] / dry["t10_s"] if su["t_first_s"] and dry["t10_s"] else None,
           "steady_over_dry": (su["steady_rate_kg_s"] / dry["steady_rate_kg_s"]
                               if su["steady_rate_kg_s"] and dry["steady_rate_kg_s"] else None),
           "t90_over_dry": body_s / dry["t90_s"] if body_s and dry.get("t90_s") else None,
           "slow_fraction": slow["fraction"], "stalls": records.stalls(rec.t, rec.n), "cpu_s": meta.get("cpu_s"),
           "n_left": meta.get("n_left"), "h_bed_m": meta.get("h_bed_m"),
           "stall_t_s": ((meta.get("inputs") or {}).get("record") or {}).get("stall_t_s"),
           "exit_rule": "crossing" if "t_last_crossed_s" in meta else "erasure",
           "t_crossed_s": records.last_crossing(rec.t, rec.n),
           "discharge_cpu_s": (meta["cpu_s"] - meta["fill_cpu_s"]) if meta.get("cpu_s") and meta.get("fill_cpu_s")
           is not None else None}
    row["cstarK"] = round(row["cstar"] * row["K"], 6)
    window = row["stall_t_s"] or STUDY_STALL_S
    n = np.asarray(rec.n, float)
    row["crossed_in_window"] = int(n[np.asarray(rec.t) >= rec.t[-1] - window - 1e-9][0] - n[-1]) if len(n) else 0
    row["irregular_seed"] = irregular_seed(row)
    row["fast_outcome"] = (rec.blocked and row["arrest_s"] <= FAST_ARCH_S) or (
        td is not None and row["T_d_over_dry"] is not None and row["T_d_over_dry"] <= FAST_EMPTY)
    return row


def irregular_seed(row):
    """True when one record meets the criteria's per-seed part: it empties (or is still flowing at a
    t_max >= LONG_T_MAX) and is slow (T_d >= SLOW_TD x dry) or hangs (slow fraction >= SLOW_FRACTION)."""
    flowing_long = row["outcome"] == records.CENSORED and (row["t_max_s"] or 0) >= LONG_T_MAX
    emptied = row["T_d_s"] is not None
    if not (emptied or flowing_long):
        return False
    slow = flowing_long or (row["T_d_over_dry"] is not None and row["T_d_over_dry"] >= SLOW_TD)
    return bool(slow or row["slow_fraction"] >= SLOW_FRACTION)


def cell_table(rows):
    """Cells keyed "design|c*K|Gamma": counts, P(arch) with interval, the irregular test."""
    cells = {}
    for r in rows:
        if r["design"].startswith("dry"):
            continue
        cells.setdefault(f"{r['design']}|{r['cstarK']:g}|{r['vib_gamma']:g}", []).append(r)
    out = {}
    for key, rs in sorted(cells.items(), key=lambda kv: (kv[0].split("|")[0], float(kv[0].split("|")[1]),
                                                         float(kv[0].split("|")[2]))):
        n, k_arch = len(rs), sum(1 for r in rs if r["outcome"] in ("arched", "blocked"))
        p, lo, hi = clopper_pearson(k_arch, n)
        n_irr = sum(r["irregular_seed"] for r in rs)
        out[key] = {"design": rs[0]["design"], "cstarK": rs[0]["cstarK"], "vib_gamma": rs[0]["vib_gamma"],
                    "n": n, "outcomes": {o: sum(1 for r in rs if r["outcome"] == o) for o in sorted({r["outcome"] for r in rs})},
                    "p_arch": p, "p_arch_lo": lo, "p_arch_hi": hi,
                    "T_d_over_dry": spread([r["T_d_over_dry"] for r in rs]),
                    "t90_over_dry": spread([r.get("t90_over_dry") for r in rs]),
                    "slow_fraction": spread([r["slow_fraction"] for r in rs]),
                    "n_irregular_seeds": n_irr, "judged": n >= MIN_SEEDS,
                    "irregular_T_d_over_dry": spread([r["T_d_over_dry"] for r in rs if r["irregular_seed"]]),
                    "irregular_slow_fraction": spread([r["slow_fraction"] for r in rs if r["irregular_seed"]]),
                    "irregular_t90_over_dry": spread([r.get("t90_over_dry") for r in rs if r["irregular_seed"]]),
                    "irregular": n >= MIN_SEEDS and n_irr >= MIN_IRREGULAR,
                    "all_fast": all(r["fast_outcome"] for r in rs),
                    "n_not_fast": sum(not r["fast_outcome"] for r in rs),
                    "cpu_s": spread([r.get("cpu_s") for r in rs])["median"], "cases": [r["case"] for r in rs]}
    return out


def band(cells, design, gamma=0.0):
    """c*K values of a design's band: where the arch fraction differs from a neighbour's, plus one
    value each side (sorted); [] with fewer than 3 values."""
    xs = sorted((c["cstarK"], c["p_arch"]) for c in cells.values() if c["design"] == design and c["vib_gamma"] == gamma)
    if len(xs) < 3:
        return [x for x, _ in xs]
    core = {i for i in range(len(xs)) for j in (i - 1, i + 1)
            if 0 <= j < len(xs) and (xs[j][1] != xs[i][1] or 0 < xs[i][1] < 1)}
    wide = {j for i in core for j in (i - 1, i, i + 1) if 0 <= j < len(xs)}
    return [xs[i][0] for i in sorted(wide)]


def support_line(c, m):
    """How strong a supporting cell is: its irregular seeds, their T_d / dry and slow fractions, against
    the matched cell m (the paper's T / dry is set beside it in the report)."""
    td, sf, body = c["irregular_T_d_over_dry"], c["irregular_slow_fraction"], c.get("irregular_t90_over_dry")
    rng = lambda x: "-" if not x["n"] else (f"{x['min']:.2f}" if x["min"] == x["max"] else f"{x['min']:.2f}-{x['max']:.2f}")
    return (f"{c['design']} c*K {c['cstarK']:g}" + (f" Gamma {c['vib_gamma']:g}" if c["vib_gamma"] else "")
            + f": {c['n_irregular_seeds']} of {c['n']} seeds irregular (T_d {rng(td)} x dry"
            + (f", 90 % of the mass that left in {rng(body)} x dry" if body and body["n"] else "")
            + f", slow fraction {rng(sf)}), "
            f"against {m['n_irregular_seeds']} of {m['n']} in {m['design']}"
            + (f" Gamma {m['vib_gamma']:g}" if m["vib_gamma"] else (" without vibration" if c["vib_gamma"] else "")))


def verdict(cells, name, pairs):
    """One hypothesis under the criteria: supported / refuted / open, with the cells behind it.
    pairs: (design with it, design without it), or (design, Gamma with, design, Gamma without)."""
    def cell(design, x, g):
        return cells.get(f"{design}|{x:g}|{g:g}")
    supported, supported_cells, band_cells, evidence, unjudged_twins, both_irregular = [], [], [], [], [], []
    for pair in pairs:
        with_h, gamma_with, without, gamma_without = pair if len(pair) == 4 else (pair[0], 0.0, pair[1], 0.0)
        for x in band(cells, with_h, gamma_with):
            c, m = cell(with_h, x, gamma_with), cell(without, x, gamma_without)
            band_cells.append(c)
            if c["irregular"] and m is not None and m["judged"] and not m["irregular"]:
                supported.append(f"{with_h} c*K {x:g}")
                supported_cells.append((c, m))
            if c["irregular"] and m is not None and m["judged"] and m["irregular"]:
                both_irregular.append(f"{with_h} c*K {x:g}" + (f" Gamma {gamma_with:g}" if gamma_with else "")
                                      + f" irregular ({c['n_irregular_seeds']} of {c['n']}), and so is {without} "
                                      f"without it ({m['n_irregular_seeds']} of {m['n']}): no test of it")
            if c["irregular"] and (m is None or not m["judged"]):     # support waits on the matched cell
                unjudged_twins.append(f"{without} c*K {x:g} ({0 if m is None else m['n']}/{MIN_SEEDS} seeds, "
                                      f"the matched cell of irregular {with_h})")
            evidence.append(f"{with_h} c*K {x:g}: {c['n']} seed(s), {c['n_irregular_seeds']} irregular, "
                            f"P(arch) {c['outcomes']}" + ("" if m is None else f"; {without}: {m['n']} seed(s), "
                                                          f"{m['n_irregular_seeds']} irregular"))
    judged = bool(band_cells) and all(c["judged"] for c in band_cells)
    if supported:
        v = "supported"
    elif judged and all(c["all_fast"] for c in band_cells):
        v = "refuted"
    else:
        v = "open"
    missing = [f"{c['design']} c*K {c['cstarK']:g} ({c['n']}/{MIN_SEEDS} seeds)" for c in band_cells if not c["judged"]]
    missing += [] if supported else unjudged_twins
    if v == "open":     # judged cells that neither support (too few irregular seeds) nor refute (a seed not fast)
        missing += both_irregular
        missing += [f"{c['design']} c*K {c['cstarK']:g}" + (f" Gamma {c['vib_gamma']:g}" if c["vib_gamma"] else "")
                    + f" undecided: {c['n_irregular_seeds']} of {c['n']} seeds irregular ({MIN_IRREGULAR} support),"
                    f" {c['n_not_fast']} neither arched within {FAST_ARCH_S:g} s nor emptied within {FAST_EMPTY:g}x dry"
                    f" (0 refute)" + ("" if not c["cpu_s"] else
                                      f"; {MIN_SEEDS} more seeds: about {MIN_SEEDS * c['cpu_s'] / 3600:.1f} CPU-h")
                    for c in band_cells if c["judged"] and not c["irregular"] and not c["all_fast"]]
    if not band_cells:
        missing = [f"no {p[0]} records yet" for p in pairs]
    return {"hypothesis": name, "verdict": v, "supported_by": supported,
            "support": [support_line(c, m) for c, m in supported_cells],
            "supported_cells": [[c["design"], c["cstarK"], c["vib_gamma"]] for c, _ in supported_cells],
            "band_cells": len(band_cells),
            "judged": judged, "cells_short_of_seeds": missing, "evidence": evidence}


def vibration_comparison(cells):
    """Each vibrated cell beside the same cell without vibration: irregular seeds of each and the
    two-sided Fisher exact p of the 2x2 table. Reported beside the verdict, not a criterion."""
    from scipy.stats import fisher_exact
    out = []
    for c in cells.values():
        m = cells.get(f"{c['design']}|{c['cstarK']:g}|0") if c["vib_gamma"] > 0 else None
        if m is None:
            continue
        k1, n1, k0, n0 = c["n_irregular_seeds"], c["n"], m["n_irregular_seeds"], m["n"]
        out.append({"design": c["design"], "cstarK": c["cstarK"], "vib_gamma": c["vib_gamma"],
                    "irregular_with": k1, "n_with": n1, "irregular_without": k0, "n_without": n0,
                    "fisher_p": float(fisher_exact([[k1, n1 - k1], [k0, n0 - k0]])[1])})
    return out


#: the designs whose alpha is fitted (results/bridge-model/README.md, "Alpha on the new designs"), each with
#: its family's dry controls; SD's alpha is the transition study's
ALPHA_DESIGNS = {"SW": "dry-S", "VD": "dry-V", "VW": "dry-V"}
ALPHA_P = observables.ALPHA_LEVEL     # the rank correlation's two-sided level


def alpha_cases(rows):
    """Cases the alpha study fits: every unvibrated record of ALPHA_DESIGNS and their dry controls."""
    families = set(ALPHA_DESIGNS) | set(ALPHA_DESIGNS.values())
    return sorted(r["case"] for r in rows if r["design"] in families and r["vib_gamma"] == 0.0)


def _paper_fit(fits, case):
    return ((fits.get(case) or {}).get("fits") or {}).get(observables.PAPER_OBSERVABLE, {}).get("whole", {})


def _rmse_rel(fits, row):
    """rmse of the paper-observable fit over the series' final loss (a fraction of the bed height)."""
    f = _paper_fit(fits, row["case"])
    return f["rmse"] / f["y_end_m"] if f.get("rmse") is not None and f.get("y_end_m") else None


#: the DEM's own outcome of a record, in the order of fracosc's classes it should match
DEM_OUTCOMES = {"flowed": "mass flow", "irregular": "irregular flow", "arched": "blocked"}


def dem_outcome(row):
    """The DEM's outcome of a record: arched, irregular (an emptied irregular seed) or flowed."""
    return "arched" if row["T_d_s"] is None else "irregular" if row["irregular_seed"] else "flowed"


def alpha_block(rows, fits, fracosc=None):
    """Per design of ALPHA_DESIGNS: the two alpha answers of the README's criteria on the paper's
    observable (mass, whole record), the per-cell alpha, the irregular seeds' alpha with their 95 %
    profile intervals, and every observable/window's rank correlations beside it."""
    out = {}
    for design, dry in ALPHA_DESIGNS.items():
        sel = [r for r in rows if r["design"] in (design, dry) and r["vib_gamma"] == 0.0 and r["case"] in fits]
        corrs = observables.correlations(sel, fits)
        main = next(c for c in corrs if (c["observable"], c["window"], c["param"], c["target"]) ==
                    (observables.PAPER_OBSERVABLE, "whole", "alpha", "cK"))
        emptied = [r for r in sel if r["T_d_s"] is not None and _paper_fit(fits, r["case"]).get("success")]
        if len(emptied) < 3 or len({r["cstarK"] for r in emptied}) < 2:
            falls = None
        else:
            falls = bool(main["rho"] is not None and main["rho"] < 0 and main["p"] < ALPHA_P)

        def bounds(r):
            iv = (_paper_fit(fits, r["case"]).get("intervals") or {}).get("alpha") or {}
            return iv.get("lo2"), iv.get("hi2")
        irr = [r for r in emptied if r["irregular_seed"]]
        calm = [r for r in emptied if not r["irregular_seed"]]
        hi_irr = [bounds(r)[1] for r in irr]
        lo_calm = [bounds(r)[0] for r in calm]
        if not irr or not calm or None in hi_irr or None in lo_calm:
            apart = None
        else:
            apart = bool(max(hi_irr) < min(lo_calm))
        cells = {}
        for r in sel:
            cells.setdefault(r["cstarK"], []).append(r)
        cell_rows = []
        for x in sorted(cells):
            fs = [_paper_fit(fits, r["case"]) for r in cells[x]]
            ok = [f for f in fs if f.get("success") and f.get("alpha") is not None]
            regimes = [fitting.classify(fracosc, f["alpha"]) for f in ok] if fracosc is not None else []
            cell_rows.append({"cstarK": x, "n": len(cells[x]), "n_fitted": len(ok),
                              "n_emptied": sum(r["T_d_s"] is not None for r in cells[x]),
                              "n_at_bound": sum(bool(f.get("alpha_at_bound")) for f in ok),
                              "alpha": spread([f["alpha"] for f in ok]),
                              "regimes": {g: regimes.count(g) for g in sorted(set(regimes))}})
        vs_dem = {}
        if fracosc is not None:
            for r in sel:
                f = _paper_fit(fits, r["case"])
                if f.get("success") and f.get("alpha") is not None:
                    row = vs_dem.setdefault(dem_outcome(r), {})
                    g = fitting.classify(fracosc, f["alpha"])
                    row[g] = row.get(g, 0) + 1
        out[design] = {"dry": dry, "vs_dem": vs_dem, "n_fitted": sum(bool(_paper_fit(fits, r["case"]).get("success")) for r in sel),
                       "n_emptied": len(emptied), "rank_alpha_cK": main, "falls_towards_blockage": falls,
                       "irregular_apart": apart, "cells": cell_rows, "correlations": corrs,
                       "irregular": [{"case": r["case"], "cstarK": r["cstarK"], "T_d_over_dry": r["T_d_over_dry"],
                                      "alpha": _paper_fit(fits, r["case"]).get("alpha"), "lo2": bounds(r)[0],
                                      "hi2": bounds(r)[1], "beta": _paper_fit(fits, r["case"]).get("beta"),
                                      "rmse_rel": _rmse_rel(fits, r)} for r in irr],
                       "calm_rmse_rel": spread([_rmse_rel(fits, r) for r in calm]),
                       "calm_lowest_lo2": min(lo_calm) if calm and None not in lo_calm else None}
    return out


def alpha_sentence(block):
    """One line per design: does alpha fall towards blockage, does it tell the irregular seeds apart."""
    word = {True: "yes", False: "no", None: "undefined (too few emptied records)"}
    parts = []
    for d, b in block.items():
        c = b["rank_alpha_cK"]
        rho = "-" if c["rho"] is None else f"rho = {c['rho']:+.2f}, p = {c['p']:.2g}"
        text = (f"{d}: alpha falls towards blockage: {word[b['falls_towards_blockage']]} ({rho}, n = {c['n']}); "
                f"tells the irregular seeds apart: {word[b['irregular_apart']] if b['irregular'] else 'no irregular seed'}")
        miss = [x["rmse_rel"] for x in b["irregular"] if x["rmse_rel"] is not None]
        if miss and b["calm_rmse_rel"]["n"]:
            span = f"{100 * min(miss):.0f}" + ("" if round(100 * min(miss)) == round(100 * max(miss)) else f"-{100 * max(miss):.0f}")
            text += (f" (their fits miss by an rmse of {span} % of the final "
                     f"loss, the other emptied seeds' by {100 * b['calm_rmse_rel']['median']:.1f} %)")
        parts.append(text)
    return "; ".join(parts) + "."


LAW_OF = {"S": "scholtes", "V": "viscel-cap"}
WALLS_OF = {"D": "dry", "W": "wet"}
PLAN_T_MAX, PLAN_STALL_S = 40.0, STUDY_STALL_S       # the campaign's t_max and stop-rule window (s)


def band_plan(rows, cells, planned=()):
    """The cases the criteria still need, as (design, c*, K, seed): MIN_SEEDS seeds in every band
    cell of each hypothesis's design with it and in the matched cell without it (vibration: its own
    tables). A cell's new seeds take the (c*, K) of its records, else of the matched cell's; seeds are
    the lowest not yet used; case names in `planned` (other tables, not yet run) are left out."""
    need = set()
    for pairs in HYPOTHESES.values():
        for with_h, without in pairs:
            for x in band(cells, with_h):
                need |= {(with_h, x), (without, x)}
    out = []
    for design, x in sorted(need):
        here = [r for r in rows if r["design"] == design and r["cstarK"] == x and r["vib_gamma"] == 0.0]
        like = here or [r for r in rows if r["design"] in DESIGNS and r["cstarK"] == x and r["vib_gamma"] == 0.0]
        pairs = sorted((r["cstar"], r["K"]) for r in like)
        cstar, K = max(pairs, key=pairs.count)
        used, seed = {r["seed"] for r in here}, 0
        while len(used) < MIN_SEEDS:
            seed += 1
            if seed not in used:
                used.add(seed)
                if plan_case_name(design, cstar, K, seed) not in planned:
                    out.append((design, cstar, K, seed))
    return out


def plan_case_name(design, cstar, K, seed):
    """The campaign's case name, e.g. VW-K14-c0.75-s2."""
    return f"{design}-K{K:g}-c{cstar:.2f}-s{seed}"


def plan_table(plan, cost):
    """The sweep table (yade_scripts/tables format) of band_plan's cases, with a header saying where
    they come from and their CPU estimate (cost: the summary's cost per design)."""
    cpu = sum((cost.get(d) or {}).get("cpu_s", {}).get("median") or 0.0 for d, *_ in plan)
    lines = ["# Bridge-model study, stage 2: the band seeds the criteria still need (results/bridge-model/README.md),",
             "# placed from the records by `python -m analysis.bridge_study --plan` (band_plan): 5 seeds in every band",
             f"# cell and in its matched cell. {len(plan)} cases, about {cpu / 3600:.1f} CPU-h at each design's median cost.",
             "description          cstar  seed  law           walls  force_factor  t_max  stall_t"]
    for design, cstar, K, seed in plan:
        lines.append(f"{plan_case_name(design, cstar, K, seed):<20} {cstar:<6.2f} {seed:<5d} "
                     f"{repr(LAW_OF[design[0]]):<13} {repr(WALLS_OF[design[1]]):<6} {K:<13.1f} {PLAN_T_MAX:<6.1f} "
                     f"{PLAN_STALL_S:.1f}")
    return "\n".join(lines) + "\n", cpu


def planned_cases(tables_dir, skip=None):
    """Case names of the campaign's tables (bridge-model-*.table) other than `skip`."""
    names = set()
    for t in sorted(Path(tables_dir).glob("bridge-model-*.table")):
        if skip is not None and t.resolve() == Path(skip).resolve():
            continue
        body = [ln.split()[0] for ln in t.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
        names |= set(body[1:])
    return names


#: the c* of the physical row (K = 1), the paper's Fig. 7 values and the stage-3 table's 0.5
PHYSICAL_CSTARS = (0.1, 0.25, 0.5, 1.0)


def physical_extremes(phys):
    """(slowest emptied K = 1 record of any design as (T_d/dry, design, c*) or None, the paper's T/dry range
    (lo, hi) at c* < 1 (c* = 1 is its blockage) or None) of a physical_row dict."""
    k1 = [(e[d]["T_d_over_dry"]["max"], d, c) for c, e in phys.items() for d in DESIGNS
          if e.get(d) and e[d]["T_d_over_dry"]["n"]]
    paper = [e["paper_over_dry"] for c, e in phys.items() if e["paper_over_dry"] and float(c) < 1.0]
    return (max(k1) if k1 else None), ((min(paper), max(paper)) if paper else None)


def physical_row(rows):
    """The calibrated bridge (K = 1, no vibration) at the paper's c*, per design, beside the paper's
    emptying time T (Sect. 4) and its ratio to the dry T (0.88 s): {c*: {"paper_T_s", "paper_over_dry",
    design: {"n", "outcomes", "T_d_s", "T_d_over_dry"} (spreads over the seeds)}}."""
    dry_T = paper.T_TOTAL_S[0.0]
    out = {}
    for c in PHYSICAL_CSTARS:
        T = paper.T_TOTAL_S.get(c)
        entry = {"paper_T_s": T, "paper_over_dry": None if T is None else T / dry_T}
        for d in DESIGNS:
            rs = [r for r in rows if r["design"] == d and r["K"] == 1.0 and r["vib_gamma"] == 0
                  and abs(r["cstar"] - c) < 1e-9]
            if rs:
                entry[d] = {"n": len(rs), "outcomes": {o: sum(1 for r in rs if r["outcome"] == o)
                                                       for o in sorted({r["outcome"] for r in rs})},
                            "T_d_s": spread([r["T_d_s"] for r in rs]),
                            "T_d_over_dry": spread([r["T_d_over_dry"] for r in rs])}
        out[f"{c:g}"] = entry
    return out


def irregular_clause(cells):
    """The summary sentence's list of the cells that show the irregular regime, with how slow their
    irregular seeds were (T_d and t90 against dry), and the designs with none."""
    irr = [c for c in cells.values() if c["irregular"]]
    if not irr:
        return "; no cell shows the irregular regime"
    def one(c):
        td, t90 = c["irregular_T_d_over_dry"], c["irregular_t90_over_dry"]
        gamma = f" Gamma {c['vib_gamma']:g}" if c["vib_gamma"] else ""
        slow = (f"; T_d {td['min']:.1f}-{td['max']:.1f} x dry" if td["n"] else "") + (
            f", t90 {t90['min']:.1f}-{t90['max']:.1f} x dry" if t90["n"] else "")
        return f"{c['design']} c*K {c['cstarK']:g}{gamma} ({c['n_irregular_seeds']} of {c['n']} seeds{slow})"
    seen, with_irr = {c["design"] for c in cells.values()}, {c["design"] for c in irr}
    none = [d for d in DESIGNS if d in seen and d not in with_irr]
    return ("; the irregular regime shows in " + ", ".join(one(c) for c in irr)
            + (f", in no cell of {' or '.join(none)}" if none else ""))


def analyse(bridge_dir, transition_dir, fracosc=None, cache=None, progress=None):
    """The summary dict of the study. fracosc: fit alpha (alpha_block); cache: the 'fits' of an
    earlier summary, reused per record when its input key matches."""
    bm, refused = read_folder(bridge_dir)
    sd, ref2 = read_folder(transition_dir, want=lambda name: "stall" not in name)
    refused.update({f"transition/{k}": v for k, v in ref2.items()})
    dry = {"S": dry_reference([r for r in sd if r.cstar == 0]),
           "V": dry_reference([r for r in bm if r.cstar == 0 and design_of(r.meta)[0] == "dry-V"])}
    rows = []
    for folder, recs in (("transition", sd), ("bridge-model", bm)):
        for r in recs:
            d = design_of(r.meta)[0]
            letter = d[-1] if d.startswith("dry") else d[0]
            if letter in dry and dry[letter]["n"]:
                rows.append(record_row(r, folder, dry[letter]))
    early = ended_early(rows)
    rows, stop_rule = stop_rule_pairs(rows)
    in_cells = {r["case"] for r in rows}
    for x in early:                                   # replaced by a crossing-rule rerun, or a rerun itself
        x["in_cells"] = x["case"] in in_cells
    cells = cell_table(rows)
    verdicts = [verdict(cells, name, pairs) for name, pairs in HYPOTHESES.items()]
    vib = sorted({(c["design"], c["vib_gamma"]) for c in cells.values() if c["vib_gamma"] > 0})
    verdicts.append(verdict(cells, "perturbation (vibration)", [(d, g, d, 0.0) for d, g in vib]) if vib else
                    {"hypothesis": "perturbation (vibration)", "verdict": "open", "supported_by": [], "supported_cells": [], "band_cells": 0,
                     "judged": False, "cells_short_of_seeds": ["no vibrated case yet"], "evidence": []})
    cost = {}
    for d in DESIGNS + ("dry-S", "dry-V"):
        rs = [r for r in rows if r["design"] == d and r["case"].startswith("bridge-model/")]
        if rs:
            cost[d] = {"n": len(rs), "cpu_s": spread([r["cpu_s"] for r in rs]),
                       "discharge_cpu_per_sim_s": spread([r["discharge_cpu_s"] / r["sim_end_s"]
                                                          for r in rs if r["discharge_cpu_s"] and r["sim_end_s"]])}
    new = [r for r in rows if r["case"].startswith("bridge-model/") and not r["design"].startswith("dry")]
    slowest = max((r for r in new if r["T_d_over_dry"] is not None), key=lambda r: r["T_d_over_dry"], default=None)
    sentence = (f"{len(new)} wet record(s) of this campaign so far ("
                + ", ".join(f"{d} {sum(1 for r in new if r['design'] == d)}" for d in DESIGNS) + "); verdicts: "
                + "; ".join(f"{v['hypothesis']} {v['verdict']}" for v in verdicts)
                + "".join(f" ({x['design']} c*K {x['cstarK']:g} Gamma {x['vib_gamma']:g}: {x['irregular_with']} of "
                          f"{x['n_with']} seeds irregular against {x['irregular_without']} of {x['n_without']} without, "
                          f"Fisher p = {x['fisher_p']:.2f})" for x in vibration_comparison(cells)
                          if [x["design"], x["cstarK"], x["vib_gamma"]] in verdicts[-1]["supported_cells"])
                + irregular_clause(cells)
                + ("" if slowest is None else f"; the slowest emptied one so far, {slowest['case'].split('/', 1)[1]}, "
                   f"took {slowest['T_d_over_dry']:.2f} x its dry T_d")
                + _mid_flow_clause(early, slowest) + ".")
    phys = physical_row(rows)
    top, paper_range = physical_extremes(phys)
    if top and paper_range:
        sentence = sentence[:-1] + (f"; at the calibrated bridge (K = 1) and the paper's c* no record of any design took "
                                    f"more than {top[0]:.2f} x its dry T_d, where the paper's T is "
                                    f"{paper_range[0]:.1f}-{paper_range[1]:.1f} x its dry one.")
    fits, alpha = {}, None
    if fracosc is not None:
        by_case = {f"{folder}/{r.case}": r for folder, recs in (("transition", sd), ("bridge-model", bm)) for r in recs}
        for case in alpha_cases(rows):
            fits[case] = observables.cached_fits(fracosc, by_case[case], (cache or {}).get(case), progress, case)
        alpha = alpha_block(rows, fits, fracosc)
    return {"generated_by": "python -m analysis.bridge_study", "sentence": sentence, "fits": fits, "alpha": alpha,
            "alpha_sentence": alpha_sentence(alpha) if alpha else None,
            "criteria": {
                "min_seeds": MIN_SEEDS, "min_irregular_seeds": MIN_IRREGULAR, "slow_T_d": SLOW_TD,
                "slow_fraction": SLOW_FRACTION, "slow_rate": records.SLOW_RATE, "slow_window_s": records.SLOW_WINDOW_S,
                "long_t_max_s": LONG_T_MAX, "fast_arch_s": FAST_ARCH_S, "fast_empty": FAST_EMPTY},
            "dry_reference": dry, "records": rows, "cells": cells, "bands": {d: band(cells, d) for d in DESIGNS},
            "verdicts": verdicts, "vibration_comparison": vibration_comparison(cells), "physical_row": phys, "cost": cost, "stop_rule": stop_rule,
            "ended_early": early,
            "refused": refused}
