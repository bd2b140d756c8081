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
from ..alpha import observables
from ..core import records
from ..core.stats import spread
from .alpha_trend import DESCRIBES_RMSE, alpha_block, alpha_cases, alpha_sentence
from .cells import (FACTOR_IDS, HYPOTHESES, MIN_IRREGULAR, MIN_SEEDS, OUTCOME_ORDER, SHAPE_ORDER, _answer, _count,
                    _where, band, cell_table, design_answers, factor_sentence, labels_old_new, paper_like_answer,
                    physical_row, verdict)
from .load import (DESIGNS, add_divergence, FAST_ARCH_S, FAST_EMPTY, design_of, dry_reference, ended_early, read_folder, record_row,
                   rerun_kind_of, stop_rule_pairs, stop_rule_sentence)
from .perturbation import (EXTENSION_NOTE, PRE_REGISTERED_SEEDS, perturbation_claim, perturbation_verdict,
                           pre_registered_cells, vibration_comparison)
from .plan import DEFAULT_WINDOW_RULE, STOP_RULE_TABLE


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
    own = [p for p in stop_rule if p.get("same_trajectory_changed") is not None]
    own_changed = [p for p in own if p["same_trajectory_changed"]]
    out.append({"id": "stop_rule", "question": "Does a label (outcome, shape) depend on the stop rule (a longer stall "
                "window, or the outlet-crossing exit rule)?", "short": "Does a label depend on the stop rule?",
                "answer": "yes" if changed else "no" if decided else "open",
                "because": f"{len(changed)} of {len(decided)} reruns changed label" + (
                    ": " + ", ".join(p["case"].split("/", 1)[1] for p in changed) if changed else "")
                + (f"; {len(capped)} still flowing at a shorter cap than their twin's (undecided): "
                   + ", ".join(p["case"].split("/", 1)[1] for p in capped) if capped else "")
                + (f"; on their own trajectories (read after the twins were seen) the 1 s window changes {len(own_changed)} of {len(own)} longer-window "
                   "reruns' labels" + (": " + ", ".join(p["case"].split("/", 1)[1] for p in own_changed)
                                       if own_changed else "") if own else ""),
                "evidence": "results/bridge-model/stoprule.csv", "figure": None})
    out.append(default_window(stop_rule))
    return out


def window_cost(stop_rule):
    """Spread of the discharge CPU of each longer-window rerun over its 1 s twin's (same design, c*, K, seed)."""
    return spread([p["discharge_cpu_s"] / p["twin_discharge_cpu_s"] for p in stop_rule
                   if "same_trajectory_changed" in p and p.get("discharge_cpu_s") and p.get("twin_discharge_cpu_s")])


def default_window(stop_rule):
    """The claims row of the default stall window under DEFAULT_WINDOW_RULE, with the longer window's CPU cost."""
    own = [p for p in stop_rule if p.get("same_trajectory_changed") is not None]
    changed = [p for p in own if p["same_trajectory_changed"]]
    cost = window_cost(stop_rule)
    return {"id": "stop_rule.default", "question": "Does the 1 s stall window stay the campaigns' default (it changes no "
            "label of a longer-window rerun read on its own trajectory)?", "short": "1 s stall window stays the default?",
            "answer": ("no" if changed else "yes") if own else "open",
            "because": f"{len(changed)} of {len(own)} decided labels change on their own trajectories"
            + (f"; a 5 s window costs {cost['median']:.2f}x its twin's discharge CPU (median, range "
               f"{cost['min']:.2f}-{cost['max']:.2f}, {cost['n']} reruns)" if cost["n"] else "") + f"; {DEFAULT_WINDOW_RULE}",
            "evidence": "results/bridge-model/stoprule.csv", "figure": None}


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
    if "stop_rule.default" in by:
        d = by["stop_rule.default"]
        sents.append(f"The 1 s stall window stays the default: {d['answer']} ({d['because']}).")
    return " ".join(sents)


def design_rows(bridge_dir, transition_dir):
    """(bridge-model records, transition records, {law letter: (DryReference, dry rate)}, record rows under
    the classifier, refused folders) of the two record folders: every record measured against its family's
    dry control (S: Hertz at c* = 0 in transition, V: viscel-cap at c* = 0 in bridge-model)."""
    bm, refused = read_folder(bridge_dir)
    sd, ref2 = read_folder(transition_dir)
    refused.update({f"transition/{k}": v for k, v in ref2.items()})
    refs = {"S": dry_reference([r for r in sd if r.cstar == 0 and not rerun_kind_of(r)]),
            "V": dry_reference([r for r in bm if r.cstar == 0 and design_of(r.meta)[0] == "dry-V"])}
    rows = []
    for folder, recs in (("transition", sd), ("bridge-model", bm)):
        for r in recs:
            d = design_of(r.meta)[0]
            letter = d[-1] if d.startswith("dry") else d[0]
            if letter in refs and refs[letter][0].n:
                rows.append(record_row(r, folder, refs[letter][0], refs[letter][1]))
    return bm, sd, refs, rows, refused


