"""The transition over many seeds (does an irregular regime exist between free flow and arching?):
outcomes, P(arch), T_d, intermittency, alpha(c*), the arch forecast, the dry-T_d sensitivity and the
stop-rule check, computed into the summary (results/transition_summary.json); the loading is in
load.py, the report sections and figures that read the summary in render.py, the command line in
__main__.py. Every statistic of the summary, beside the definitions below, which the summary carries.

Inputs (the records contract of `records.py`, one folder per case):

* `<transition>/<case>/`: the K x c* x seed campaign of `yade_scripts/tables/transition*.table`.
  The coordinates come from meta.json, never from the case name: c* = meta `cstar`, seed =
  meta `seed`, K = meta inputs.capillary.force_factor (the bridge force factor; K = 1 is the
  calibration itself, K != 1 records carry the calibration name '<name>+override'); a dry
  record (c* = 0, no capillary block) has no K (`K = None`: no bridge, K is irrelevant) and is
  the dry reference of every K. The stop rule's stall window is inputs.record.stall_t_s; the
  records with the most common window are the study, the others (`-stall3` reruns) only enter
  the stop-rule check beside their twin (same K, c*, seed).
* `<dry-sensitivity>/<variant>-s<seed>/`: dry c* = 0 records with contact parameters
  changed (meta inputs.overrides names them), compared with the dry study records of the
  same seeds.

Definitions (units: s, m, kg):

* outcome: meta `outcome` (records.OUTCOMES). emptied = 'empty' or 'empty-with-residue' (a
  T_d is known); 'arched' = the flow stopped with the bed over the outlet; censored = 't_max
  reached while flowing' (T_d > sim_end_s: counted, never dropped).
* P(arch) = arched / seeds, with the exact Clopper-Pearson 95 % interval (scipy's
  binomtest(k, n).proportion_ci(method='exact')). A censored record counts as not arched
  (within its t_max).
* T_d: median, min-max and interquartile range (numpy's linear percentiles) over the emptied
  seeds; censored ones are given apart as T_d > sim_end_s. T_d / T_d,dry: against the dry
  record (c* = 0) of the same seed, or when that seed has none, the median dry T_d (said so).
  T_99: the first sample with at most 1 % of the spheres left (the bulk emptying time).
* Stalls: records.stalls of the bulk discharge (the samples until at most 1 % of the spheres are
  left, or to the end): intervals >= records.STALL_MIN_S = 0.05 s in which no sphere left, followed by
  a restart; stalled time (s) and its fraction of the flowing time, reported as measures.
* Labels: every outcome and shape label (slowed body, tail, intermittent, S-shaped, irregular) is
  analysis.core.classify's, against the median of the dry study records (c* = 0, no override).
* alpha(c*): eq. (8) fitted (fracosc.fit, profile=False, linearised standard errors) only
  where the record is a flowing discharge: an emptied record on t* = t/T with h*(1) = h_bed
  (T as in Record.T); an arched record up to its arrest (the last sphere exit, t_a) as a
  partial record on t/t_a with h*(T) = h_bed and T >= t_a fitted; a censored record likewise
  on t/sim_end_s. The arrest itself is the outcome 'arched', not an alpha. lambda (Sect. 4
  convention) is kept only where identified (figures.lam_identified).
* Forecast: at the moment a fraction f = 10 / 25 / 50 % of the initial mass has been discharged
  (basis 'mass', what an operator can know) or at f of the record's flowing time (basis 'time':
  T for an emptied record, t_a for an arched one, sim_end_s for a censored one: retrospective),
  a feature of the record so far predicts arch / no arch: 'rate' = discharged fraction of the
  initial mass per second (arch when below a threshold) or 'alpha' of eq. (8) fitted to the
  discharged mass m0 - m(t) so far (seconds, partial record: the emptying time T >= the window
  fitted, the final discharged mass fixed at m0, which an operator knows; fracosc's plain grid
  N = FORECAST_N, a feature, not an estimate; arch when below a threshold; on the 'mass' basis only),
  'beta' = beta* of that same fit (arch when above: beta* tracks T_d), or 'delay' = the start-up
  delay, the time until the first 10 % of the initial mass has left (records.startup_and_steady;
  arch when above; None before 10 % has left). The threshold is learnt on the training seeds
  (maximum of hit rate minus false-alarm rate, the middle of the best interval) and scored on
  the held-out seed
  (leave-one-seed-out over every K and c*). An arched record that arches before the forecast
  point gets no forecast (counted apart: no warning came in time).
"""
import math
import time

import numpy as np

from ..alpha import fitting, observables
from ..alpha.observable import PAPER_OBSERVABLE, loss
from ..core import classify, paper, records
from ..core.output import clean, write_json
from ..core.records import ARCHED, EMPTIED, OUTCOME_ORDER, arrest_time  # noqa: F401
from ..core.stats import LEVEL, clopper_pearson, rate_dict, spread  # noqa: F401
from .load import (DRY_TABLES, REPO, TABLES_DIR, TRANSITION_TABLES, Case, Study,  # noqa: F401
                   _cell_key, _parse_cell_key, coordinates, load, planned_cases, planned_cells)

