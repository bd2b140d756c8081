"""The bridge-model study (results/bridge-model/README.md): four designs, what each factor does to the
discharge, and one answer per question, generated from the records under the one discharge classifier
(analysis.core.classify: outcome, shape, irregular, paper-like).

    .venv/bin/python -m analysis.bridge_model [--bridge-model results/bridge-model]
        [--transition results/transition] [--results results] [--figures figures]
    .venv/bin/python -m analysis.bridge_model --plan yade_scripts/tables/bridge-model-2-band-coarse.table

Designs: SD = Scholtès + dry walls (results/transition), SW = Scholtès + wet walls, VD = viscel-cap
(constant-volume bridges) + dry walls, VW = viscel-cap + wet walls; a record's design comes from its
meta.json (contact_law, inputs.wall_bridges), its vibration from inputs.vibration. Each design is
measured against its own dry control (SD, SW: Hertz-Mindlin at c* = 0 in results/transition; VD, VW:
viscel-cap at c* = 0 in results/bridge-model), so a change of contact law is not read as a bridge effect.

Per record: the classifier's Label (classify.Label.as_dict: outcome, shape, flags, irregular, paper_like,
residue, wall share, T_d and t90 in s and over dry), beside the stop rule's own outcome (`stop_outcome`),
the start-up (time to 10 % of m0) and steady rate (10-90 %) against dry, the arrest time (s) of an arched
record, CPU (s). Per cell (design, c* K, vibration Gamma): counts of outcomes and shapes, P(arch) with its
Clopper-Pearson interval, t90/dry and T_d/dry spreads, residue (% of m0) and wall share of the wall films.
Per factor: the pre-registered rule read with the classifier's `irregular`, a plain sentence of what the
factor does, and yes / no / open answers for the claims table. The stop-rule reruns (another stall window,
or the outlet-crossing exit rule) beside their 1 s twins. Alpha (fracosc.fit, analysis.observables) of every
SW, VD and VW record and their dry controls, beside the fit's rmse in % of h_bed. Writes
results/bridge_model_summary.json, results/bridge_model.md, figures/fig_bridge_model_map.png and the CSV
tables of results/bridge-model (records, cells, stoprule, labels_old_new).
"""
import math
from pathlib import Path

import numpy as np
import scipy.stats

from ..alpha import fitting, observables
from ..core import classify, paper, records
from ..core.records import arrest_time
from ..core.stats import LEVEL, clopper_pearson, spread

DESIGNS = ("SD", "SW", "VD", "VW")
LAW_LETTER = {"scholtes": "S", "viscel-cap": "V"}
# the pre-registered rule of results/bridge-model/README.md (2026-12-17), its per-seed part now the classifier's
MIN_SEEDS = classify.CELL_MIN_SEEDS            # a cell is judged with at least this many seeds ...
MIN_IRREGULAR = classify.CELL_MIN_IRREGULAR    # ... of which at least this many are irregular (classify.cell_shows_regime)
STUDY_STALL_S = 1.0          # the study's stop-rule window (s); records with another are stop-rule reruns
FAST_ARCH_S = 0.5            # refuted: every seed in the band arches within this (s) of the opening ...
FAST_EMPTY = 2.0             # ... or empties within FAST_EMPTY x the dry T_d
HYPOTHESES = {"wall bridges": [("SW", "SD"), ("VW", "VD")],
              "bridge range (constant volume)": [("VD", "SD"), ("VW", "SW")]}
#: the perturbation's verdict rests on these seeds, fixed in advance (README, plan 4); seeds 6-10 of SD
#: c*K 11.25 Gamma 0.2 were added on 2026-12-22, after seeds 1-5 had given their result: an exploratory extension
PRE_REGISTERED_SEEDS = (1, 2, 3, 4, 5)
EXTENSION_NOTE = "decided after seeing seeds 1-5; table written 2026-12-22"
#: the claims table's short name of each factor
FACTOR_IDS = {"wall bridges": "wall_bridges", "bridge range (constant volume)": "bridge_range",
              "perturbation (vibration)": "vibration"}
#: eq. (8) describes a record when its fit's rmse is at most this fraction of h_bed
DESCRIBES_RMSE = 0.03
OUTCOME_ORDER = classify.OUTCOMES
SHAPE_ORDER = classify.SHAPES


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
    """Records of a folder (every case dir with a complete meta.json); want: case-name filter. A hidden dir
    (.tmp-*: a case a campaign is still writing) is not a case."""
    out, refused = [], {}
    folder = Path(folder)
    if not folder.is_dir():
        return out, refused
    for d in sorted(p for p in folder.iterdir() if not p.name.startswith(".") and (p / "meta.json").exists()):
        if want is not None and not want(d.name):
            continue
        try:
            out.append(records.read_case(d))
        except records.RecordError as err:
            refused[d.name] = str(err)
    return out, refused


def dry_reference(recs):
    """(classify.DryReference of a design family's dry controls, the summary's dict of it): medians of
    T_d (s), t90 (s), the start-up time to 10 % of m0 (s) and the steady rate over 10-90 % (kg/s)."""
    ref = classify.dry_reference(recs)
    rows = [records.startup_and_steady(r.t, r.mass) for r in recs]
    med = lambda k: spread([x[k] for x in rows])["median"]
    lo, hi = ref.T_d_range or (None, None)
    return ref, {"n": ref.n, "T_d_s": ref.T_d, "T_d_min_s": lo, "T_d_max_s": hi, "t90_s": ref.t90,
                 "t10_s": med("t_first_s"), "steady_rate_kg_s": med("steady_rate_kg_s"), "cases": list(ref.cases)}


def _key(r):
    """A record's twin key: (design, c*, K, Gamma, seed); two (c*, K) of one c* K are two scenes."""
    return r["design"], r["cstar"], r["K"], r["vib_gamma"], r["seed"]


def rerun_kind(r):
    """'stall window' for a record made with another stall window than STUDY_STALL_S, else None."""
    return "stall window" if (r["stall_t_s"] or STUDY_STALL_S) != STUDY_STALL_S else None


