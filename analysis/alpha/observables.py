"""The observables eq. (8) can be fitted to, each computed from record.csv + meta.json, and
their alpha and beta* per record, window and (K, c*) cell.

What the fitted alpha says depends on what is fitted (the free surface of this silo lags at
the opening and falls faster in the hopper, whose section is smaller, while the mass leaves
at a nearly constant rate). Three observables, all height losses in m (h_bed from meta.json,
h the free-surface height above the outlet, m the mass in the silo, m0 = m at t = 0):

* "surface": the free-surface height loss h* = h_bed - h(t) (Fig. 7 as the text reads it; what
  the study fitted first). Ends at h_bed when the silo is empty.
* "mass": the mass-equivalent height loss h_bed (1 - m/m0): the height the discharged mass
  would take off a bed of constant section. Ends at h_bed, or at h_bed (1 - m_end/m0) when more
  than records.EMPTY_FRACTION of the mass stays stuck on the walls (wet walls).
* "section": the free-surface loss h_bed - h(t) only while the surface is in the vertical
  section (h >= h_hopper, meta inputs.geometry.h_hopper_m; Fig. 1: H32 - H31 = 0.1 m): the
  part of the record the hopper's section change does not shape. Ends at h_bed - h_hopper
  when the surface reaches the top of the hopper at t_s.

Windows: "whole" (the record from the opening) and "late" (without the first LATE_FRACTION =
10 % of the mass: t and the loss re-zeroed at the first sample by which 10 % of m0 has left).

Fits (fracosc.fit with its profile-likelihood intervals; alpha <= 1):

* a complete series (the silo emptied, or the surface reached the hopper for "section") on
  t / t_end with h*(1) = the series' final loss fixed (eq. 15): t_end = T (records.Record.T)
  for "surface" and "mass", t_s for "section";
* an unfinished one (arched: up to the arrest, the last sphere exit; censored: to the last
  sample) as a partial record on t / t_end with the final loss fixed and T >= 1 fitted, so
  its beta* is on t / T_fit.
"""

import numpy as np
import scipy.stats

from . import fitting
from ..core import paper, records
from ..core.output import clean
from .observable import (OBSERVABLE_TEXT, OBSERVABLES, PAPER_OBSERVABLE, SPANS_EMPTYING,  # noqa: F401
                         flow_mask, hopper_height, loss)

WINDOWS = ("whole", "late")
LATE_FRACTION = 0.1          # the "late" window drops the first 10 % of the initial mass
WINDOW_TEXT = {"whole": "whole record", "late": f"without the first {LATE_FRACTION:.0%} of the mass"}
MIN_POINTS = 6               # fracosc.fit needs at least 6 samples
#: an alpha this close to 1 sits at its bound (the fit's constraint alpha <= 1)
ALPHA_BOUND_TOL = 1e-6
def series(record, name, window="whole"):
    """What a fit of (observable, window) uses, a dict: t (s, re-zeroed for "late"), y (m,
    re-zeroed), t_end (s: the time scale of t/t_end), y_end (the final loss, m), complete
    (True: the series reaches y_end at t_end; False: a partial record), t0_s, y0_m (the
    re-zeroing), how; or {"why": reason} when there is nothing to fit."""
    if window not in WINDOWS:
        raise ValueError(f"window={window!r}: allowed {WINDOWS}")
    keep = flow_mask(record)
    t, y = record.t[keep], loss(record, name)[keep]
    complete = record.emptied
    t_end = float(record.T) if record.emptied else float(t[-1]) if len(t) else None
    y_end = record.h_bed
    how = "emptied: h*(T) = h_bed" if complete else (
        "arched: partial up to the arrest" if record.blocked else "censored: partial to t_max")
    stuck = float(record.mass[-1] / record.mass[0]) if record.residue else 0.0
    if name == "mass" and stuck > records.EMPTY_FRACTION:
        # more than 1 % of the mass stays stuck on the (wet) walls: the loss ends at the discharged
        # fraction, and eq. (15) is imposed there, not at h_bed
        y_end = record.h_bed * (1.0 - stuck)
        how = f"emptied with {stuck:.1%} of the mass stuck on the walls: h*(T) = h_bed (1 - {stuck:.3f})"
    if name == "section":
        h_top = hopper_height(record)
        y_end = record.h_bed - h_top
        h = record.h[keep]
        below = np.flatnonzero(h < h_top)
        if below.size and below[0] > 0:           # the surface enters the hopper: interpolate t_s
            i = below[0]
            t_end = float(np.interp(h_top, [h[i], h[i - 1]], [t[i], t[i - 1]]))
            t, y, complete = t[:i], y[:i], True
            how = f"surface in the section: h*(t_s) = h_bed - h_hopper, t_s = {t_end:.3f} s"
        elif below.size:
            return {"why": "the surface starts below the top of the hopper"}
        else:
            complete = False
            how = "the surface never left the section: partial"
    t0, y0 = 0.0, 0.0
    if window == "late":
        m0 = record.mass[0]
        gone = np.flatnonzero(m0 - record.mass >= LATE_FRACTION * m0 * (1 - 1e-9))
        if not gone.size:
            return {"why": f"never {LATE_FRACTION:.0%} of the mass discharged"}
        t0 = float(record.t[gone[0]])
        start = np.flatnonzero(t >= t0 - 1e-12)
        if not start.size or (t_end is not None and t0 >= t_end):
            return {"why": f"the series ends before {LATE_FRACTION:.0%} of the mass left"}
        y0 = float(y[start[0]])
        t, y = t[start] - t0, y[start] - y0
        t_end, y_end = t_end - t0, y_end - y0
        how += f"; re-zeroed at t0 = {t0:.3f} s ({LATE_FRACTION:.0%} of the mass gone)"
    if len(t) < MIN_POINTS:
        return {"why": f"only {len(t)} samples (< {MIN_POINTS})"}
    return {"t": t, "y": y, "t_end": t_end, "y_end": y_end, "complete": bool(complete),
            "t0_s": t0, "y0_m": y0, "how": how}