SUMMARY_NAME = "transition_summary.json"
SLOW_FACTOR = classify.SLOWED_T90     # a slowed body: t90 at least this many times the dry t90
BULK_FRACTION = records.EMPTY_FRACTION   # T_99 and the bulk discharge: <= 1 % of the spheres left
FORECAST_FRACTIONS = (0.1, 0.25, 0.5)
FORECAST_BASES = ("mass", "time")
FORECAST_FEATURES = ("rate", "alpha", "beta", "delay")
#: which side of the learnt threshold forecasts an arch: a slow start, a low alpha, a high beta*
#: (a slower discharge: beta* tracks T_d) or a long start-up delay
FORECAST_ARCH_WHEN = {"rate": "below", "alpha": "below", "beta": "above", "delay": "above"}
#: the features read off the partial eq. (8) fit (fitted on FORECAST_ALPHA_BASES only)
FORECAST_FIT_FEATURES = ("alpha", "beta")
#: the bases on which the alpha feature is fitted (the 'time' basis is retrospective: rate only, to keep
#: the CPU time of ~130 records within minutes)
FORECAST_ALPHA_BASES = ("mass",)
#: model grid of the forecast's alpha fits: fracosc's plain scheme on N intervals (no Richardson
#: refinement; biased low in alpha, alike for training and held-out records, so fit for a feature)
FORECAST_N = 256
#: the band of the dry T_d the paper's numbers allow: the experiment 0.88 +- 0.04 s (Sect. 2)
#: the paper's "coefficient of kinetic friction mu_dy = 0.05" (Sect. 2), tried as the sliding friction
PAPER_MU_DY = 0.05
T_D_BAND_S = (paper.T_D_EXP_S - paper.T_D_EXP_ERR_S, paper.T_D_EXP_S + paper.T_D_EXP_ERR_S)


# ----------------------------------------------------------------------------- small helpers
def k_text(K):
    """'K = 3' or 'dry' (no bridges, K irrelevant)."""
    return "dry" if K is None else f"K = {K:g}"


def _n(k, noun):
    """'1 record', '3 records'."""
    return f"{k} {noun}{'' if k == 1 else 's'}"


# ----------------------------------------------------------------------------- per record
def bulk_time(record):
    """T_99 (s): the first sample with at most 1 % of the initial spheres left; None when never."""
    idx = np.flatnonzero(record.n <= BULK_FRACTION * record.n[0])
    return float(record.t[idx[0]]) if idx.size else None


def flow_end(record):
    """End of the flowing discharge (s): T (Record.T) for an emptied record, the arrest for an
    arched one, sim_end_s (the last sample) for a censored one."""
    if record.emptied:
        return float(record.T)
    if record.blocked:
        return arrest_time(record)
    return float(record.t[-1])


def bulk_stalls(record):
    """records.stalls of the bulk discharge: the samples up to T_99 (or the whole record)."""
    t99 = bulk_time(record)
    keep = record.t <= (t99 if t99 is not None else record.t[-1]) + 1e-9
    out = records.stalls(record.t[keep], record.n[keep])
    out["total_s"] = round(float(sum(out["durations_s"])), 4)
    return out


def flow_window(record):
    """(t, h*, scale, how) of the flowing discharge that the alpha fit uses: samples, height
    loss h_bed - h (m), the time scale (s) of the fit's t/scale, and a phrase."""
    hstar = loss(record, PAPER_OBSERVABLE)
    if record.emptied:
        keep = record.window
        return record.t[keep], hstar[keep], float(record.T), "emptied: t/T, h*(1) = h_bed"
    end = flow_end(record)
    keep = record.t <= end + 1e-9
    how = ("arched: up to the arrest t_a, partial on t/t_a" if record.blocked else
           "censored: partial on t/sim_end")
    return record.t[keep], hstar[keep], end, how


#: the functions of this module that compute a record's fits (the rest reads or renders them)
FIT_FUNCTIONS = ("arrest_time", "bulk_time", "flow_end", "bulk_stalls", "flow_window", "_fit",
                 "flow_fit", "forecast_window", "forecast_features", "record_fits")


def input_key(record, fracosc):
    """sha256 of what a record's fits depend on: analysis.alpha.fitting.input_key with the code of
    FIT_FUNCTIONS of this module (a figure or report edit leaves it)."""
    return fitting.input_key(record, fracosc, sources=fitting.FIT_SOURCES + (("analysis/transition/compute.py",
                                                                             FIT_FUNCTIONS),))


#: the fit fields a transition row keeps
FIT_KEEP = ("alpha", "alpha_se", "beta", "beta_se", "lam", "lam_se", "T", "T_se", "h_end", "rmse",
            "success", "message", "n_points", "convention")