def stop_rule_pairs(rows):
    """(the study's rows, the stop-rule reruns beside their twins). A rerun is a record with another stall window
    than STUDY_STALL_S, or one made under the outlet-crossing exit rule (silo.LeavingClock) whose twin was made
    under the older erasure rule (a sphere left only once erased 6 cm under the outlet). A stall-window rerun's
    twin is the 1 s record of the same design, c*, K, Gamma and seed under the same exit rule (else the study's
    record of that key); a crossing-rule rerun's, the erasure record. The older rule could stop a flow while
    spheres still left the silo, so a crossing-rule rerun with the study's window replaces its twin in the
    study's rows (one capped at a shorter t_max only if it ended before the cap). Each pair carries both labels
    (outcome, shape), T_d, t90 and sim_end (s), and whether the label changed."""
    longer = [r for r in rows if rerun_kind(r)]
    ids = {id(r) for r in longer}
    base = [r for r in rows if id(r) not in ids]
    erasure = {_key(r): r for r in base if r["exit_rule"] == "erasure"}
    crossing = [r for r in base if r["exit_rule"] == "crossing" and _key(r) in erasure]
    taking = [r for r in crossing if r["stop_outcome"] != records.CENSORED
              or (r["t_max_s"] or 0) >= (erasure[_key(r)]["t_max_s"] or 0)]
    replaced, cross_ids = {_key(x) for x in taking}, {id(r) for r in crossing}
    study = [r for r in base if id(r) not in cross_ids and not (r["exit_rule"] == "erasure" and _key(r) in replaced)]
    by_key = {_key(r): r for r in study}

    def twin_of(r):
        if id(r) in cross_ids:
            return erasure[_key(r)]
        same = [x for x in base if _key(x) == _key(r) and x["exit_rule"] == r["exit_rule"]]
        return same[0] if same else by_key.get(_key(r))

    pairs = []
    for r in longer + crossing:
        t = twin_of(r) or {}
        label, twin_label = (r["outcome"], r["shape"]), (t.get("outcome"), t.get("shape"))
        pairs.append({"case": r["case"], "kind": rerun_kind(r) or "exit rule", "design": r["design"],
                      "cstarK": r["cstarK"], "vib_gamma": r["vib_gamma"], "seed": r["seed"],
                      "stall_t_s": r["stall_t_s"], "exit_rule": r["exit_rule"], "t_max_s": r["t_max_s"],
                      "stop_outcome": r["stop_outcome"], "outcome": r["outcome"], "shape": r["shape"],
                      "T_d_s": r["T_d"], "t90_s": r["t90"], "T_d_over_dry": r["T_d_over_dry"],
                      "sim_end_s": r["sim_end_s"], "n_left": r.get("n_left"),
                      "twin": t.get("case"), "twin_stall_t_s": t.get("stall_t_s"), "twin_exit_rule": t.get("exit_rule"),
                      "twin_stop_outcome": t.get("stop_outcome"), "twin_outcome": t.get("outcome"),
                      "twin_shape": t.get("shape"), "twin_T_d_s": t.get("T_d"), "twin_t90_s": t.get("t90"),
                      "twin_sim_end_s": t.get("sim_end_s"), "twin_n_left": t.get("n_left"),
                      # a rerun still flowing at a cap shorter than its twin's t_max is censored by the cap: undecided
                      "censored_by_cap": r["stop_outcome"] == records.CENSORED and (r["t_max_s"] or 0) < (t.get("t_max_s") or 0),
                      "label_changed": None if not t or (r["stop_outcome"] == records.CENSORED and (r["t_max_s"] or 0)
                                                         < (t.get("t_max_s") or 0)) else label != twin_label,
                      # a rerun replays its twin only from the same packing (older code made other fills)
                      "replay": t.get("h_bed_m") is not None and r.get("h_bed_m") == t.get("h_bed_m"),
                      "restarted": None if r.get("n_left") is None or t.get("n_left") is None
                      or r.get("h_bed_m") != t.get("h_bed_m") else r["n_left"] < t["n_left"]})
    return study + taking, pairs


def ended_early(rows):
    """The erasure-rule records the stop rule ended less than a window after a sphere last crossed the outlet
    plane (the crossing rule would have run them on), with the spheres that crossed in that last window; the
    ones that arched at the opening (every crossing within FAST_ARCH_S of it) apart."""
    out = []
    for r in rows:
        if (r["exit_rule"] != "erasure" or r["stop_outcome"] not in ("arched", "empty-with-residue")
                or r["t_crossed_s"] is None):
            continue
        window = r["stall_t_s"] or STUDY_STALL_S
        if r["sim_end_s"] - r["t_crossed_s"] < window - 1e-9:
            out.append({"case": r["case"], "design": r["design"], "cstarK": r["cstarK"], "outcome": r["outcome"],
                        "stop_outcome": r["stop_outcome"], "sim_end_s": r["sim_end_s"],
                        "since_crossing_s": round(r["sim_end_s"] - r["t_crossed_s"], 4),
                        "crossed_in_window": r["crossed_in_window"], "n_left": r["n_left"],
                        "at_opening": r["t_crossed_s"] <= FAST_ARCH_S})
    return out


#: the Label fields a study row carries (the Label's `case` is the row's without its folder)
LABEL_FIELDS = tuple(k for k in classify.Label("x", "empty", 0.0).as_dict() if k != "case")


def record_row(rec, folder, ref, dry):
    """The study's row of one record: the classifier's label against its design's DryReference `ref`, and
    the study's own measures against `dry` (dry_reference's dict)."""
    meta = rec.meta
    design, vib = design_of(meta)
    label = classify.classify(rec, ref).as_dict()
    # steady rate over 10-90 % of the mass; of the mass that left when a residue stays on the walls
    su = records.startup_and_steady(rec.t, rec.mass, last=0.9 * rec.discharged_fraction if rec.residue else 0.9)
    row = {"case": f"{folder}/{rec.case}", "design": design, "vib_gamma": vib,
           "vib_freq_Hz": ((meta.get("inputs") or {}).get("vibration") or {}).get("freq_Hz"),
           "cstar": rec.cstar, "K": force_factor(meta) if rec.cstar > 0 else 0.0, "seed": meta["seed"],
           "stop_outcome": rec.outcome,
           "t_max_s": (meta.get("inputs") or {}).get("t_max_s"), "sim_end_s": meta["sim_end_s"],
           "startup_over_dry": su["t_first_s"] / dry["t10_s"] if su["t_first_s"] and dry["t10_s"] else None,
           "steady_over_dry": (su["steady_rate_kg_s"] / dry["steady_rate_kg_s"]
                               if su["steady_rate_kg_s"] and dry["steady_rate_kg_s"] else None),
           "cpu_s": meta.get("cpu_s"), "n_left": meta.get("n_left"), "h_bed_m": meta.get("h_bed_m"),
           "stall_t_s": ((meta.get("inputs") or {}).get("record") or {}).get("stall_t_s"),
           "exit_rule": "crossing" if "t_last_crossed_s" in meta else "erasure",
           "t_crossed_s": records.last_crossing(rec.t, rec.n),
           "discharge_cpu_s": (meta["cpu_s"] - meta["fill_cpu_s"]) if meta.get("cpu_s") and meta.get("fill_cpu_s")
           is not None else None}
    row |= {k: label[k] for k in LABEL_FIELDS}
    row["cstarK"] = round(row["cstar"] * row["K"], 6)
    row["arrest_s"] = arrest_time(rec) if row["outcome"] == "arched" else None
    window = row["stall_t_s"] or STUDY_STALL_S
    n = np.asarray(rec.n, float)
    row["crossed_in_window"] = int(n[np.asarray(rec.t) >= rec.t[-1] - window - 1e-9][0] - n[-1]) if len(n) else 0
    row["fast_outcome"] = fast_outcome(row)
    return row


def fast_outcome(row):
    """The refuting rule's per-seed part: arched within FAST_ARCH_S of the opening, or empty within FAST_EMPTY
    x the dry T_d."""
    return bool((row["outcome"] == "arched" and row["arrest_s"] is not None and row["arrest_s"] <= FAST_ARCH_S) or (
        row["outcome"] == "empty" and row["T_d_over_dry"] is not None and row["T_d_over_dry"] <= FAST_EMPTY))


def _count(rs, field, order):
    """{value: count} of rows' `field`, in `order`, only values that occur."""
    return {v: sum(1 for r in rs if r[field] == v) for v in order if any(r[field] == v for r in rs)}


def cell_key(design, x, gamma):
    """The cells' key "design|c*K|Gamma"."""
    return f"{design}|{x:g}|{gamma:g}"