def at_bound(fit):
    """True when the fit's alpha sits at its bound 1 (so its interval is one-sided)."""
    a = fit.get("alpha")
    return a is not None and (a >= 1.0 - ALPHA_BOUND_TOL or "alpha" in (fit.get("at_bound") or ()))


def fit_series(fracosc, s, profile=True, N=None):
    """fracosc.fit of one `series` on t/t_end: a JSON-safe dict (alpha, beta* with the fitter's
    se and intervals, T, rmse in m, at_bound, success, message)."""
    if "why" in s:
        return {"success": False, "message": s["why"], "n_points": 0}
    x = s["t"] / s["t_end"]
    kw = dict(T=1.0, h_end=s["y_end"]) if s["complete"] else dict(T=None, h_end=s["y_end"], partial=True)
    try:
        f = fracosc.fit(x, s["y"], profile=profile, N=N, **kw)
    except (ValueError, RuntimeError) as err:
        return {"success": False, "message": f"fit refused: {err}", "n_points": int(len(x))}
    out = {k: getattr(f, k, None) for k in ("alpha", "alpha_se", "beta", "beta_se", "T", "T_se", "rmse",
                                            "success", "message", "n_points", "partial")}
    out["intervals"] = {k: {q: v.get(q) for q in ("lo", "hi", "lo2", "hi2", "level", "level2", "method")}
                        for k, v in (getattr(f, "intervals", {}) or {}).items() if k in ("alpha", "beta")}
    out["at_bound"] = list(getattr(f, "at_bound", ()) or ())
    out.update(t_end_s=s["t_end"], y_end_m=s["y_end"], t0_s=s["t0_s"], y0_m=s["y0_m"],
               complete=s["complete"], how=s["how"])
    out = clean(out)
    out["alpha_at_bound"] = at_bound(out)
    return out


def record_fits(fracosc, record, profile=True):
    """{observable: {window: fit_series dict}} of one record."""
    return {name: {w: fit_series(fracosc, series(record, name, w), profile) for w in WINDOWS}
            for name in OBSERVABLES}


# ----------------------------------------------------------------------------- the paper's curve
def paper_curve(fracosc, N=400, convention="sect4"):
    """(t*, h*/h_bed) of the paper's Fig. 7a fit: alpha = 0.99, lambda = 5 (Sect. 4), h*(1) = 1."""
    beta = paper.LAM_DRY ** ((1 - paper.ALPHA_DRY) if convention == "sect4" else paper.ALPHA_DRY)
    return fracosc.solve(paper.ALPHA_DRY, beta, N=N, T=1.0, h_end=1.0)