def _fit(fracosc, t, y, **kw):
    """A compact JSON-safe dict of fracosc.fit(t, y, profile=False, **kw); refusals reported."""
    f = fitting.fit_or_error(fracosc, t, y, profile=False, **kw)
    if "alpha" not in f:                               # refused
        return f
    out = {name: f.get(name) for name in FIT_KEEP}
    out["at_bound"] = list(f.get("at_bound") or ())
    out["arrested"] = bool(f.get("arrested", False))
    out["lam_identified"], out["lam_why"] = fitting.lam_identified(out)
    return out


def flow_fit(fracosc, record):
    """The alpha fit of the flowing discharge (module doc); a dict with the window."""
    t, hstar, scale, how = flow_window(record)
    row = {"window_end_s": float(t[-1]) if len(t) else None, "scale_s": scale, "how": how}
    if len(t) < fitting.MIN_POINTS:
        row.update(success=False, message=f"only {len(t)} samples of flowing discharge (< {fitting.MIN_POINTS})",
                   n_points=int(len(t)))
        return row
    if record.emptied:
        row.update(_fit(fracosc, t / scale, hstar, T=1.0, h_end=record.h_bed))
    else:
        row.update(_fit(fracosc, t / scale, hstar, T=None, h_end=record.h_bed, partial=True))
    return row


def forecast_window(record, basis, fraction):
    """Boolean mask of the first `fraction` of the record by `basis`, or (None, why)."""
    if basis == "mass":
        m0 = record.mass[0]
        gone = m0 - record.mass
        reach = np.flatnonzero(gone >= fraction * m0 * (1 - 1e-9))
        if m0 <= 0 or not reach.size:
            return None, (f"arched before {fraction:.0%} of the mass left" if record.blocked else
                          f"never {fraction:.0%} of the mass discharged")
        mask = np.zeros(len(record.t), bool)
        mask[:reach[0] + 1] = True
        return mask, ""
    if basis == "time":
        return record.t <= fraction * flow_end(record) + 1e-9, ""
    raise ValueError(f"basis={basis!r}: allowed {FORECAST_BASES}")


def forecast_features(fracosc, record):
    """{basis: {fraction: {'rate', 'alpha', 't_s', 'why'}}}: the features a forecast reads."""
    out = {}
    m0 = record.mass[0]
    for basis in FORECAST_BASES:
        out[basis] = {}
        for fraction in FORECAST_FRACTIONS:
            mask, why = forecast_window(record, basis, fraction)
            row = {"rate": None, "alpha": None, "beta": None, "delay": None, "t_s": None, "why": why,
                   "fit": None}
            if mask is not None:
                t, gone = record.t[mask], m0 - record.mass[mask]
                row["t_s"] = float(t[-1])
                row["delay"] = records.startup_and_steady(t, record.mass[mask])["t_first_s"]
                if t[-1] > 0 and m0 > 0:
                    row["rate"] = float(gone[-1] / m0 / t[-1])
                else:
                    row["why"] = "window of zero length"
                if basis not in FORECAST_ALPHA_BASES:
                    row["why_alpha"] = f"alpha is not fitted on the {basis!r} basis"
                elif fracosc is None:
                    row["why_alpha"] = "no fracosc"
                elif len(t) < fitting.MIN_POINTS:
                    row["why_alpha"] = f"only {len(t)} samples"
                elif np.ptp(gone) <= 0:
                    row["why_alpha"] = "no mass discharged yet"
                else:
                    fit = _fit(fracosc, t, gone, T=None, h_end=float(m0), partial=True, N=FORECAST_N)
                    row["fit"] = {k: fit.get(k) for k in ("alpha", "alpha_se", "beta", "beta_se", "success",
                                                          "message")}
                    if fit.get("success") and fit.get("alpha") is not None:
                        row["alpha"], row["beta"] = fit["alpha"], fit.get("beta")
                    else:
                        row["why_alpha"] = "fit failed: " + str(fit.get("message"))[:120]
            out[basis][str(fraction)] = row
    return out


def record_fits(fracosc, case, cache=None, progress=None):
    """Fits of one case (flow fit and forecast features), reused from `cache` when its
    input_sha256 matches."""
    key = input_key(case.record, fracosc) if fracosc is not None else None
    cached = (cache or {}).get(case.key)
    if key is not None and isinstance(cached, dict) and cached.get("input_sha256") == key:
        return cached
    if progress:
        progress(f"transition: fitting {case.key}")
    entry = {"input_sha256": key}
    if fracosc is not None:
        entry["flow_fit"] = flow_fit(fracosc, case.record)
    else:
        entry["flow_fit"] = {"success": False, "message": "no fracosc.fit"}
    entry["forecast"] = forecast_features(fracosc, case.record)
    return clean(entry)