def cell_table(rows):
    """Cells keyed "design|c*K|Gamma": counts of the classifier's outcomes and shapes, P(arch) with its
    Clopper-Pearson interval, t90/dry and T_d/dry over the records that did not arch, residue (% of m0) and wall
    share of the wall films, irregular and paper-like seeds, and the pre-registered regime test."""
    cells = {}
    for r in rows:
        if not r["design"].startswith("dry"):
            cells.setdefault((r["design"], r["cstarK"], r["vib_gamma"]), []).append(r)
    out = {}
    for (design, x, g), rs in sorted(cells.items()):
        n, k_arch = len(rs), sum(1 for r in rs if r["outcome"] == "arched")
        p, lo, hi = clopper_pearson(k_arch, n)
        flowed = [r for r in rs if r["outcome"] != "arched"]
        films = [r for r in rs if r["outcome"] == "wall film"]
        irr = [r for r in rs if r["irregular"]]
        n_irr, n_paper = len(irr), sum(1 for r in rs if r["paper_like"])
        out[cell_key(design, x, g)] = {
            "design": design, "cstarK": x, "vib_gamma": g, "n": n, "seeds": sorted(r["seed"] for r in rs),
            "outcomes": _count(rs, "outcome", OUTCOME_ORDER), "shapes": _count(flowed, "shape", SHAPE_ORDER),
            "stop_rule_outcomes": _count(rs, "stop_outcome", sorted({r["stop_outcome"] for r in rs})),
            "n_arched": k_arch, "p_arch": p, "p_arch_lo": lo, "p_arch_hi": hi,
            "t90_over_dry": spread([r["t90_over_dry"] for r in flowed]),
            "T_d_over_dry": spread([r["T_d_over_dry"] for r in flowed]),
            "residue_pct": spread([100 * r["residue"] for r in films]),
            "wall_share": spread([r["wall_share"] for r in films]),
            "n_irregular_seeds": n_irr, "n_irregular": n_irr, "n_paper_like": n_paper, "judged": n >= MIN_SEEDS,
            "irregular": classify.cell_shows_regime(n, n_irr),
            "irregular_regime": classify.cell_shows_regime(n, n_irr),
            "paper_like": classify.cell_shows_regime(n, n_paper),
            "irregular_t90_over_dry": spread([r["t90_over_dry"] for r in irr]),
            "irregular_shapes": _count(irr, "shape", SHAPE_ORDER),
            "by_shape": {sh: {"n": sum(r["shape"] == sh for r in flowed),
                              "t90_over_dry": spread([r["t90_over_dry"] for r in flowed if r["shape"] == sh]),
                              "T_d_over_dry": spread([r["T_d_over_dry"] for r in flowed if r["shape"] == sh])}
                         for sh in SHAPE_ORDER if any(r["shape"] == sh for r in flowed)},
            "all_fast": all(r["fast_outcome"] for r in rs), "n_not_fast": sum(not r["fast_outcome"] for r in rs),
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


def _range(s, fmt="{:.1f}", unit=""):
    """'a-b' (or 'a') of a spread's min and max."""
    if not s or not s.get("n"):
        return "-"
    lo, hi = fmt.format(s["min"]), fmt.format(s["max"])
    return (lo if lo == hi else f"{lo}-{hi}") + unit


def _where(c):
    """'VW c*K 10.5' (with ' Gamma g' when vibrated)."""
    return f"{c['design']} c*K {c['cstarK']:g}" + (f" Gamma {c['vib_gamma']:g}" if c["vib_gamma"] else "")


def support_line(c, m):
    """How strong a supporting cell is: its irregular seeds, their shapes and t90 / dry, against the matched cell m."""
    shapes = ", ".join(f"{k} {v}" for k, v in c["irregular_shapes"].items())
    return (f"{_where(c)}: {c['n_irregular_seeds']} of {c['n']} seeds irregular ({shapes}; t90 "
            f"{_range(c['irregular_t90_over_dry'], '{:.2f}')} x dry), against {m['n_irregular_seeds']} of {m['n']} in "
            + (_where(m) if m["vib_gamma"] or not c["vib_gamma"] else f"{m['design']} without vibration"))


def verdict(cells, name, pairs):
    """One hypothesis under the pre-registered rule, its per-seed part the classifier's `irregular` (which never
    counts a tail or a wall film alone): supported / refuted / open, with the cells behind it.
    pairs: (design with it, design without it), or (design, Gamma with, design, Gamma without)."""
    supported, supported_cells, band_cells, evidence, unjudged_twins, both_irregular = [], [], [], [], [], []
    for pair in pairs:
        with_h, gamma_with, without, gamma_without = pair if len(pair) == 4 else (pair[0], 0.0, pair[1], 0.0)
        for x in band(cells, with_h, gamma_with):
            c, m = cells.get(cell_key(with_h, x, gamma_with)), cells.get(cell_key(without, x, gamma_without))
            band_cells.append(c)
            if c["irregular"] and m is not None and m["judged"] and not m["irregular"]:
                supported.append(f"{with_h} c*K {x:g}")
                supported_cells.append((c, m))
            if c["irregular"] and m is not None and m["judged"] and m["irregular"]:
                both_irregular.append(f"{_where(c)} irregular ({c['n_irregular_seeds']} of {c['n']}), and so is "
                                      f"{without} without it ({m['n_irregular_seeds']} of {m['n']}): no test of it")
            if c["irregular"] and (m is None or not m["judged"]):     # support waits on the matched cell
                unjudged_twins.append(f"{without} c*K {x:g} ({0 if m is None else m['n']}/{MIN_SEEDS} seeds, "
                                      f"the matched cell of irregular {with_h})")
            evidence.append(f"{with_h} c*K {x:g}: {c['n']} seed(s), {c['n_irregular_seeds']} irregular, "
                            f"outcomes {c['outcomes']}" + ("" if m is None else f"; {without}: {m['n']} seed(s), "
                                                          f"{m['n_irregular_seeds']} irregular"))
    judged = bool(band_cells) and all(c["judged"] for c in band_cells)
    v = "supported" if supported else "refuted" if judged and all(c["all_fast"] for c in band_cells) else "open"
    missing = [f"{c['design']} c*K {c['cstarK']:g} ({c['n']}/{MIN_SEEDS} seeds)" for c in band_cells if not c["judged"]]
    missing += [] if supported else unjudged_twins
    if v == "open":     # judged cells that neither support (too few irregular seeds) nor refute (a seed not fast)
        missing += both_irregular
        missing += [f"{_where(c)} undecided: {c['n_irregular_seeds']} of {c['n']} seeds irregular ({MIN_IRREGULAR} "
                    f"support), {c['n_not_fast']} neither arched within {FAST_ARCH_S:g} s nor emptied within "
                    f"{FAST_EMPTY:g}x dry (0 refute)" + ("" if not c["cpu_s"] else
                                                         f"; {MIN_SEEDS} more seeds: about {MIN_SEEDS * c['cpu_s'] / 3600:.1f} CPU-h")
                    for c in band_cells if c["judged"] and not c["irregular"] and not c["all_fast"]]
    if not band_cells:
        missing = [f"no {p[0]} records yet" for p in pairs]
    return {"hypothesis": name, "verdict": v, "supported_by": supported,
            "support": [support_line(c, m) for c, m in supported_cells],
            "supported_cells": [[c["design"], c["cstarK"], c["vib_gamma"]] for c, _ in supported_cells],
            "band_cells": len(band_cells), "judged": judged, "cells_short_of_seeds": missing, "evidence": evidence}


def _xs(cs):
    """'c*K 7.5, 10.5' of cells."""
    return "c*K " + ", ".join(f"{c['cstarK']:g}" for c in cs)


def factor_clauses(cells, with_h, without):
    """What design `with_h` shows that `without` (the same c* K, no vibration) does not, as clauses from the
    classifier's counts: wall film (residue % and wall share), tail, slowed body (t90 / dry), intermittent,
    S-shaped, and from which c* K every seed arches."""
    mine = [c for c in cells.values() if c["design"] == with_h and c["vib_gamma"] == 0]
    twin = lambda c: cells.get(cell_key(without, c["cstarK"], 0.0))
    out = []
    films = [c for c in mine if c["outcomes"].get("wall film")]
    if films:
        res = spread([v for c in films for v in (c["residue_pct"]["min"], c["residue_pct"]["max"]) if v is not None])
        share = spread([100 * v for c in films for v in (c["wall_share"]["min"], c["wall_share"]["max"]) if v is not None])
        k, n = sum(c["outcomes"]["wall film"] for c in films), sum(c["n"] for c in films)
        k0 = sum((twin(c) or {}).get("outcomes", {}).get("wall film", 0) for c in films)
        out.append(f"a wall film of {_range(res, '{:.0f}')} % of the mass"
                   + (f" ({_range(share, '{:.0f}')} % of it on the walls)"
                      if share["n"] else "") + f" at {_xs(films)} ({k} of {n} seeds; {without}: {k0})")
    for shape, what in (("tail", "a tail"), ("slowed body", "a slowed body"), ("intermittent", "intermittent stalls"),
                        ("S-shaped", "an S-shaped discharge")):
        hit = [c for c in mine if c["shapes"].get(shape)]
        if not hit:
            continue
        k, n = sum(c["shapes"][shape] for c in hit), sum(c["n"] for c in hit)
        k0 = sum((twin(c) or {}).get("shapes", {}).get(shape, 0) for c in hit)
        t90 = spread([v for c in hit for v in (c["by_shape"][shape]["t90_over_dry"]["min"],
                                               c["by_shape"][shape]["t90_over_dry"]["max"]) if v is not None])
        td = spread([v for c in hit for v in (c["by_shape"][shape]["T_d_over_dry"]["min"],
                                              c["by_shape"][shape]["T_d_over_dry"]["max"]) if v is not None])
        how = (f" (T_d {_range(td)}x dry with t90 {_range(t90)}x)" if shape == "tail" else
               f" (t90 {_range(t90)}x dry)" if shape == "slowed body" else "")
        out.append(f"{what}{how} at {_xs(hit)} ({k} of {n} seeds; {without}: {k0})")
    def first_all_arched(design):
        cs = sorted((c for c in cells.values() if c["design"] == design and c["vib_gamma"] == 0), key=lambda c: c["cstarK"])
        xs = [c["cstarK"] for i, c in enumerate(cs) if all(d["n_arched"] == d["n"] for d in cs[i:])]
        return xs[0] if xs else None
    a1, a0 = first_all_arched(with_h), first_all_arched(without)
    if a1 != a0:
        out.append(f"every seed arches from c*K {a1:g} on ({without}: " + ("never" if a0 is None else f"{a0:g}") + ")"
                   if a1 is not None else f"no c*K where every seed arches ({without}: from {a0:g})")
    return out


def factor_sentence(cells, name, pairs):
    """A plain sentence of what a factor does, from the classifier's counts, per pair of designs."""
    parts = []
    for with_h, without in pairs:
        clauses = factor_clauses(cells, with_h, without)
        parts.append(f"{with_h} against {without}: " + ("; ".join(clauses) if clauses else "no difference in outcome or shape"))
    return f"{name[0].upper()}{name[1:]}: " + "; ".join(parts) + "."


def _answer(verdict_word):
    return {"supported": "yes", "refuted": "no"}.get(verdict_word, "open")


def paper_like_answer(cells, pairs):
    """yes / no / open: does a design with the factor show the paper's irregular regime (paper_like in >= 3 of
    >= 5 seeds of a cell) where its matched design does not; open while a cell short of seeds has a paper-like
    seed and could still reach MIN_IRREGULAR; else no."""
    hits, short = [], []
    for pair in pairs:
        with_h, gw, without, g0 = pair if len(pair) == 4 else (pair[0], 0.0, pair[1], 0.0)
        for c in cells.values():
            if c["design"] != with_h or c["vib_gamma"] != gw:
                continue
            m = cells.get(cell_key(without, c["cstarK"], g0))
            if c["paper_like"] and m is not None and m["judged"] and not m["paper_like"]:
                hits.append(_where(c))
            if not c["judged"] and c["n_paper_like"] and c["n_paper_like"] + MIN_SEEDS - c["n"] >= MIN_IRREGULAR:
                short.append(_where(c))
    return ("yes" if hits else "open" if short else "no"), hits, short


def design_answers(cells, design, field="irregular"):
    """yes / no / open: does the design (no vibration) show the regime `field` (irregular or paper_like) in
    some judged cell (yes); open while a cell short of seeds has such a seed and could still reach
    MIN_IRREGULAR; else no. With the cells that do and the ones that still could."""
    count = "n_irregular_seeds" if field == "irregular" else "n_paper_like"
    cs = [c for c in cells.values() if c["design"] == design and c["vib_gamma"] == 0]
    hits = [c for c in cs if c[field]]
    could = [c for c in cs if not c["judged"] and c[count] and c[count] + MIN_SEEDS - c["n"] >= MIN_IRREGULAR]
    return ("yes" if hits else "open" if could else "no"), hits, could


def diff_interval(k1, n1, k0, n0, level=LEVEL):
    """Difference in proportions k1/n1 - k0/n0 with an exact conservative interval: the two Clopper-Pearson
    intervals at level sqrt(level) combined as [lo1 - hi0, hi1 - lo0] (independent samples: both cover with
    probability >= level). (difference, lo, hi)."""
    one = math.sqrt(level)
    p1, lo1, hi1 = clopper_pearson(k1, n1, one)
    p0, lo0, hi0 = clopper_pearson(k0, n0, one)
    if p1 is None or p0 is None:
        return None, None, None
    return p1 - p0, lo1 - hi0, hi1 - lo0


def _subset_cell(rows, design, x, gamma, seeds=None):
    """The cell table entry of one cell, restricted to `seeds` (None: all)."""
    rs = [r for r in rows if (r["design"], r["cstarK"], r["vib_gamma"]) == (design, x, gamma)
          and (seeds is None or r["seed"] in seeds)]
    return cell_table(rs).get(cell_key(design, x, gamma))


def vibration_comparison(rows, cells):
    """Each vibrated cell beside the same cell without vibration: irregular seeds of each on the pre-registered
    seeds (1-5) and on all seeds, the difference in proportions with diff_interval's exact 95 % interval, and the
    two-sided Fisher exact p. Reported beside the verdict, not a criterion; seeds beyond 1-5 are the exploratory
    extension (EXTENSION_NOTE)."""
    out = []
    for c in cells.values():
        if c["vib_gamma"] <= 0 or cell_key(c["design"], c["cstarK"], 0.0) not in cells:
            continue
        for which, seeds in (("seeds 1-5", PRE_REGISTERED_SEEDS), ("all seeds", None)):
            v = _subset_cell(rows, c["design"], c["cstarK"], c["vib_gamma"], seeds)
            m = _subset_cell(rows, c["design"], c["cstarK"], 0.0, seeds)
            if v is None or m is None or (seeds is None and v["seeds"] == list(PRE_REGISTERED_SEEDS)
                                          and m["seeds"] == list(PRE_REGISTERED_SEEDS)):
                continue
            k1, n1, k0, n0 = v["n_irregular_seeds"], v["n"], m["n_irregular_seeds"], m["n"]
            d, lo, hi = diff_interval(k1, n1, k0, n0)
            out.append({"design": c["design"], "cstarK": c["cstarK"], "vib_gamma": c["vib_gamma"], "seeds": which,
                        "seeds_with": v["seeds"], "seeds_without": m["seeds"],
                        "exploratory": seeds is None and (v["seeds"] != list(PRE_REGISTERED_SEEDS)
                                                          or m["seeds"] != list(PRE_REGISTERED_SEEDS)),
                        "irregular_with": k1, "n_with": n1, "irregular_without": k0, "n_without": n0,
                        "paper_like_with": v["n_paper_like"], "paper_like_without": m["n_paper_like"],
                        "difference": d, "difference_lo": lo, "difference_hi": hi,
                        "fisher_p": float(scipy.stats.fisher_exact([[k1, n1 - k1], [k0, n0 - k0]])[1])})
    return out


def pre_registered_cells(rows, cells):
    """Each vibrated cell and its matched cell without vibration, on the seeds fixed in advance (1-5) only."""
    pre = {}
    for c in cells.values():
        if c["vib_gamma"] > 0:
            for g in (c["vib_gamma"], 0.0):
                sub = _subset_cell(rows, c["design"], c["cstarK"], g, PRE_REGISTERED_SEEDS)
                if sub is not None:
                    pre[cell_key(c["design"], c["cstarK"], g)] = sub
    return pre


def perturbation_verdict(pre):
    """The perturbation's verdict from the seeds fixed in advance: the pre-registered rule on seeds 1-5 of each
    vibrated cell against seeds 1-5 of its matched cell without vibration (pre_registered_cells). Seeds 6-10
    do not enter it."""
    vib = sorted({(c["design"], c["vib_gamma"]) for c in pre.values() if c["vib_gamma"] > 0})
    if not vib:
        return {"hypothesis": "perturbation (vibration)", "verdict": "open", "supported_by": [], "support": [],
                "supported_cells": [], "band_cells": 0, "judged": False,
                "cells_short_of_seeds": ["no vibrated case yet"], "evidence": [], "seeds": list(PRE_REGISTERED_SEEDS)}
    v = verdict(pre, "perturbation (vibration)", [(d, g, d, 0.0) for d, g in vib])
    return v | {"seeds": list(PRE_REGISTERED_SEEDS)}


#: the designs whose alpha is fitted (results/bridge-model/README.md, "Alpha on the new designs"), each with
#: its family's dry controls; SD's alpha is the transition study's
ALPHA_DESIGNS = {"SW": "dry-S", "VD": "dry-V", "VW": "dry-V"}
ALPHA_P = observables.ALPHA_LEVEL     # the rank correlation's two-sided level
FLOWED = ("empty", "wall film")       # the outcomes whose fit is over the whole discharge


def alpha_cases(rows):
    """Cases the alpha study fits: every unvibrated record of ALPHA_DESIGNS and their dry controls."""
    families = set(ALPHA_DESIGNS) | set(ALPHA_DESIGNS.values())
    return sorted(r["case"] for r in rows if r["design"] in families and r["vib_gamma"] == 0.0)


def _paper_fit(fits, case):
    return ((fits.get(case) or {}).get("fits") or {}).get(observables.PAPER_OBSERVABLE, {}).get("whole", {})


def rmse_over_h_bed(fits, row):
    """rmse (m) of the paper-observable fit over the record's bed height h_bed (m); None without either."""
    f = _paper_fit(fits, row["case"])
    return f["rmse"] / row["h_bed_m"] if f.get("rmse") is not None and row.get("h_bed_m") else None


#: the DEM's own outcome of a record, in the order of fracosc's classes it should match
DEM_OUTCOMES = {"flowed": "mass flow", "irregular": "irregular flow", "arched": "blocked"}


def dem_outcome(row):
    """The DEM's outcome of a record under the classifier: arched, irregular, or flowed (anything else)."""
    return "arched" if row["outcome"] == "arched" else "irregular" if row["irregular"] else "flowed"


def _spearman(pairs):
    """(rho, p, n) of Spearman's rank correlation over (c*K, alpha) pairs; rho, p None when undefined."""
    xs, ys = [x for x, _ in pairs], [round(float(a), observables.RANK_DECIMALS) for _, a in pairs]
    if len(xs) < 3 or np.ptp(xs) == 0 or np.ptp(ys) == 0:
        return {"rho": None, "p": None, "n": len(xs)}
    res = scipy.stats.spearmanr(xs, ys)
    return {"rho": float(res[0]), "p": float(res[1]), "n": len(xs)}


def alpha_block(rows, fits, fracosc=None):
    """Per design of ALPHA_DESIGNS, on the paper's observable (mass, whole record): alpha against c* K per cell
    with the 95 % profile interval and the fit's rmse in % of h_bed; whether eq. (8) describes each record
    (rmse <= DESCRIBES_RMSE x h_bed); the rank correlation of alpha with c* K over the records that did not arch
    and their dry controls, over all of them and over the described ones. Alpha announces blockage only with
    a fall towards blockage (rho < 0 at p < ALPHA_P) over fits that describe their records; where eq. (8) does
    not describe a record, its alpha is no reading. fracosc's own verdict (the fit's `success`: a reading) is
    counted beside it."""
    out = {}
    for design, dry in ALPHA_DESIGNS.items():
        sel = [r for r in rows if r["design"] in (design, dry) and r["vib_gamma"] == 0.0 and r["case"] in fits]
        have = [r for r in sel if _paper_fit(fits, r["case"]).get("alpha") is not None]
        # a fit made partial to the stop rule's arch is not over the whole discharge of a classifier wall film
        partial = [r for r in have if r["outcome"] in FLOWED and _paper_fit(fits, r["case"]).get("partial")]
        flowed = [r for r in have if r["outcome"] in FLOWED and r not in partial]
        rm = {r["case"]: rmse_over_h_bed(fits, r) for r in have}
        described = [r for r in flowed if rm[r["case"]] is not None and rm[r["case"]] <= DESCRIBES_RMSE]
        missed = [r for r in flowed if r not in described]
        alpha = lambda r: _paper_fit(fits, r["case"])["alpha"]
        all_rank = _spearman([(r["cstarK"], alpha(r)) for r in flowed])
        rank = _spearman([(r["cstarK"], alpha(r)) for r in described])
        falls = None if rank["rho"] is None and len({r["cstarK"] for r in described}) < 2 else bool(
            rank["rho"] is not None and rank["rho"] < 0 and rank["p"] < ALPHA_P)
        cells = []
        for x in sorted({r["cstarK"] for r in sel}):
            rs = [r for r in sel if r["cstarK"] == x]
            fl = [r for r in rs if r in flowed]
            iv = [(_paper_fit(fits, r["case"]).get("intervals") or {}).get("alpha") or {} for r in fl]
            regimes = [fitting.classify(fracosc, alpha(r)) for r in fl] if fracosc is not None else []
            cells.append({"cstarK": x, "n": len(rs), "n_flowed": len(fl), "n_arched": sum(r["outcome"] == "arched" for r in rs),
                          "n_irregular": sum(bool(r["irregular"]) for r in fl),
                          "alpha": spread([alpha(r) for r in fl]),
                          "alpha_lo2": min([v["lo2"] for v in iv if v.get("lo2") is not None], default=None),
                          "alpha_hi2": max([v["hi2"] for v in iv if v.get("hi2") is not None], default=None),
                          "rmse_pct_h_bed": spread([100 * rm[r["case"]] for r in fl if rm[r["case"]] is not None]),
                          "n_described": sum(r in described for r in fl),
                          "n_reading": sum(bool(_paper_fit(fits, r["case"]).get("success")) for r in fl),
                          "n_at_bound": sum(bool(_paper_fit(fits, r["case"]).get("alpha_at_bound")) for r in fl),
                          "regimes": {g: regimes.count(g) for g in sorted(set(regimes))}})
        vs_dem = {}
        if fracosc is not None:
            for r in have:
                row = vs_dem.setdefault(dem_outcome(r), {})
                g = fitting.classify(fracosc, alpha(r))
                row[g] = row.get(g, 0) + 1
        out[design] = {"dry": dry, "n_fitted": len(have), "n_flowed": len(flowed), "n_described": len(described),
                       "partial_left_out": [r["case"] for r in partial],
                       "described_cstarK": sorted({r["cstarK"] for r in described}),
                       "not_described_cstarK": sorted({r["cstarK"] for r in missed}),
                       "not_described_rmse_pct": spread([100 * rm[r["case"]] for r in missed if rm[r["case"]] is not None]),
                       "not_described_alpha": spread([alpha(r) for r in missed]),
                       "described_rmse_pct": spread([100 * rm[r["case"]] for r in described]),
                       "described_alpha": spread([alpha(r) for r in described]),
                       "rank_alpha_cK": rank, "rank_alpha_cK_all_flowed": all_rank,
                       "falls_towards_blockage": falls, "announces_blockage": "yes" if falls else "no",
                       "n_reading": sum(bool(_paper_fit(fits, r["case"]).get("success")) for r in have),
                       "cells": cells, "vs_dem": vs_dem}
    return out


def alpha_sentence(block):
    """One clause per design: alpha where eq. (8) describes the records, where it does not, and the answer."""
    parts = []
    for d, b in block.items():
        r = b["rank_alpha_cK"]
        rho = "" if r["rho"] is None else f", rho {r['rho']:+.2f}, p {r['p']:.2g}"
        xs, miss = b["described_cstarK"], b["not_described_cstarK"]
        text = (f"{d}: eq. (8) describes {b['n_described']} of {b['n_flowed']} (rmse {_range(b['described_rmse_pct'])} % "
                f"of h_bed, c*K {xs[0]:g}-{xs[-1]:g}; alpha {_range(b['described_alpha'], '{:.2f}')}{rho})" if xs else
                f"{d}: eq. (8) describes none of its {b['n_flowed']} records")
        if miss:
            text += (f", misses {b['n_flowed'] - b['n_described']} by {_range(b['not_described_rmse_pct'])} % at c*K "
                     f"{', '.join(f'{x:g}' for x in miss)} (alpha {_range(b['not_described_alpha'], '{:.2f}')}: no reading)")
        parts.append(text + f"; announces blockage: {b['announces_blockage']}")
    return ("Over the records that did not arch: " + "; ".join(parts) + ".") if parts else ""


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
             "# placed from the records by `python -m analysis.bridge_model --plan` (band_plan): 5 seeds in every band",
             f"# cell and in its matched cell. {len(plan)} cases, about {cpu / 3600:.1f} CPU-h at each design's median cost.",
             "description          cstar  seed  law           walls  force_factor  t_max  stall_t"]
    for design, cstar, K, seed in plan:
        lines.append(f"{plan_case_name(design, cstar, K, seed):<20} {cstar:<6.2f} {seed:<5d} "
                     f"{repr(LAW_OF[design[0]]):<13} {repr(WALLS_OF[design[1]]):<6} {K:<13.1f} {PLAN_T_MAX:<6.1f} "
                     f"{PLAN_STALL_S:.1f}")
    return "\n".join(lines) + "\n", cpu