def shape(record, name, tp=None, hp=None):
    """Shape of the whole-window series of `name`: h*(0.5)/h*_end on t* = t/t_end, and (with the
    paper's curve tp, hp) the rmse against it in m of h_bed (the series scaled to end at h_bed,
    so every observable is compared on one scale)."""
    s = series(record, name, "whole")
    if "why" in s or not s["complete"]:
        return None
    x, yn = s["t"] / s["t_end"], s["y"] / s["y_end"]
    xs, ys = np.append(x, 1.0), np.append(yn, 1.0)
    out = {"h_half": float(np.interp(0.5, xs, ys))}
    if tp is not None:
        out["rmse_m"] = float(np.sqrt(np.mean((np.interp(x, tp, hp) - yn) ** 2)) * record.h_bed)
    return out


def paper_match(fracosc, dry_records):
    """Which observable the paper's Fig. 7a curve corresponds to: per observable, h*(0.5)/h*_end
    and the rmse against the paper's curve (median and range over the emptied dry records), the
    paper's own h*(0.5), and a generated sentence naming the best match."""
    tp, hp = paper_curve(fracosc)
    paper_half = float(np.interp(0.5, tp, hp))
    per = {}
    for name in OBSERVABLES:
        rows = [shape(r, name, tp, hp) for r in dry_records]
        rows = [x for x in rows if x]
        per[name] = {"n": len(rows),
                     "h_half": _stats([x["h_half"] for x in rows]),
                     "rmse_m": _stats([x["rmse_m"] for x in rows])}
    ranked = sorted((n for n in OBSERVABLES if per[n]["n"]), key=lambda n: per[n]["rmse_m"]["median"])
    out = {"paper_h_half": paper_half, "paper_alpha": paper.ALPHA_DRY, "paper_lambda": paper.LAM_DRY,
           "observables": per, "ranked_by_rmse": ranked, "chosen": PAPER_OBSERVABLE,
           "n_dry": len(dry_records)}
    if not ranked:
        out["sentence"] = "Undefined: no emptied dry record to compare the paper's Fig. 7a curve with."
        out["agrees"] = None
        return out
    # eq. (15) and Sect. 4: the paper's curve ends at h*(T) = h_bed with T the total emptying time;
    # the 'section' series ends at the hopper top instead, so it is reported but cannot be the match
    eligible = [n for n in ranked if n in SPANS_EMPTYING]
    best = eligible[0] if eligible else ranked[0]
    nearest_half = min(ranked, key=lambda n: abs(per[n]["h_half"]["median"] - paper_half))
    parts = [f"{OBSERVABLE_TEXT[n]} ('{n}'): h*(0.5) = {per[n]['h_half']['median']:.3f} h*_end, rmse "
             f"{1e3 * per[n]['rmse_m']['median']:.1f} mm ({1e3 * per[n]['rmse_m']['min']:.1f}-"
             f"{1e3 * per[n]['rmse_m']['max']:.1f})" for n in ranked]
    out["best"] = best
    out["agrees"] = best == PAPER_OBSERVABLE
    out["sentence"] = (
        f"The paper's Fig. 7a curve (alpha = {paper.ALPHA_DRY}, lambda = {paper.LAM_DRY:g}, Sect. 4) is nearly "
        f"linear: h*(0.5) = {paper_half:.3f} h_bed. Against the {per[best]['n']} emptied dry records (median over "
        "seeds, min-max; every curve scaled to end at h_bed): " + "; ".join(parts) + ". "
        + (f"Of the observables that, like the paper's curve (eq. 15), reach h_bed at the total emptying time T, "
           f"'{best}' fits the paper's curve best; 'section' ends at the hopper top, not at T. So the paper's "
           f"Fig. 7 curves correspond to the {OBSERVABLE_TEXT[best]}, and Fig. 7/8 here fit that observable."
           if best == PAPER_OBSERVABLE else
           f"The best match is '{best}', not '{PAPER_OBSERVABLE}' which Fig. 7/8 fit: the figures' choice "
           "disagrees with this evidence.")
        + (f" (The '{nearest_half}' series has the h*(0.5) nearest the paper's.)" if nearest_half != best else ""))
    return out


def _stats(values):
    v = np.asarray([x for x in values if x is not None], float)
    if not v.size:
        return {"n": 0, "median": None, "min": None, "max": None, "q25": None, "q75": None}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"n": int(v.size), "median": float(med), "min": float(v.min()), "max": float(v.max()),
            "q25": float(q25), "q75": float(q75)}