def design_cost(rows):
    """{design: n, CPU s and discharge CPU s per simulated s (spreads)} of the bridge-model records."""
    cost = {}
    for d in DESIGNS + ("dry-S", "dry-V"):
        rs = [r for r in rows if r["design"] == d and r["case"].startswith("bridge-model/")]
        if rs:
            cost[d] = {"n": len(rs), "cpu_s": spread([r["cpu_s"] for r in rs]),
                       "discharge_cpu_per_sim_s": spread([r["discharge_cpu_s"] / r["sim_end_s"]
                                                          for r in rs if r["discharge_cpu_s"] and r["sim_end_s"]])}
    return cost


def design_labels(rows):
    """{design: counts of outcomes, of shapes (records that did not arch), irregular and paper-like records}."""
    return {d: {"outcomes": _count([r for r in rows if r["design"] == d], "outcome", OUTCOME_ORDER),
                "shapes": _count([r for r in rows if r["design"] == d and r["outcome"] != "arched"], "shape",
                                 SHAPE_ORDER),
                "irregular": sum(bool(r["irregular"]) for r in rows if r["design"] == d),
                "paper_like": sum(bool(r["paper_like"]) for r in rows if r["design"] == d)}
            for d in DESIGNS if any(r["design"] == d for r in rows)}


def hold_open_stop_rule(claims, bm):
    """The stop-rule answer stays open while reruns of the sample fixed in advance (STOP_RULE_TABLE) are missing."""
    planned = set(records.sweep_cases(STOP_RULE_TABLE))
    missing = sorted(planned - {r.case for r in bm})
    for a in claims:
        if a["id"] in ("stop_rule", "stop_rule.default") and missing:
            a["answer"] = "open"
            a["because"] += (f"; {len(missing)} of the {len(planned)} reruns planned with a 5 s window "
                             f"({STOP_RULE_TABLE.name}) still to run")


CRITERIA = {
    "classifier": "analysis/core/classify.py", "min_seeds": MIN_SEEDS, "min_irregular_seeds": MIN_IRREGULAR,
    "fast_arch_s": FAST_ARCH_S, "fast_empty": FAST_EMPTY, "pre_registered_seeds": list(PRE_REGISTERED_SEEDS),
    "extension": EXTENSION_NOTE, "describes_rmse_over_h_bed": DESCRIBES_RMSE,
    "difference_interval": "two Clopper-Pearson intervals at level sqrt(0.95), combined as "
                           "[lo1 - hi0, hi1 - lo0] (exact, conservative, 95 %)"}


def analyse(bridge_dir, transition_dir, fracosc=None, cache=None, progress=None, old_cells=None):
    """The summary dict of the study. fracosc: fit alpha (alpha_block); cache: the 'fits' of an earlier
    summary, reused per record when its input key matches; old_cells: the cells of the summary this one
    replaces (labels_old_new)."""
    bm, sd, refs, rows, refused = design_rows(bridge_dir, transition_dir)
    early = ended_early(rows)
    rows, stop_rule = stop_rule_pairs(rows)
    add_divergence(stop_rule, {f"{folder}/{r.case}": r for folder, recs in (("transition", sd), ("bridge-model", bm))
                               for r in recs})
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
    fits, alpha = {}, None
    if fracosc is not None:
        by_case = {f"{folder}/{r.case}": r for folder, recs in (("transition", sd), ("bridge-model", bm)) for r in recs}
        for case in alpha_cases(rows):
            fits[case] = observables.cached_fits(fracosc, by_case[case], (cache or {}).get(case), progress, case)
        alpha = alpha_block(rows, fits, fracosc)
    claims = answers(cells, verdicts, sentences, pre_cells, alpha, stop_rule)
    hold_open_stop_rule(claims, bm)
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
            "criteria": CRITERIA,
            "dry_reference": {k: v[1] for k, v in refs.items()}, "records": rows, "cells": cells,
            "bands": {d: band(cells, d) for d in DESIGNS},
            "verdicts": verdicts, "vibration_comparison": vib, "physical_row": physical_row(rows), "cost": design_cost(rows),
            "stop_rule": stop_rule, "ended_early": early,
            "labels_old_new": labels_old_new(cells, old_cells) if old_cells else [],
            "labels": design_labels(rows), "refused": refused}