#: the stop-rule sample fixed before its runs: every VW c*K 7.5 and 10.5 seed and the late-arching SD band seeds,
#: rerun with a 5 s stall window; the stop-rule answer stays open until all of them are in
STOP_RULE_TABLE = Path(__file__).resolve().parents[2] / "yade_scripts" / "tables" / "bridge-model-10-stoprule-5s.table"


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
    """(slowest K = 1 record of any design that did not arch, as (T_d/dry, design, c*), or None; the paper's
    T/dry range (lo, hi) at c* < 1 (c* = 1 is its blockage) or None) of a physical_row dict."""
    k1 = [(e[d]["T_d_over_dry"]["max"], d, c) for c, e in phys.items() for d in DESIGNS
          if e.get(d) and e[d]["T_d_over_dry"]["n"]]
    paper_ = [e["paper_over_dry"] for c, e in phys.items() if e["paper_over_dry"] and float(c) < 1.0]
    return (max(k1) if k1 else None), ((min(paper_), max(paper_)) if paper_ else None)


def physical_row(rows):
    """The calibrated bridge (K = 1, no vibration) at the paper's c*, per design, beside the paper's
    emptying time T (Sect. 4) and its ratio to the dry T (0.88 s): {c*: {"paper_T_s", "paper_over_dry",
    design: {"n", "outcomes", "shapes", "T_d_s", "T_d_over_dry"} (spreads over the seeds)}}."""
    dry_T = paper.T_TOTAL_S[0.0]
    out = {}
    for c in PHYSICAL_CSTARS:
        T = paper.T_TOTAL_S.get(c)
        entry = {"paper_T_s": T, "paper_over_dry": None if T is None else T / dry_T}
        for d in DESIGNS:
            rs = [r for r in rows if r["design"] == d and r["K"] == 1.0 and r["vib_gamma"] == 0
                  and abs(r["cstar"] - c) < 1e-9]
            if rs:
                entry[d] = {"n": len(rs), "outcomes": _count(rs, "outcome", OUTCOME_ORDER),
                            "shapes": _count([r for r in rs if r["outcome"] != "arched"], "shape", SHAPE_ORDER),
                            "T_d_s": spread([r["T_d"] for r in rs]),
                            "T_d_over_dry": spread([r["T_d_over_dry"] for r in rs])}
        out[f"{c:g}"] = entry
    return out