# ----------------------------------------------------------------------------- across records
def cK(K, cstar):
    """c* K (dry: 0, no bridges)."""
    return 0.0 if K is None or cstar == 0 else float(cstar * K)


def cell_table(rows, obs_fits):
    """Per (K, c*) cell, per observable and window: median and spread of alpha and beta* over the
    seeds with a successful fit. rows: transition record rows (case, K, cstar, seed, outcome)."""
    groups = {}
    for x in rows:
        groups.setdefault((x["K"], x["cstar"]), []).append(x)
    out = []
    for (K, c) in sorted(groups, key=lambda kc: (-1 if kc[0] is None else kc[0], kc[1])):
        sel = groups[(K, c)]
        cell = {"K": K, "cstar": c, "cK": cK(K, c), "n": len(sel), "observables": {}}
        for name in OBSERVABLES:
            cell["observables"][name] = {}
            for w in WINDOWS:
                fits = [((obs_fits.get(x["case"]) or {}).get("fits") or {}).get(name, {}).get(w, {}) for x in sel]
                ok = [f for f in fits if f.get("success") and f.get("alpha") is not None]
                cell["observables"][name][w] = {
                    "n_fitted": len(ok), "n_at_bound": sum(1 for f in ok if f.get("alpha_at_bound")),
                    "alpha": _stats([f["alpha"] for f in ok]), "beta": _stats([f.get("beta") for f in ok])}
        out.append(cell)
    return out


def correlations(rows, obs_fits):
    """Spearman rank correlations (scipy.stats.spearmanr, two-sided p) of alpha and beta* with c*K and
    with T_d, per observable and window, over the emptied records with a successful fit."""
    out = []
    emptied = [x for x in rows if x.get("T_d_s") is not None]
    for name in OBSERVABLES:
        for w in WINDOWS:
            for param in ("alpha", "beta"):
                for target in ("cK", "T_d"):
                    xs, ys = [], []
                    for x in emptied:
                        f = ((obs_fits.get(x["case"]) or {}).get("fits") or {}).get(name, {}).get(w, {})
                        if f.get("success") and f.get(param) is not None:
                            xs.append(cK(x["K"], x["cstar"]) if target == "cK" else x["T_d_s"])
                            # to RANK_DECIMALS: an alpha at its bound is 1 and a beta* at 0 is 0 on every
                            # record (their last digits are the optimiser's, not the data's)
                            ys.append(round(float(f[param]), RANK_DECIMALS))
                    rho = p = None
                    if len(xs) >= 3 and np.ptp(xs) > 0 and np.ptp(ys) > 0:
                        res = scipy.stats.spearmanr(xs, ys)
                        rho, p = float(res[0]), float(res[1])
                    out.append({"observable": name, "window": w, "param": param, "target": target,
                                "n": len(xs), "rho": rho, "p": p,
                                "range": [min(ys), max(ys)] if ys else None})
    return out


ALPHA_LEVEL = 0.05           # a rank correlation counts as a signal at p < this (two-sided)
RANK_DECIMALS = 4            # alpha and beta* are ranked to this many decimals (far below their se)


def signal_sentence(corrs, level=ALPHA_LEVEL):
    """Does alpha carry a cohesion signal on any observable? Does beta*? Generated from `corrs`."""
    def find(param, target):
        return [c for c in corrs if c["param"] == param and c["target"] == target and c["rho"] is not None]

    def text(c):
        return (f"{c['observable']}/{c['window']}: rho = {c['rho']:+.2f} (p = {c['p']:.2g}, n = {c['n']}, "
                f"range {c['range'][0]:.3g}-{c['range'][1]:.3g})")
    parts = []
    for param, label in (("alpha", "alpha"), ("beta", "beta*")):
        sig_cK = [c for c in find(param, "cK") if c["p"] < level]
        sig_T = [c for c in find(param, "T_d") if c["p"] < level]
        all_cK = find(param, "cK")
        if not all_cK:
            parts.append(f"{label}: no correlation defined (no emptied record with a varying fit)")
            continue
        best_cK = max(all_cK, key=lambda c: abs(c["rho"]))
        best_T = max(find(param, "T_d"), key=lambda c: abs(c["rho"]), default=None)
        verdict = ("carries a cohesion signal" if sig_cK else "carries no cohesion signal")
        parts.append(
            f"{label} {verdict} (rank correlation with c*K at p < {level:g} on "
            f"{len(sig_cK)} of {len(all_cK)} observable/window pairs; strongest {text(best_cK)})"
            + (f"; with T_d at p < {level:g} on {len(sig_T)} of {len(find(param, 'T_d'))} (strongest "
               f"{text(best_T)})" if best_T else ""))
    bound = [c for c in corrs if c["param"] == "alpha" and c["rho"] is None and c["n"]]
    tail = (" An alpha that is the same on every record (at its bound 1) has no rank correlation: "
            + ", ".join(sorted({f"{c['observable']}/{c['window']}" for c in bound})) + "." if bound else "")
    return "Over the emptied records: " + "; ".join(parts) + "." + tail


