"""The bridge-model records (load): a record's design, K and stop-rule rerun kind from its meta.json, the
per-record row under the classifier beside its dry control, and the stop-rule reruns beside their 1 s twins.
"""
from pathlib import Path

import numpy as np

from ..core import classify, records
from ..core.records import arrest_time
from ..core.stats import spread


DESIGNS = ("SD", "SW", "VD", "VW")
LAW_LETTER = {"scholtes": "S", "viscel-cap": "V"}
STUDY_STALL_S = 1.0          # the study's stop-rule window (s); records with another are stop-rule reruns
FAST_ARCH_S = 0.5            # refuted: every seed in the band arches within this (s) of the opening ...
FAST_EMPTY = 2.0             # ... or empties within FAST_EMPTY x the dry T_d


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


#: a longer-window record's label under the study's window on its own trajectory (record_row)
REPLAY_FIELDS = ("replay_stop_s", "replay_spheres_after", "replay_outcome", "replay_shape", "replay_T_d_s")


def stop_rule_pairs(rows):
    """(the study's rows, the stop-rule reruns beside their twins). A rerun is a record with another stall window
    than STUDY_STALL_S, or one made under the outlet-crossing exit rule (silo.LeavingClock) whose twin was made
    under the older erasure rule (a sphere left only once erased 6 cm under the outlet). A stall-window rerun's
    twin is the 1 s record of the same design, c*, K, Gamma and seed under the same exit rule (else the study's
    record of that key); a crossing-rule rerun's, the erasure record. The older rule could stop a flow while
    spheres still left the silo, so a crossing-rule rerun with the study's window replaces its twin in the
    study's rows (one capped at a shorter t_max only if it ended before the cap). Each pair carries both labels
    (outcome, shape), T_d, t90 and sim_end (s), and whether the label changed; a longer-window rerun also the
    label the study's window gives on its own trajectory and whether that differs (same_trajectory_changed)."""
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
                      "sim_end_s": r["sim_end_s"], "n_left": r.get("n_left"), "discharge_cpu_s": r.get("discharge_cpu_s"),
                      "twin_discharge_cpu_s": t.get("discharge_cpu_s"),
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
                      or r.get("h_bed_m") != t.get("h_bed_m") else r["n_left"] < t["n_left"],
                      # the study's window on this rerun's own trajectory (classify.replay_shorter_window)
                      **({k: r[k] for k in REPLAY_FIELDS} | {"same_trajectory_changed": None
                          if r["stop_outcome"] == records.CENSORED          # still flowing at its cap: undecided
                          else (r["replay_outcome"], r["replay_shape"]) != label} if "replay_stop_s" in r else {})})
    return study + taking, pairs


def first_divergence(a, b):
    """The first record time (s) at which two records' n_in_silo differ over their common samples; None when
    they agree throughout (the rerun replays its twin up to the shorter one's end)."""
    k = min(len(a.n), len(b.n))
    same_t = np.allclose(a.t[:k], b.t[:k])
    differ = np.flatnonzero(np.asarray(a.n[:k]) != np.asarray(b.n[:k])) if same_t else [0]
    return float(a.t[differ[0]]) if len(differ) else None


def add_divergence(pairs, by_case):
    """Each pair's `diverge_s` (first_divergence of the rerun and its twin; by_case: {"folder/case": Record})."""
    for p in pairs:
        a, b = by_case.get(p["case"]), by_case.get(p["twin"])
        p["diverge_s"] = first_divergence(a, b) if a is not None and b is not None else None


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
    if (row["stall_t_s"] or STUDY_STALL_S) > STUDY_STALL_S:       # a longer window: the study's on the same trajectory
        replay = classify.replay_shorter_window(rec, ref, STUDY_STALL_S)
        cut = replay["label"]
        row |= {"replay_stop_s": replay["stop_s"], "replay_spheres_after": replay["spheres_after"],
                "replay_outcome": cut.outcome if cut else row["outcome"],
                "replay_shape": cut.shape if cut else row["shape"], "replay_T_d_s": cut.T_d if cut else row["T_d"]}
    return row


def fast_outcome(row):
    """The refuting rule's per-seed part: arched within FAST_ARCH_S of the opening, or empty within FAST_EMPTY
    x the dry T_d."""
    return bool((row["outcome"] == "arched" and row["arrest_s"] is not None and row["arrest_s"] <= FAST_ARCH_S) or (
        row["outcome"] == "empty" and row["T_d_over_dry"] is not None and row["T_d_over_dry"] <= FAST_EMPTY))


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