def labels_old_new(cells, old_cells):
    """Per cell, the classifier's counts beside the old summary's (`old_cells`: its cells; None when it is
    not at hand): irregular seeds and outcomes, old and new."""
    old_cells = old_cells or {}
    out = []
    for key in sorted(set(cells) | set(old_cells), key=lambda k: (k.split("|")[0], float(k.split("|")[1]),
                                                                    float(k.split("|")[2]))):
        c, o = cells.get(key) or {}, old_cells.get(key) or {}
        design, x, g = key.split("|")
        out.append({"design": design, "cstarK": float(x), "vib_gamma": float(g), "n_new": c.get("n"),
                    "n_old": o.get("n"), "irregular_old": o.get("n_irregular_seeds"),
                    "irregular_new": c.get("n_irregular_seeds"), "paper_like_new": c.get("n_paper_like"),
                    "outcomes_old": o.get("outcomes") or {}, "outcomes_new": c.get("outcomes") or {},
                    "shapes_new": c.get("shapes") or {}})
    return out


def answers(cells, verdicts, factor_sentences, pre_cells, alpha, stop_rule):
    """The claims table of the study: one row per question with its answer (yes / no / open), why, and the
    evidence file and figure."""
    ev, fig = "results/bridge_model_summary.json", "figures/fig_bridge_model_map.png"
    out = []
    seen = {c["design"] for c in cells.values()}
    for d in DESIGNS:
        if d not in seen:
            continue
        for field, what in (("irregular", f"the irregular regime (classifier: irregular, >= {MIN_IRREGULAR} of "
                                          f">= {MIN_SEEDS} seeds in a cell)"),
                            ("paper_like", f"the paper's irregular regime (paper-like, >= {MIN_IRREGULAR} of "
                                           f"{MIN_SEEDS})")):
            ans, hits, could = design_answers(cells, d, field)
            count = "n_irregular_seeds" if field == "irregular" else "n_paper_like"
            mine = [c for c in cells.values() if c["design"] == d and not c["vib_gamma"]]
            top = max(mine, key=lambda c: (c[count], c["n"]))
            why = ("; ".join(f"{_where(c)}: {c[count]} of {c['n']}" for c in hits) if hits else
                   "cells short of seeds that still could: " + ", ".join(_where(c) for c in could) if could else
                   f"at most {top[count]} of {top['n']} seeds in any cell without vibration"
                   + (f" ({_where(top)})" if top[count] else ""))
            out.append({"id": f"{d}.{field}", "question": f"Does {d} show {what}?",
                        "short": f"{d}: {'irregular' if field == 'irregular' else 'paper-like irregular'} regime?",
                        "answer": ans, "because": why,
                        "evidence": ev, "figure": fig})
    for v, sent in zip(verdicts, factor_sentences):
        name = v["hypothesis"]
        why = ("; ".join(v["support"]) if v["support"] else "; ".join(v["cells_short_of_seeds"]) or v["verdict"])
        fid = FACTOR_IDS.get(name, name)
        out.append({"id": f"factor.{fid}",
                    "question": f"Does the factor '{name}' produce the irregular regime (pre-registered rule, "
                                "per seed the classifier's irregular)?",
                    "short": f"{name}: irregular regime?",
                    "answer": _answer(v["verdict"]), "because": why, "what_it_does": sent, "evidence": ev, "figure": fig})
        pairs = HYPOTHESES.get(name)
        if pairs is None:
            pre = pre_cells
            pairs = sorted({(c["design"], c["vib_gamma"], c["design"], 0.0) for c in pre.values() if c["vib_gamma"] > 0})
            ans, hits, short = paper_like_answer(pre, pairs)
        else:
            ans, hits, short = paper_like_answer(cells, pairs)
        out.append({"id": f"factor.{fid}.paper_like",
                    "question": f"Does the factor '{name}' produce the paper's irregular regime (paper-like in "
                                f">= {MIN_IRREGULAR} of {MIN_SEEDS} seeds where the matched cell has not)?",
                    "short": f"{name}: paper-like irregular regime?", "answer": ans, "because": ", ".join(hits) or ("unjudged: " + ", ".join(short) if short else
                                                                  "no paper-like cell"),
                    "evidence": ev, "figure": fig})
    for d, b in (alpha or {}).items():
        r = b["rank_alpha_cK"]
        out.append({"id": f"{d}.alpha", "question": f"Does alpha announce blockage in {d} (a fall towards "
                    f"blockage over fits with rmse <= {100 * DESCRIBES_RMSE:g} % of h_bed)?",
                    "short": f"{d}: alpha announces blockage?", "answer": b["announces_blockage"],
                    "because": (f"described fits: rho = {r['rho']:+.2f}, p = {r['p']:.2g}, n = {r['n']}"
                                if r["rho"] is not None else f"described fits: no rank correlation (n = {r['n']})")
                    + (f"; eq. (8) does not describe the records at c*K "
                       f"{', '.join(f'{x:g}' for x in b['not_described_cstarK'])}" if b["not_described_cstarK"] else ""),
                    "evidence": ev, "figure": "figures/fig_bridge_model_alpha.png"})
    decided = [p for p in stop_rule if p["label_changed"] is not None]
    changed = [p for p in decided if p["label_changed"]]
    capped = [p for p in stop_rule if p["twin"] and p["label_changed"] is None]
    out.append({"id": "stop_rule", "question": "Does a label (outcome, shape) depend on the stop rule (a longer stall "
                "window, or the outlet-crossing exit rule)?", "short": "Does a label depend on the stop rule?",
                "answer": "yes" if changed else "no" if decided else "open",
                "because": f"{len(changed)} of {len(decided)} reruns changed label" + (
                    ": " + ", ".join(p["case"].split("/", 1)[1] for p in changed) if changed else "")
                + (f"; {len(capped)} still flowing at a shorter cap than their twin's (undecided): "
                   + ", ".join(p["case"].split("/", 1)[1] for p in capped) if capped else ""),
                "evidence": "results/bridge-model/stoprule.csv", "figure": None})
    return out