def record_row(case, fits, dry_ref, dry_cls):
    """Per-record statistics (JSON-safe dict). dry_ref: {seed: T_d,dry} plus 'median'; dry_cls: the
    classifier's DryReference of the dry study records."""
    r = case.record
    st = bulk_stalls(r)
    t99 = bulk_time(r)
    dry, ref = dry_ref.get(case.seed), "same seed"
    if dry is None:
        dry, ref = dry_ref.get("median"), "median of the dry seeds"
    T_d = r.T_d
    ratio = T_d / dry if (T_d is not None and dry) else None
    dry99 = dry_ref.get(f"T99-{case.seed}") or dry_ref.get("T99-median")
    ratio99 = t99 / dry99 if (t99 is not None and r.emptied and dry99) else None
    label = classify.classify(r, dry_cls)
    fit = (fits or {}).get("flow_fit") or {}
    return clean({
        "case": case.key, "K": case.K, "cstar": case.cstar, "seed": case.seed, "stall_t_s": case.stall_t,
        "dt_s": r.meta.get("dt_s"),
        "outcome": r.outcome, "T_d_s": T_d, "T_d_text": r.T_d_text, "T_99_s": t99, "sim_end_s": r.sim_end,
        "n_left": r.meta.get("n_left"), "h_bed_m": r.h_bed, "arrest_s": arrest_time(r) if r.blocked else None,
        "discharged_fraction": r.discharged_fraction,
        "T_d_dry_s": dry, "dry_ref": ref if dry else None, "T_d_over_dry": ratio, "T_99_over_dry": ratio99,
        "stalls": st, "label": label.outcome, "shape": label.shape, "slow": bool(label.slowed_body),
        "intermittent": bool(label.intermittent), "irregular": label.irregular, "paper_like": label.paper_like,
        "t90_over_dry": label.t90_over_dry, "residue": label.residue, "wall_share": label.wall_share,
        "alpha": fit.get("alpha") if fit.get("success") else None,
        "alpha_se": fit.get("alpha_se") if fit.get("success") else None,
        "lam": fit.get("lam") if fit.get("success") and fit.get("lam_identified") else None,
        "lam_se": fit.get("lam_se") if fit.get("success") and fit.get("lam_identified") else None,
        "fit_how": fit.get("how"), "fit_message": fit.get("message"), "fit_success": bool(fit.get("success")),
        "synthetic": bool(r.meta.get("synthetic")),
    })


def dry_reference(cases):
    """{seed: dry T_d (s), 'T99-<seed>': T_99, 'median': ..., 'T99-median': ...} of the emptied dry
    study records (c* = 0)."""
    ref, t99 = {}, {}
    for c in cases:
        if c.cstar == 0 and c.record.emptied and not c.overrides:
            ref[c.seed] = c.record.T_d
            b = bulk_time(c.record)
            if b is not None:
                t99[f"T99-{c.seed}"] = b
    out = dict(ref)
    out.update(t99)
    if ref:
        out["median"] = float(np.median(list(ref.values())))
    if t99:
        out["T99-median"] = float(np.median(list(t99.values())))
    return out


# ----------------------------------------------------------------------------- per cell
def cell_stats(rows):
    """Statistics of the records of one (K, c*) (rows of `record_row`)."""
    rows = sorted(rows, key=lambda x: x["seed"])
    n = len(rows)
    counts = {o: sum(1 for x in rows if x["outcome"] == o) for o in OUTCOME_ORDER}
    counts = {o: k for o, k in counts.items() if k}
    arched = sum(1 for x in rows if x["label"] == "arched")          # the classifier's outcome
    emptied = [x for x in rows if x["outcome"] in EMPTIED]
    censored = [x for x in rows if x["outcome"] == records.CENSORED]
    alphas = [x for x in rows if x["alpha"] is not None]
    lams = [x for x in rows if x["lam"] is not None]
    stall_rows = [x for x in rows if x["outcome"] not in ARCHED]   # an arch's final stall is no intermittency
    return {
        "K": rows[0]["K"], "cstar": rows[0]["cstar"], "key": _cell_key(rows[0]["K"], rows[0]["cstar"]),
        "n": n, "seeds": [x["seed"] for x in rows], "counts": counts,
        "P_arch": rate_dict(arched, n, "record"),
        "T_d": spread([x["T_d_s"] for x in emptied]),
        "T_d_over_dry": spread([x["T_d_over_dry"] for x in emptied]),
        "n_emptied": len(emptied), "n_residue": counts.get("empty-with-residue", 0),
        "n_censored": len(censored),
        "censored_T_d_text": [x["T_d_text"] for x in censored],
        "stalls": {"n_total": sum(x["stalls"]["n"] for x in stall_rows),
                   "n_per_seed": [x["stalls"]["n"] for x in rows],
                   "stalled_s": spread([x["stalls"]["total_s"] for x in stall_rows]),
                   "fraction": spread([x["stalls"]["fraction"] for x in stall_rows]),
                   "longest_s": max([x["stalls"]["longest_s"] for x in rows], default=0.0)},
        "n_slow": sum(1 for x in rows if x["slow"] and not x["outcome"] in ARCHED),
        "n_intermittent": sum(1 for x in rows if x["intermittent"]),
        "n_irregular": sum(1 for x in rows if x["irregular"]),
        "alpha": spread([x["alpha"] for x in alphas]),
        "alpha_se": spread([x["alpha_se"] for x in alphas]),
        "alpha_per_seed": [{"seed": x["seed"], "alpha": x["alpha"], "alpha_se": x["alpha_se"],
                            "outcome": x["outcome"]} for x in alphas],
        "n_fitted": len(alphas),
        "lam": spread([x["lam"] for x in lams]),
        "lam_per_seed": [{"seed": x["seed"], "lam": x["lam"], "lam_se": x["lam_se"]} for x in lams],
        "n_lam_identified": len(lams),
    }