def summary_block(rows, obs_fits, fracosc=None, dry_records=()):
    """The 'observables' block of the transition summary: definitions, per-cell table,
    correlations with their sentence, and the paper match."""
    corrs = correlations(rows, obs_fits)
    out = {"definitions": __doc__.split("\n\n", 1)[1].strip(), "observables": dict(OBSERVABLE_TEXT),
           "windows": dict(WINDOW_TEXT), "paper_observable": PAPER_OBSERVABLE,
           "cells": cell_table(rows, obs_fits), "correlations": corrs, "sentence": signal_sentence(corrs),
           "significance_level": ALPHA_LEVEL, "records": per_record(rows, obs_fits)}
    if fracosc is not None:
        out["paper_match"] = paper_match(fracosc, [r for r in dry_records if r.emptied])
    return clean(out)


def per_record(rows, obs_fits):
    """{case: {K, cstar, cK, seed, outcome, T_d_s, observable: {window: {alpha, alpha_se, alpha_lo2,
    alpha_hi2, beta, ..., at_bound}}}}: the compact per-record view the report and the figure read."""
    out = {}
    for x in rows:
        fits = (obs_fits.get(x["case"]) or {}).get("fits") or {}
        out[x["case"]] = {"K": x["K"], "cstar": x["cstar"], "cK": cK(x["K"], x["cstar"]), "seed": x["seed"],
                          "outcome": x["outcome"], "T_d_s": x.get("T_d_s"),
                          **{n: {w: _compact(fits.get(n, {}).get(w, {})) for w in WINDOWS} for n in OBSERVABLES}}
    return out


def _compact(f):
    if not f.get("success"):
        return {"success": False, "why": f.get("message")}
    iv = f.get("intervals") or {}
    return {"success": True, "alpha": f.get("alpha"), "alpha_se": f.get("alpha_se"),
            "alpha_lo2": (iv.get("alpha") or {}).get("lo2"), "alpha_hi2": (iv.get("alpha") or {}).get("hi2"),
            "beta": f.get("beta"), "beta_se": f.get("beta_se"),
            "beta_lo2": (iv.get("beta") or {}).get("lo2"), "beta_hi2": (iv.get("beta") or {}).get("hi2"),
            "at_bound": f.get("alpha_at_bound"), "rmse_m": f.get("rmse"), "complete": f.get("complete")}


FIT_CODE = ("series", "fit_series", "record_fits", "at_bound")


def input_key(record, fracosc):
    """sha256 of what a record's observable fits depend on (analysis.alpha.fitting.input_key with the fit
    code of this module): equal keys mean the cached fits are the fits of these inputs."""
    return fitting.input_key(record, fracosc, sources=fitting.FIT_SOURCES + (("analysis/alpha/observables.py", FIT_CODE),),
                             options={"observables": OBSERVABLES, "windows": WINDOWS, "late": LATE_FRACTION,
                                      "profile": True})


def cached_fits(fracosc, record, cached=None, progress=None, name=None):
    """{'input_sha256', 'fits'} of one record: `cached` when its key matches, else fitted anew."""
    if fracosc is None:
        return {"input_sha256": None, "fits": {}}
    key = input_key(record, fracosc)
    if isinstance(cached, dict) and cached.get("input_sha256") == key:
        return cached
    if progress:
        progress(f"observables: fitting {name or record.case} ({len(OBSERVABLES)} observables x {len(WINDOWS)} windows)")
    return {"input_sha256": key, "fits": record_fits(fracosc, record)}