def headline(rows_answers):
    """One sentence per question of the claims table, grouped: the regimes per design, each factor, alpha and
    the stop rule."""
    by = {a["id"]: a for a in rows_answers}
    sents = []
    for field, what in (("irregular", "The irregular regime (classifier)"), ("paper_like", "The paper's irregular regime")):
        xs = [(d, by[f"{d}.{field}"]) for d in DESIGNS if f"{d}.{field}" in by]
        if xs:
            sents.append(f"{what}: " + ", ".join(f"{d} {a['answer']}" + (f" ({a['because']})" if a["answer"] == "yes" else "")
                                                  for d, a in xs) + ".")
    for a in rows_answers:
        if a["id"].startswith("factor.") and not a["id"].endswith("paper_like"):
            name = a["question"].split("'")[1]
            pl = by.get(f"{a['id']}.paper_like")
            sents.append(f"{name[0].upper()}{name[1:]}: the irregular regime {a['answer']}"
                         + (f", the paper's {pl['answer']}" if pl else "") + ".")
    al = [(a["id"].split(".")[0], a["answer"]) for a in rows_answers if a["id"].endswith(".alpha")]
    if al:
        sents.append("Alpha announces blockage: " + ", ".join(f"{d} {x}" for d, x in al)
                     + f" (eq. (8) must describe the records, rmse <= {100 * DESCRIBES_RMSE:g} % of h_bed).")
    if "stop_rule" in by:
        sents.append(f"A label depends on the stop rule: {by['stop_rule']['answer']} ({by['stop_rule']['because']}).")
    return " ".join(sents)