def cells(rows):
    """Cell statistics for every (K, c*) present, sorted by K (dry first) then c*."""
    groups = {}
    for x in rows:
        groups.setdefault((x["K"], x["cstar"]), []).append(x)
    order = sorted(groups, key=lambda kc: (-1 if kc[0] is None else kc[0], kc[1]))
    return [cell_stats(groups[kc]) for kc in order]


# ----------------------------------------------------------------------------- the irregular regime
def irregular_answer(rows, cell_list, dry_ref):
    """{'exists': bool | None, 'sentence', 'cells': [...], 'labels': {...}}: does a (c*, K) cell show the irregular
    regime (analysis.core.classify.cell_shows_regime: at least 3 of at least 5 seeds a slowed body, intermittent or
    S-shaped)?"""
    wet = [x for x in rows if x["cstar"] > 0]
    if not dry_ref.get("median"):
        return {"exists": None, "cells": [],
                "sentence": "Undefined: no emptied dry (c* = 0) record, so no dry reference to compare with."}
    if not wet:
        return {"exists": None, "cells": [], "sentence": "Undefined: no wet (c* > 0) record yet."}
    labels = {}
    for x in wet:
        name = x["label"] if x["shape"] is None else f"{x['label']}, {x['shape']}"
        labels[name] = labels.get(name, 0) + 1
    hits = [c for c in cell_list if c["cstar"] > 0 and classify.cell_shows_regime(c["n"], c["n_irregular"])]
    some = [c for c in cell_list if c["cstar"] > 0 and c["n_irregular"] > 0 and c not in hits]
    Ks, cs = sorted({x["K"] for x in wet}), sorted({x["cstar"] for x in wet})
    n_cells = sum(1 for c in cell_list if c["cstar"] > 0)
    scope = (f"{_n(len(wet), 'wet record')} in {_n(n_cells, '(c*, K) cell')}, c* = {cs[0]:g}"
             + (f"-{cs[-1]:g}" if cs[-1] != cs[0] else "") + f", K = {', '.join(f'{k:g}' for k in Ks)}")
    slowest = max((x for x in wet if x["t90_over_dry"] is not None and x["label"] != "arched"),
                  key=lambda x: x["t90_over_dry"], default=None)
    facts = ["labels " + ", ".join(f"{k} {v}" for k, v in sorted(labels.items(), key=lambda kv: -kv[1]))]
    if slowest:
        facts.append(f"the slowest body is {slowest['case']} (c* = {slowest['cstar']:g}, K = {slowest['K']:g}): "
                     f"t90 = {slowest['t90_over_dry']:.2f} x dry")
    if some:
        facts.append("irregular seeds short of a regime (fewer than " f"{classify.CELL_MIN_IRREGULAR} of "
                     f"{classify.CELL_MIN_SEEDS}) in " + ", ".join(f"c* = {c['cstar']:g}, K = {c['K']:g} "
                                                                  f"({c['n_irregular']} of {c['n']})" for c in some))
    n_paper = sum(1 for x in wet if x["paper_like"])
    facts.append(f"{n_paper} paper-like irregular record(s) (S-shaped, t90 >= {classify.PAPER_T90:g} x dry)")
    parts = [f"c* = {c['cstar']:g}, K = {c['K']:g}: {c['n_irregular']} of {c['n']} seeds ("
             + ", ".join(x["shape"] for x in rows if x["K"] == c["K"] and x["cstar"] == c["cstar"] and x["irregular"])
             + ")" for c in hits]
    if not hits:
        sentence = (f"No: of {scope}, no cell shows an irregular discharge (a slowed body, intermittent or S-shaped) "
                    f"in at least {classify.CELL_MIN_IRREGULAR} of {classify.CELL_MIN_SEEDS} seeds; "
                    + "; ".join(facts) + ".")
    else:
        sentence = (f"Yes: of {scope}, {len(hits)} cell(s) show an irregular discharge (a slowed body, intermittent or "
                    f"S-shaped) in at least {classify.CELL_MIN_IRREGULAR} of {classify.CELL_MIN_SEEDS} seeds: "
                    + " | ".join(parts) + ". Besides: " + "; ".join(facts) + ".")
    return {"exists": bool(hits), "cells": [c["key"] for c in hits], "labels": labels, "n_paper_like": n_paper,
            "sentence": sentence}


# ----------------------------------------------------------------------------- the forecast
def learn_threshold(values, labels):
    """Threshold th of the rule 'arch when value < th' that maximises hit rate - false-alarm rate
    on (values, labels: True = arched); the middle of the best interval. -inf (never arch) when
    the training set has no arched or no unarched record."""
    v = np.asarray(values, float)
    y = np.asarray(labels, bool)
    if y.all() or not y.any():
        return -math.inf if not y.any() else math.inf
    u = np.unique(v)
    cands = np.concatenate([[u[0] - 1.0], (u[:-1] + u[1:]) / 2, [u[-1] + 1.0]])
    score = [np.mean(v[y] < c) - np.mean(v[~y] < c) for c in cands]
    best = np.flatnonzero(np.isclose(score, max(score)))
    return float((cands[best[0]] + cands[best[-1]]) / 2)


def forecast_scores(rows_feats, feature, basis, fraction):
    """Leave-one-seed-out score of one (feature, basis, fraction): rows_feats is a list of
    (row, features) of the study records."""
    f = str(fraction)
    sign = -1.0 if FORECAST_ARCH_WHEN.get(feature) == "above" else 1.0   # 'arch when sign * value < th'
    usable, no_forecast = [], []
    for row, feats in rows_feats:
        value = ((feats or {}).get(basis) or {}).get(f, {}).get(feature)
        value = None if value is None else sign * value
        arched = row["outcome"] in ARCHED
        (usable if value is not None else no_forecast).append((row, value, arched))
    seeds = sorted({row["seed"] for row, _, _ in usable})
    hits = misses = alarms = quiet = 0
    thresholds = {}
    for s in seeds:
        train = [(v, a) for row, v, a in usable if row["seed"] != s]
        test = [(v, a) for row, v, a in usable if row["seed"] == s]
        th = learn_threshold([v for v, _ in train], [a for _, a in train]) if train else -math.inf
        thresholds[str(s)] = th
        for v, a in test:
            predicted = v < th
            if a:
                hits += predicted
                misses += not predicted
            else:
                alarms += predicted
                quiet += not predicted
    arched_late = sum(1 for row, _, a in no_forecast if a)
    whole = learn_threshold([v for _, v, _ in usable], [a for _, _, a in usable]) if usable else None
    thresholds = {k: sign * v for k, v in thresholds.items()}          # back in the feature's unit
    whole = None if whole is None else sign * whole
    return {"feature": feature, "basis": basis, "fraction": fraction,
            "arch_when": FORECAST_ARCH_WHEN.get(feature, "below"),
            "n_scored": len(usable), "n_arched": hits + misses, "n_not_arched": alarms + quiet,
            "hits": int(hits), "misses": int(misses), "false_alarms": int(alarms), "correct_quiet": int(quiet),
            "hit_rate": rate_dict(hits, hits + misses, "arched record with a forecast"),
            "false_alarm_rate": rate_dict(alarms, alarms + quiet, "unarched record with a forecast"),
            "n_no_forecast": len(no_forecast), "n_arched_before_point": int(arched_late),
            "thresholds_by_held_out_seed": thresholds, "threshold_all_seeds": whole,
            "held_out_seeds": seeds}


def forecast(rows_feats):
    """Every (basis, fraction, feature) score (see `forecast_scores`)."""
    return [forecast_scores(rows_feats, feat, basis, frac)
            for basis in FORECAST_BASES for frac in FORECAST_FRACTIONS for feat in FORECAST_FEATURES
            if feat not in FORECAST_FIT_FEATURES or basis in FORECAST_ALPHA_BASES]


# ----------------------------------------------------------------------------- dry sensitivity
#: the contact parameters of the dry-T_d sensitivity (meta inputs.friction / inputs.contact_params)
SENSITIVITY_PARAMS = ("mu_st", "phi_w_deg", "betan")


def _param_value(meta, name):
    inputs = meta.get("inputs") or {}
    for group in ("friction", "contact_params"):
        if name in (inputs.get(group) or {}):
            return (inputs[group])[name]
    return inputs.get(name)