def analyse(bridge_dir, transition_dir, fracosc=None, cache=None, progress=None, old_cells=None):
    """The summary dict of the study. fracosc: fit alpha (alpha_block); cache: the 'fits' of an earlier
    summary, reused per record when its input key matches; old_cells: the cells of the summary this one
    replaces (labels_old_new)."""
    bm, refused = read_folder(bridge_dir)
    sd, ref2 = read_folder(transition_dir)
    refused.update({f"transition/{k}": v for k, v in ref2.items()})
    refs = {"S": dry_reference([r for r in sd if r.cstar == 0 and not rerun_kind_of(r)]),
            "V": dry_reference([r for r in bm if r.cstar == 0 and design_of(r.meta)[0] == "dry-V"])}
    dry = {k: v[1] for k, v in refs.items()}
    rows = []
    for folder, recs in (("transition", sd), ("bridge-model", bm)):
        for r in recs:
            d = design_of(r.meta)[0]
            letter = d[-1] if d.startswith("dry") else d[0]
            if letter in refs and refs[letter][0].n:
                rows.append(record_row(r, folder, refs[letter][0], refs[letter][1]))
    early = ended_early(rows)
    rows, stop_rule = stop_rule_pairs(rows)
    in_cells = {r["case"] for r in rows}
    for x in early:                                   # replaced by a crossing-rule rerun, or a rerun itself
        x["in_cells"] = x["case"] in in_cells
    cells = cell_table(rows)
    verdicts = [verdict(cells, name, pairs) for name, pairs in HYPOTHESES.items()]
    sentences = [factor_sentence(cells, name, pairs) for name, pairs in HYPOTHESES.items()]
    pre_cells = pre_registered_cells(rows, cells)
    verdicts.append(perturbation_verdict(pre_cells))
    vib = vibration_comparison(rows, cells)
    sentences.append("Vibration (seeds 1-5 fixed in advance): " + "; ".join(
        f"{x['design']} c*K {x['cstarK']:g} Gamma {x['vib_gamma']:g}: {x['irregular_with']} of {x['n_with']} irregular "
        f"against {x['irregular_without']} of {x['n_without']} without" for x in vib if x["seeds"] == "seeds 1-5") + ".")
    cost = {}
    for d in DESIGNS + ("dry-S", "dry-V"):
        rs = [r for r in rows if r["design"] == d and r["case"].startswith("bridge-model/")]
        if rs:
            cost[d] = {"n": len(rs), "cpu_s": spread([r["cpu_s"] for r in rs]),
                       "discharge_cpu_per_sim_s": spread([r["discharge_cpu_s"] / r["sim_end_s"]
                                                          for r in rs if r["discharge_cpu_s"] and r["sim_end_s"]])}
    fits, alpha = {}, None
    if fracosc is not None:
        by_case = {f"{folder}/{r.case}": r for folder, recs in (("transition", sd), ("bridge-model", bm)) for r in recs}
        for case in alpha_cases(rows):
            fits[case] = observables.cached_fits(fracosc, by_case[case], (cache or {}).get(case), progress, case)
        alpha = alpha_block(rows, fits, fracosc)
    claims = answers(cells, verdicts, sentences, pre_cells, alpha, stop_rule)
    planned = set(records.sweep_cases(STOP_RULE_TABLE))
    missing = sorted(planned - {r.case for r in bm})
    for a in claims:
        if a["id"] == "stop_rule" and missing:      # the sample fixed in advance is not complete: no verdict yet
            a["answer"] = "open"
            a["because"] += (f"; {len(missing)} of the {len(planned)} reruns planned with a 5 s window "
                             f"({STOP_RULE_TABLE.name}) still to run")
    head = headline(claims)
    by = {a["id"]: a for a in claims}
    factors = {v["hypothesis"]: {"answer": by[f"factor.{FACTOR_IDS[v['hypothesis']]}"]["answer"], "verdict": v["verdict"],
                                 "sentence": sent} for v, sent in zip(verdicts, sentences)}
    return {"generated_by": "python -m analysis.bridge_model", "sentence": head, "headline": head,
            "answers": claims, "factor_sentences": sentences, "factors": factors,
            "perturbation": perturbation_claim(verdicts[-1], vib),
            "stop_rule_labels": {"answer": by["stop_rule"]["answer"], "sentence": stop_rule_sentence(stop_rule)},
            "alpha_claim": None if not alpha else {
                "answer": "yes" if any(b["announces_blockage"] == "yes" for b in alpha.values()) else "no",
                "sentence": alpha_sentence(alpha), "rmse_max": DESCRIBES_RMSE},
            "dry_classifier": {f"dry-{k}": {"T_d": v[0].T_d, "t90": v[0].t90, "n": v[0].n, "T_d_range": list(v[0].T_d_range),
                                            "cases": list(v[0].cases)} for k, v in refs.items()},
            "fits": fits, "alpha": alpha,
            "alpha_sentence": alpha_sentence(alpha) if alpha else None,
            "criteria": {
                "classifier": "analysis/core/classify.py", "min_seeds": MIN_SEEDS, "min_irregular_seeds": MIN_IRREGULAR,
                "fast_arch_s": FAST_ARCH_S, "fast_empty": FAST_EMPTY, "pre_registered_seeds": list(PRE_REGISTERED_SEEDS),
                "extension": EXTENSION_NOTE, "describes_rmse_over_h_bed": DESCRIBES_RMSE,
                "difference_interval": "two Clopper-Pearson intervals at level sqrt(0.95), combined as "
                                       "[lo1 - hi0, hi1 - lo0] (exact, conservative, 95 %)"},
            "dry_reference": dry, "records": rows, "cells": cells, "bands": {d: band(cells, d) for d in DESIGNS},
            "verdicts": verdicts, "vibration_comparison": vib, "physical_row": physical_row(rows), "cost": cost,
            "stop_rule": stop_rule, "ended_early": early,
            "labels_old_new": labels_old_new(cells, old_cells) if old_cells else [],
            "labels": {d: {"outcomes": _count([r for r in rows if r["design"] == d], "outcome", OUTCOME_ORDER),
                           "shapes": _count([r for r in rows if r["design"] == d and r["outcome"] != "arched"], "shape",
                                            SHAPE_ORDER),
                           "irregular": sum(bool(r["irregular"]) for r in rows if r["design"] == d),
                           "paper_like": sum(bool(r["paper_like"]) for r in rows if r["design"] == d)}
                       for d in DESIGNS if any(r["design"] == d for r in rows)},
            "refused": refused}


def _pp(x):
    return "-" if x is None else f"{100 * x:+.0f}"


def perturbation_claim(v, comparison):
    """The perturbation's answer (the pre-registered seeds 1-5) and its sentence, the extension labelled."""
    pre = [x for x in comparison if not x["exploratory"]]
    ext = [x for x in comparison if x["exploratory"]]
    one = lambda x: (f"{x['design']} c*K {x['cstarK']:g} Gamma {x['vib_gamma']:g}: {x['irregular_with']} of {x['n_with']} "
                     f"irregular against {x['irregular_without']} of {x['n_without']} without (difference "
                     f"{_pp(x['difference'])} % [{_pp(x['difference_lo'])}, {_pp(x['difference_hi'])}])")
    sentence = (f"On the seeds fixed in advance (1-5): " + "; ".join(one(x) for x in pre) + f", so the pre-registered "
                f"rule says {v['verdict']}" + (f"; exploratory ({EXTENSION_NOTE}): " + "; ".join(one(x) for x in ext)
                                              if ext else "") + ".")
    return {"answer": _answer(v["verdict"]), "verdict": v["verdict"], "sentence": sentence}


def stop_rule_sentence(pairs):
    """What the stop-rule reruns say about the labels."""
    decided = [p for p in pairs if p["label_changed"] is not None]
    changed = [p for p in decided if p["label_changed"]]
    capped = [p for p in pairs if p["twin"] and p["label_changed"] is None]
    name = lambda p: p["case"].split("/", 1)[1]
    return (f"Of {len(decided)} stop-rule reruns (a 3 or 5 s stall window, or the outlet-crossing exit rule) beside "
            f"their 1 s twins, {len(changed)} changed the classifier's label (outcome, shape)"
            + (": " + "; ".join(f"{name(p)} ({p['twin_outcome']}, {p['twin_shape'] or '-'} -> {p['outcome']}, "
                                f"{p['shape'] or '-'})" for p in changed) if changed else "")
            + (f"; {len(capped)} still flowing at a shorter t_max than its twin's is undecided ("
               + ", ".join(name(p) for p in capped) + ")" if capped else "") + ".")


def rerun_kind_of(rec):
    """'stall window' for a Record made with another stall window than STUDY_STALL_S, else None."""
    return "stall window" if (rec.stall_t or STUDY_STALL_S) != STUDY_STALL_S else None