def dry_sensitivity(study):
    """{'base', 'rows', 'sentence'}: T_d of each dry variant against the dry study records of the
    same seeds, and whether it falls in T_D_BAND_S (the experiment's 0.88 +- 0.04 s)."""
    base = {c.seed: c for c in study.cases if c.cstar == 0 and not c.overrides}
    groups = {}
    for c in study.dry_variants:
        name = c.record.case
        variant = name.rsplit("-s", 1)[0] if name.rsplit("-s", 1)[-1].isdigit() else name
        groups.setdefault(variant, []).append(c)
    lo, hi = T_D_BAND_S

    def td_mean(cs):
        v = [c.record.T_d for c in cs if c.record.T_d is not None]
        return (float(np.mean(v)) if v else None), len(v)

    rows = []
    for variant in sorted(groups):
        cs = sorted(groups[variant], key=lambda c: c.seed)
        # the changed parameters: those whose value differs from the base record of the same seed (a sweep
        # table passes every column, so inputs.overrides names unchanged ones too); overrides without a base
        named = sorted({p for c in cs for p in c.overrides} | set(SENSITIVITY_PARAMS))
        params = [p for p in named if any(c.seed in base and _param_value(c.record.meta, p)
                                          != _param_value(base[c.seed].record.meta, p) for c in cs)]
        if not any(c.seed in base for c in cs):
            params = sorted({p for c in cs for p in c.overrides})
        values = {p: sorted({_param_value(c.record.meta, p) for c in cs}, key=str) for p in params}
        base_values = {p: sorted({_param_value(base[c.seed].record.meta, p) for c in cs if c.seed in base}, key=str)
                       for p in params}
        mean, n_emp = td_mean(cs)
        same_base = [base[c.seed] for c in cs if c.seed in base]
        base_mean, _ = td_mean(same_base)
        change = (mean - base_mean) if (mean is not None and base_mean is not None) else None
        rows.append({
            "variant": variant, "params": params, "values": values, "base_values": base_values,
            "T_d_per_seed": {str(c.seed): c.record.T_d_text for c in cs},
            "outcomes": {str(c.seed): c.record.outcome for c in cs},
            "T_d_mean_s": mean, "n_emptied": n_emp, "n": len(cs),
            "base_T_d_mean_s": base_mean, "base_seeds": [c.seed for c in same_base],
            "change_s": change, "change_pct": 100 * change / base_mean if change is not None else None,
            "in_band": bool(mean is not None and n_emp == len(cs) and lo <= mean <= hi)})
    base_all, _ = td_mean(list(base.values()))
    base_row = {"seeds": sorted(base), "T_d_per_seed": {str(s): c.record.T_d_text for s, c in sorted(base.items())},
                "T_d_mean_s": base_all,
                "values": {p: sorted({_param_value(c.record.meta, p) for c in base.values()}, key=str)
                           for p in SENSITIVITY_PARAMS},
                "in_band": bool(base_all is not None and lo <= base_all <= hi)}
    if not rows:
        sentence = "No dry-sensitivity record yet."
    else:
        inside = [r for r in rows if r["in_band"]]
        sentence = (f"Dry T_d of the base ({', '.join(f'seed {s}' for s in base_row['seeds']) or 'no base record'}): "
                    + (f"{base_all:.3f} s (mean), " if base_all is not None else "n/a, ")
                    + f"against the band {lo:.2f}-{hi:.2f} s (experiment {paper.T_D_EXP_S} +- {paper.T_D_EXP_ERR_S} s; "
                    f"paper's DEM {paper.T_D_DEM_S} s). "
                    + ("Variants whose mean T_d falls in the band: "
                       + "; ".join(f"{r['variant']} ({values_text(r['values'])}: {r['T_d_mean_s']:.3f} s, "
                                   f"{r['change_s']:+.3f} s)" if r['change_s'] is not None else
                                   f"{r['variant']} ({r['T_d_mean_s']:.3f} s)" for r in inside)
                       if inside else "No variant brings the mean T_d into the band")
                    + ". ")
        mu = [r for r in rows if r["params"] == ["mu_st"] and any(
            isinstance(v, (int, float)) and abs(v - PAPER_MU_DY) < 1e-9 for v in r["values"].get("mu_st", []))]
        for r in mu:
            sentence += (f"The paper's mu_dy = 0.05 taken as the sliding friction ({r['variant']}) gives "
                         + (f"T_d = {r['T_d_mean_s']:.3f} s ({r['change_s']:+.3f} s vs base): "
                            if r["T_d_mean_s"] is not None and r["change_s"] is not None else
                            f"T_d {', '.join(r['T_d_per_seed'].values())}: ")
                         + ("inside" if r["in_band"] else "outside") + " the band. ")
    return {"band_s": list(T_D_BAND_S), "base": base_row, "rows": rows, "sentence": sentence.strip()}


def values_text(values):
    """'p = v1/v2, q = w' of {parameter: [values]} ('' when empty)."""
    return ", ".join(f"{p} = {'/'.join(f'{v:g}' if isinstance(v, (int, float)) else str(v) for v in vs)}"
                     for p, vs in values.items())


# ----------------------------------------------------------------------------- stop rule
def stop_rule(study):
    """Each rerun with another stall window beside its twin of the study (same K, c*, seed)."""
    twins = {(c.K, c.cstar, c.seed): c for c in study.cases}
    rows = []
    for c in sorted(study.reruns, key=lambda c: c.key):
        t = twins.get((c.K, c.cstar, c.seed))
        row = {"case": c.key, "K": c.K, "cstar": c.cstar, "seed": c.seed, "stall_t_s": c.stall_t,
               "outcome": c.record.outcome, "T_d_text": c.record.T_d_text, "n_left": c.record.meta.get("n_left"),
               "twin": t.key if t else None, "twin_stall_t_s": t.stall_t if t else None,
               "twin_outcome": t.record.outcome if t else None, "twin_T_d_text": t.record.T_d_text if t else None,
               "twin_n_left": t.record.meta.get("n_left") if t else None,
               "same_outcome": (t.record.outcome == c.record.outcome) if t else None}
        rows.append(row)
    paired = [r for r in rows if r["twin"]]
    same = sum(1 for r in paired if r["same_outcome"])
    if not rows:
        sentence = "No rerun with another stall window yet: the stop-rule check is not done."
    elif not paired:
        sentence = "No rerun has a twin in the study yet: the stop-rule check is not done."
    else:
        windows = ", ".join(sorted({f"{r['stall_t_s']:g} s" for r in paired if r["stall_t_s"] is not None}))
        sentence = (f"{same} of {len(paired)} rerun(s) with the stall window {windows} (instead of "
                    f"{'n/a' if study.stall_t is None else f'{study.stall_t:g}'} s) end with the outcome of their twin")
        diff = [r for r in paired if not r["same_outcome"]]
        sentence += ("; different: " + ", ".join(f"{r['case']} ({r['twin_outcome']} -> {r['outcome']})"
                                                for r in diff) + "." if diff else ".")
    unpaired = [r["case"] for r in rows if not r["twin"]]
    if unpaired and paired:
        sentence += " Without a twin in the study: " + ", ".join(unpaired) + "."
    return {"stall_t_s": study.stall_t, "rows": rows, "sentence": sentence.strip()}


# ----------------------------------------------------------------------------- the whole analysis
def analyse(study, fracosc=None, cache=None, progress=None):
    """Every statistic of the transition (module doc) as a JSON-safe dict. `cache`: the 'fits'
    of a previous summary (reused where the input hash matches)."""
    cpu0, wall0 = time.process_time(), time.perf_counter()
    fits = {}
    for c in study.cases + study.reruns:
        fits[c.key] = record_fits(fracosc, c, cache, progress)
    for c in study.cases + study.reruns:
        previous = ((cache or {}).get(c.key) or {}).get("observables")
        fits[c.key]["observables"] = observables.cached_fits(fracosc, c.record, previous, progress, c.key)
    dry_ref = dry_reference(study.cases)
    dry_cls = classify.dry_reference([c.record for c in study.cases
                                      if c.cstar == 0 and c.record.emptied and not c.overrides])
    rows = [record_row(c, fits[c.key], dry_ref, dry_cls) for c in study.cases]
    rows.sort(key=lambda x: (-1 if x["K"] is None else x["K"], x["cstar"], x["seed"]))
    cell_list = cells(rows)
    rows_feats = [(row, fits[row["case"]].get("forecast")) for row in rows]
    summary = {
        "generated_by": "analysis.transition", "definitions": __doc__.split("\n\n", 2)[2].strip(),
        "thresholds": {"slowed_t90": classify.SLOWED_T90, "tail_T_d": classify.TAIL_T_D,
                       "tail_t90": classify.TAIL_T90, "intermittent_stall_s": classify.STALL_S,
                       "intermittent_min_stalls": classify.MIN_STALLS, "stall_min_s": records.STALL_MIN_S, "bulk_fraction": BULK_FRACTION, "level": LEVEL},
        "folders": {"transition": str(study.transition_dir) if study.transition_dir else None,
                    "dry_sensitivity": str(study.dry_dir) if study.dry_dir else None},
        "n_records": len(study.cases), "n_reruns": len(study.reruns), "n_dry_variants": len(study.dry_variants),
        "stall_t_s": study.stall_t,
        "missing": list(study.missing), "refused": dict(study.refused),
        "campaign_tables": [{"table": t, "planned": n, "done": d} for t, n, d in study.tables],
        "problems": [f"{case}: {why}" for case, why in study.problems],
        "dry_reference": {str(k): v for k, v in dry_ref.items()},
        "records": rows, "cells": cell_list, "planned_cells": sorted(study.planned_cells),
        "irregular": irregular_answer(rows, cell_list, dry_ref),
        "forecast": forecast(rows_feats) if rows else [],
        "observables": observables.summary_block(
            rows, {k: v.get("observables") for k, v in fits.items()}, fracosc,
            [c.record for c in study.cases if c.cstar == 0 and not c.overrides]),
        "dry_sensitivity": dry_sensitivity(study),
        "stop_rule": stop_rule(study),
        "fits": fits,
    }
    summary["cpu_s"] = round(time.process_time() - cpu0 + study.cpu_s, 2)   # reading + statistics + fits
    summary["wall_s"] = round(time.perf_counter() - wall0, 2)
    return clean(summary)


#: what a run measures of itself: printed, never written (the summary is the same at every rerun)
RUN_COST_KEYS = ("cpu_s", "wall_s")


def write_summary(path, summary):
    """Strict JSON (no NaN), atomically; without the RUN_COST_KEYS."""
    return write_json(path, {k: v for k, v in summary.items() if k not in RUN_COST_KEYS}, allow_nan=False)
