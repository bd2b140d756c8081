"""The sweep study's report results/dem/report.md (our numbers beside the paper's, per topic, with
provenance); its per-record tables go to CSV files beside it with a one-line summary each. The index is
index.py's.
"""
import collections
import csv
import io
import os
from pathlib import Path

from ..alpha import fitting
from ..alpha.fitting import ALPHA_BOUND_TOL
from ..core import paper
from ..core import records as records_module
from ..core.text import num, pm, table
from .notes import grouped_notes


PAPER_H_BED = {0.0: (paper.H_BED_DEM_DRY_M, paper.H_BED_EXP_DRY_M),
               1.0: (paper.H_BED_DEM_WET_M, paper.H_BED_EXP_WET_M)}   # Sect. 2: (DEM, experiment)


def _diff(ours, theirs, unit=""):
    if ours is None or theirs is None:
        return "n/a"
    d = ours - theirs
    rel = f" ({100 * d / theirs:+.0f} %)" if theirs and abs(d / theirs) < 100 else ""
    return f"{d:+.3g}{unit}{rel}"


def _fit_note(fit):
    """'ok', or the fit's warnings (fracosc's message without scipy's termination text)."""
    if not fit:
        return "not fitted"
    message = fit.get("message") or ""
    notes = [part for part in message.split("; ") if part and "termination condition" not in part]
    if not fit.get("success"):
        return message or "failed"
    return "ok" + (": " + "; ".join(notes) if notes else "")


def _at_bound(fit):
    """True when a fit's alpha sits at its bound 1 (then no regime is claimed with confidence)."""
    a = (fit or {}).get("alpha")
    return a is not None and a >= 1.0 - ALPHA_BOUND_TOL


def _paper_alpha(cstar, blocked):
    if abs(cstar) < 1e-9:
        return paper.ALPHA_DRY, f"Sect. 4: {paper.ALPHA_DRY}"
    if blocked:
        return paper.ALPHA_BLOCKED, (f"about {paper.ALPHA_BLOCKED:.2f} at blockage (Fig. 8a); "
                                     "'alpha tends to zero' in theory (Sect. 4)")
    return None, "Fig. 8a only (values not printed)"


def _calibration(meta):
    """Name of the capillary calibration a record used ('none' for a dry scene)."""
    cal = meta.get("calibration")
    if isinstance(cal, dict):
        cal = cal.get("name", "unnamed")
    return "none" if cal is None else str(cal)


def section_records(records, refused, missing, synthetic, problems=()):
    out = ["## 1. Records used, refused and missing\n"]
    if problems:
        out.append(f"**LENIENT RUN (`--lenient`): {len(problems)} problem(s), listed in the index "
                   "([../report.md](../report.md)); cases were left out or are incomplete, so this report and "
                   "the figures are partial.**\n")
    if synthetic:
        out.append("**WARNING: SYNTHETIC test records are in this report "
                   f"({', '.join(synthetic)}); they are NOT DEM results.**\n")
    if not records:
        out.append("**No DEM record was found or accepted: every DEM-based table below is empty "
                   "and Figs. 6-8 show the paper's values only.**\n")
    rows = []
    for r in records:
        m = r.meta
        rows.append([r.case, f"{r.cstar:g}", m.get("seed"), m.get("n_particles", "n/a"),
                     m.get("hopper") if not isinstance(m.get("hopper"), dict) else m["hopper"].get("type", "dict"),
                     m.get("dt_s", "n/a"), m.get("contact_law", "n/a"), _calibration(m),
                     m.get("yade_version"), str(m.get("git_commit"))[:12],
                     num(m.get("wall_s"), "{:.0f}"), "SYNTHETIC" if m.get("synthetic") else "DEM",
                     "yes" if r.wall_stress is not None else (r.wall_stress_problem or "no")])
    if rows:
        out.append(table(["case", "c*", "seed", "particles", "hopper", "dt (s)", "contact law",
                           "calibration", "YADE", "commit",
                           "wall (s)", "kind", "wall stress"], rows))
    if refused:
        out.append("Refused records (not used):\n")
        out += [f"- `{case}`: {why}" for case, why in sorted(refused.items())]
        out.append("")
    if missing:
        out.append("Missing cases (no accepted record):\n")
        out += [f"- {m}" for m in missing]
        out.append("")
    return "\n".join(out)


def _censored_vs_paper(record, T_paper):
    """A censored T_d (> sim_end) against the paper's T: consistent or not."""
    if T_paper is None:
        return "n/a"
    return (f"consistent (T_d > {record.sim_end:.1f} s)" if T_paper > record.sim_end else
            f"ours longer than the paper's (T_d > {record.sim_end:.1f} s)")


def _stall_text(s):
    """'n, longest s, % of time' of a record's stalls with restart (intermittent flow)."""
    return "0" if not s["n"] else f"{s['n']}, {s['longest_s']:.2f} s, {100 * s['fraction']:.0f} %"


def section_hbed_T(records, fits_of=None):
    rows = []
    for r in records:
        dem, exp = PAPER_H_BED.get(r.cstar, (None, None))
        T_paper = paper.T_TOTAL_S.get(r.cstar)
        ours_T = r.T_d
        rows.append([r.case, f"{r.cstar:g}", num(r.h_bed, "{:.4f}"), num(dem), _diff(r.h_bed, dem, " m"),
                     num(exp), "blocked (sim. {:.2f} s)".format(r.T) if r.blocked else
                     (r.T_d_text + " (censored)" if r.censored else num(ours_T, "{:.3f}")),
                     num(r.T, "{:.3f}"), r.outcome,
                     num(T_paper), _diff(ours_T, T_paper, " s") if r.emptied else
                     ("paper also blocked (T = 50 s drawn)" if r.blocked and r.cstar == 1.0 else
                      (_censored_vs_paper(r, T_paper) if r.censored else "n/a")),
                     _stall_text(r.intermittency)])
    text = ["## 2. Initial bed height h_bed and emptying time T_d\n",
            f"Paper: h_bed = {paper.H_BED_DEM_DRY_M} m (DEM dry), {paper.H_BED_EXP_DRY_M} m (experiment dry), "
            f"{paper.H_BED_DEM_WET_M} / {paper.H_BED_EXP_WET_M} m (wet, Sect. 2); T = "
            + ", ".join(f"{T:.2f}" for T in paper.T_TOTAL_S.values()) + " s for c* = "
            + ", ".join(f"{c:g}" for c in paper.T_TOTAL_S) + " (Sect. 4), experiment "
            f"T_d = {paper.T_D_EXP_S} ± {paper.T_D_EXP_ERR_S} s and paper's DEM {paper.T_D_DEM_S} s for the "
            "dry case (Sect. 2, Fig. 6).\n"]
    text.append(table(["case", "c*", "h_bed ours (m)", "h_bed paper DEM", "diff", "h_bed exp.",
                        "T_d ours (s)", "T of t* (s)", "outcome", "T paper (s)", "diff (T_d)",
                        "stalls (n, longest, time)"], rows)
                if rows else "(no records)\n")
    text.append("T_d is the meta's emptying time (last sphere out). T of t* (used for t* = t/T and the "
                "fits) equals T_d, except for a case that left spheres stuck on the walls (residue), where "
                "it is the first sample with at most 1 % of the spheres left, and a blocked case, where it "
                "is the simulated time. A case still flowing at the end of the simulated time (outcome "
                "'t_max reached while flowing') is censored: its T_d reads '> sim_end_s'; it is kept and "
                "fitted as a partial record (T_d fitted, at least sim_end_s, with h*(T_d) = h_bed). Stalls: "
                f"intervals of at least {records_module.STALL_MIN_S} s in which no sphere left the silo "
                "(n_in_silo constant) and after which spheres left again (intermittent flow); the final "
                "arrest of an arched case is not one.\n")
    for r in records:
        if r.censored:
            T_fit = (fits_of.get(r.case) or {}).get("T_d_fit_s") if fits_of else None
            text.append(f"Censored case `{r.case}` (c* = {r.cstar:g}): still flowing at {r.sim_end:.2f} s, "
                        f"{100 * r.discharged_fraction:.1f} % of the mass discharged by then; T_d {r.T_d_text}"
                        + (f", {T_fit:.3g} s by the partial eq. (8) fit" if T_fit else "") + ".\n")
    for r in records:
        if r.cstar == 0 and r.T_d is not None:
            inside = abs(r.T_d - paper.T_D_EXP_S) <= paper.T_D_EXP_ERR_S
            text.append(f"Dry case `{r.case}` against the experiment (Fig. 6): T_d = {r.T_d:.3f} s vs "
                        f"{paper.T_D_EXP_S} ± {paper.T_D_EXP_ERR_S} s ({_diff(r.T_d, paper.T_D_EXP_S, ' s')}, "
                        f"{'inside' if inside else 'outside'} the camera accuracy), vs the paper's DEM "
                        f"{paper.T_D_DEM_S} s ({_diff(r.T_d, paper.T_D_DEM_S, ' s')}); h_bed = {r.h_bed:.4f} m vs "
                        f"{paper.H_BED_EXP_DRY_M} m ({_diff(r.h_bed, paper.H_BED_EXP_DRY_M, ' m')}).\n")
    return "\n".join(text)


def section_alpha_lambda(records, fits, fit_problem, csv_name="fits.csv"):
    """The alpha/lambda section and the rows of its per-record CSV (with each fit's whole message)."""
    text = ["## 3. alpha and lambda per c* (eq. (8) fits, Fig. 7/8)\n"]
    if fit_problem:
        text.append(f"**No fits: {fit_problem}.**\n")
    rows, csv_rows, notes = [], [], []
    for r in records:
        e = fits.get(r.case, {})
        fit, fit3 = e.get("fit") or {}, e.get("fit_sect3") or {}
        a_paper, a_src = _paper_alpha(r.cstar, r.blocked)
        if r.censored:
            a_src += " (ours: censored, partial fit)"
        lam_paper = paper.LAM_DRY if abs(r.cstar) < 1e-9 else None
        regime = (e.get("regime") or "n/a") + ("" if e.get("regime_sure") else
                                               " (alpha at its bound 1: not sure)" if _at_bound(fit) else
                                               " (not sure at ±2 se)")
        rows.append([r.case, f"{r.cstar:g}", pm(fit.get("alpha"), fit.get("alpha_se")), a_src,
                     _diff(fit.get("alpha"), a_paper), pm(fit.get("beta"), fit.get("beta_se")),
                     pm(fit.get("lam"), fit.get("lam_se")), pm(fit3.get("lam"), fit3.get("lam_se")),
                     num(lam_paper), _diff(fit.get("lam"), lam_paper), num(fit.get("rmse"), "{:.2g}"), regime,
                     "ok" if fit.get("success") else ("failed" if fit else "not fitted")])
        csv_rows.append([r.case, f"{r.cstar:g}", r.outcome, fit.get("alpha"), fit.get("alpha_se"), fit.get("beta"),
                         fit.get("beta_se"), fit.get("lam"), fit.get("lam_se"), fit3.get("lam"), fit3.get("lam_se"),
                         fit.get("rmse"), e.get("regime"), bool(e.get("regime_sure")), bool(fit.get("success")),
                         _fit_note(fit)])
        notes.append((r.case, _fit_note(fit)))
    if rows:
        text.append(table(["case", "c*", "alpha ours", "alpha paper", "diff", "beta* (t*)",
                            "lambda sect4", "lambda sect3", "lambda paper", "diff (sect4)",
                            "rmse (m)", "regime", "fit"], rows))
        text.append(grouped_notes(notes, f"What the fitter says about these fits (each fit's whole message: "
                                         f"[{csv_name}]({csv_name})):"))
    for r in records:
        check = fits.get(r.case, {}).get("paper_curve")
        if check:
            fit = fits[r.case].get("fit") or {}
            text.append(f"The paper's own c* = 0 curve (alpha = {paper.ALPHA_DRY}, lambda = {paper.LAM_DRY:g} on t*) "
                        f"against `{r.case}`: rmse {1e3 * check['sect4']['rmse']:.2f} mm with the Sect. 4 "
                        f"convention (beta* = {check['sect4']['beta']:.4g}), {1e3 * check['sect3']['rmse']:.2f} mm "
                        f"with Sect. 3 (beta* = {check['sect3']['beta']:.4g}); our fit: "
                        f"{num(fit.get('rmse') and 1e3 * fit['rmse'], '{:.2f}')} mm.\n")
    text.append(f"The paper prints alpha only at c* = 0 ({paper.ALPHA_DRY}) and at the blockage (about "
                f"{paper.ALPHA_BLOCKED:.2f}), lambda only at c* = 0 ({paper.LAM_DRY:g}, unit printed as '1/5', "
                "read as 1/s; a time scale is not "
                f"stated) and a jump of lambda at c* = {paper.CSTAR_LAMBDA_JUMP}; the other Fig. 8 values are not printed, "
                "so they are compared in Fig. 8 by eye only.\n")
    head = ["case", "cstar", "outcome", "alpha", "alpha_se", "beta_star", "beta_star_se", "lambda_sect4",
            "lambda_sect4_se", "lambda_sect3", "lambda_sect3_se", "rmse_m", "regime", "regime_sure", "success",
            "fitter_message"]
    return "\n".join(text), {csv_name: (head, csv_rows)}


def section_conventions():
    return "\n".join([
        "## 4. Conventions\n",
        "- h*(t) of the Fig. 7/8 fits = h_bed (1 - m(t)/m0) (m), the mass-equivalent height loss (m the mass "
        "in the silo, m0 at the opening, h_bed from meta.json): the observable the paper's Fig. 7 curves "
        "correspond to (the transition section 'Which observable' gives the evidence; "
        "`analysis/observables.py`). The free-surface loss h_bed - h(t) (h the free-surface height above "
        "the outlet) is the early-warning 'height' signal.",
        "- Full-record fits on t* = t/T, T = T_d (emptied), the first sample with at most 1 % of the "
        "spheres left (emptied with spheres stuck on the walls; later samples are not fitted, the free "
        "surface of a few stuck spheres being meaningless) or the simulated time sim_end_s (blocked); "
        "beta* is the dimensionless coefficient on [0, 1]; in seconds beta = beta*/T^(2 alpha) "
        "(fits.json `beta_per_s`).",
        "- Emptied records: h*(1) = h_bed fixed (eq. 15). Blocked records: the final loss is fitted. "
        "Censored records (still flowing at t_max, T_d > sim_end_s): fitted as partial records on "
        "t/sim_end_s, with h*(T_d) = h_bed and T_d >= sim_end_s fitted (fits.json `T_d_fit_s`); beta* "
        "is then on t/T_d_fit.",
        "- lambda: Sect. 4 convention beta = lambda^(1 - alpha) (column 'sect4', used in Fig. 8) "
        "and Sect. 3 convention beta = lambda^alpha ('sect3'). Near alpha = 1 the Sect. 4 lambda is "
        "nearly unidentifiable (its exponent vanishes), hence its large standard error.",
        "- Early-warning fits: in seconds, T and the final loss fitted; the fraction is of the "
        "initial mass discharged ('mass') or of T ('time'). The 'time' axis is retrospective: an "
        "operator does not know T in advance, so the table also gives the absolute window length; "
        "for a blocked case T is the simulated time, which ends when the scene has detected the "
        "blockage.\n"])


def _span(values, fmt="{:.2f}"):
    """'a-b' of the smallest and largest value ('a' when they print alike)."""
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def _table1_notes(rows):
    """What Table 1 lets us rebuild and what not, with the numbers computed in `rows`."""
    by = {r["material"]: r for r in rows}
    nat, wet, dry = by["natural wet"], by["wet"], by["dry"]
    cs_ratio = [r["paper"].sigma_cs / r["sigma_cs_H1"] for r in rows]
    plane = [r["sigma_1_plane"] / r["paper"].sigma_1 for r in rows]
    conical = [r["sigma_1_conical"] / r["paper"].sigma_1 for r in rows]
    ff = [r["ff_paper"] for r in rows]
    b_si = 100 * paper.B_OUTLET_M
    b_nat, b_wet = 100 * nat["b_crit_paper"], 100 * wet["b_crit_paper"]
    return "\n".join([
        "What is rebuilt and what is not:",
        "- gamma = rho_b g: rebuilt (the paper's unit 'kJ/m^3' is kN/m^3).",
        f"- sigma_cs = gamma b_si / H(theta): with H = 1 the table is matched within "
        f"{100 * max(abs(c - 1) for c in cs_ratio):.1f} % (paper/ours = {_span(cs_ratio, '{:.3f}')} for all three "
        f"rows, i.e. an H of about {1 / (sum(cs_ratio) / len(cs_ratio)):.3f} that the paper does not state).",
        "- sigma_1: the paper says it used Arnold & McLean's flow factor but prints neither the ff nor "
        "H(theta) nor which hopper form (plane or conical) it assumed. Enstad's closed form of the "
        "radial stress field (our reading of it, module analysis/silo_theory.py; not checked here against "
        f"a published worked example) gives {_span(plane)} of the table for a plane (wedge) hopper and "
        f"{_span(conical)} for a conical one; the table's ff = sigma_1/sigma_cs = {_span(ff)} cannot be "
        "rebuilt from the printed inputs.",
        "- sigma_cp (unconfined yield strength at the outlet): needs the flow function sigma_c(sigma_1) "
        f"of the peas, which the paper does not give. Fig. 2's c = {paper.C_NATURAL_PA / 1e3:g} / "
        f"{paper.C_MAX_PA / 1e3:g} kPa with phi = {paper.PHI_NATURAL_DEG} / {paper.PHI_WET_DEG} deg give a "
        f"Mohr-Coulomb strength of {nat['sigma_cp_mc'] / 1e3:.0f} / {wet['sigma_cp_mc'] / 1e3:.0f} kPa, against "
        f"the table's {nat['paper'].sigma_cp / 1e3:.3f} / {wet['paper'].sigma_cp / 1e3:.3f} kPa; the yield locus "
        f"through the steady-state circle (phi, delta, sigma_1) gives {nat['sigma_cp_tangent']:.0f} / "
        f"{wet['sigma_cp_tangent']:.0f} Pa. Neither reproduces the table.",
        "- b_crit: Fig. 4's text says all three stresses are proportional to b. Taken literally the "
        "lines never cross (B)." + (" " if nat["b_crit_prop"] is None and wet["b_crit_prop"] is None else
                                    " (B crosses here after all; see the table.) ")
        + f"With sigma_cp independent of b (A) they cross at {100 * nat['b_crit_const']:.2f} cm "
        f"({nat['paper'].moisture_pct} %) and {100 * wet['b_crit_const']:.2f} cm ({wet['paper'].moisture_pct} %) "
        f"against the paper's {b_nat:.2f} and {b_wet:.2f} cm; the verdict through b_si = {b_si:.2f} cm is "
        f"{'the same' if (nat['b_crit_const'] < paper.B_OUTLET_M) == (b_nat < b_si) and (wet['b_crit_const'] > paper.B_OUTLET_M) == (b_wet > b_si) else 'different'} "
        f"(mass flow at {nat['paper'].moisture_pct} %, arching at {wet['paper'].moisture_pct} %). To get the "
        "paper's numbers the flow function must be linear with the intercept and slope in the table above, "
        "which the paper does not state. Missing inputs: the flow function (sigma_c against sigma_1), "
        "H(theta), the flow factor or hopper form, and the shear-box area of Fig. 2.",
        f"- Text inconsistencies: Sect. 2 says b_crit > b_si at {nat['paper'].moisture_pct} % and b_crit < b_si "
        f"at {wet['paper'].moisture_pct} %; the printed numbers say the opposite ({b_nat:.2f} < {b_si:.2f} < "
        f"{b_wet:.2f} cm) and only the numbers fit the stated conclusion. It also says sigma_cs = 0 for the dry "
        f"peas, where Table 1 has sigma_cp = {dry['paper'].sigma_cp:g} (sigma_cs = "
        f"{dry['paper'].sigma_cs / 1e3:.3f} kPa).\n"])


def section_table1(rows):
    text = ["## 5. Table 1 and Fig. 4 recomputed (b_crit)\n",
            f"Geometry (Fig. 1): hopper half angle theta = {rows[0]['theta_deg']:.2f} deg from "
            f"(0.073 - 0.0425)/2 over 0.1 m; distance outlet-apex {100 * rows[0]['h_apex_m']:.2f} cm "
            "(paper h_si = 13.9 cm). g = 9.81 m/s^2.\n"]
    t = []
    for r in rows:
        p = r["paper"]
        t.append([p.material, f"{r['gamma'] / 1e3:.3f}", f"{p.gamma / 1e3:.2f}", _diff(r["gamma"] / 1e3, p.gamma / 1e3),
                  f"{r['sigma_cs_H1']:.0f}", f"{p.sigma_cs:.0f}", f"{p.sigma_cs / r['sigma_cs_H1']:.4f}",
                  f"{r['sigma_1_plane']:.0f} / {r['sigma_1_conical']:.0f}", f"{p.sigma_1:.0f}",
                  f"{r['ff_paper']:.3f}"])
    text.append(table(["material", "gamma ours (kN/m^3)", "gamma paper", "diff", "sigma_cs = gamma b_si (Pa)",
                        "sigma_cs paper", "paper/ours", "sigma_1 Enstad plane / conical (Pa)",
                        "sigma_1 paper", "ff = sigma_1/sigma_cs paper"], t))
    b = []
    for r in rows:
        if "b_crit_paper" not in r:
            continue
        p = r["paper"]
        c0, a = r["flow_function_implied"]
        b.append([f"{p.material} ({p.moisture_pct} %)", f"{100 * r['b_crit_const']:.2f}",
                  "no crossing" if r["b_crit_prop"] is None else f"{100 * r['b_crit_prop']:.2f}",
                  f"{100 * r['b_crit_paper']:.2f}", _diff(100 * r["b_crit_const"], 100 * r["b_crit_paper"], " cm"),
                  f"{c0:.0f} Pa + {a:.3f} sigma_1", f"{r['sigma_cp_mc'] / 1e3:.1f}", f"{r['sigma_cp_tangent']:.0f}",
                  f"{p.sigma_cp:.0f}"])
    text.append(table(["material", "b_crit A: sigma_cp const (cm)", "B: sigma_cp ∝ sigma_1", "b_crit paper (cm)",
                        "diff A", "flow function the paper's b_crit implies",
                        "sigma_c Mohr-Coulomb from Fig. 2 c, phi (kPa)",
                        "sigma_c of yield locus tangent at sigma_1 (Pa)", "sigma_cp paper (Pa)"], b))
    text.append(_table1_notes(rows))
    return "\n".join(text)


def section_fig5(summary):
    text = ["## 6. Fig. 5: wall normal stress (dry peas)\n", summary["formulas"] + "\n"]
    text.append(table(["quantity", "value"], summary["rows"]))
    return "\n".join(text)


def _first(ws, test):
    """'10 % (t <= 0.13 s)' for the first partial fit passing `test`, else 'never'."""
    w = next((w for w in ws if test(w)), None)
    if w is None:
        return "never"
    return f"{100 * w['fraction']:.0f} % (t <= {w.get('t_window_s', float('nan')):.3g} s)"


def _settled(ws, final):
    """First fraction from which every later partial fit gives `final`, sure at ±2 se."""
    for i, w in enumerate(ws):
        if all(x.get("regime") == final and x.get("regime_sure") for x in ws[i:]):
            return _first([w], lambda _: True)
    return "never"


EW_SIGNALS = (("height", "h*"), ("mass", "m0 - m"))
EW_BASES = ("mass", "time")


def section_early_warning(records, fits, csv_name="early_warning.csv", summary_csv="early_warning_summary.csv"):
    """The early-warning section (one-line summaries) and its two CSVs: every partial fit, and per record
    and signal/basis the first alarm and the part from which the whole-record regime is sure."""
    text = ["## 7. Early warning: fitting only the start of a record\n",
            "The height loss h* and the discharged mass m0 - m (the signal the paper's conclusion "
            "proposes for industry) over each record's first 10/25/50/100 % (by mass discharged, or "
            "by time against T), fitted with T and the final loss free; the regime is "
            "`fracosc.classify(alpha)`, 'sure' when alpha ± 2 se stay in one regime and alpha is not at its "
            "bound 1. An alpha at its bound is set by the constraint alpha <= 1, not by the data (the loss "
            "curve is straighter or more convex than eq. (8) can follow), so it is reported as 'mass flow "
            "(alpha at its bound: not sure)' and never counts as a sure mass-flow verdict. How well an arch "
            "is forecast from the first part of a record (alpha, beta*, the start-up delay and the rate, "
            "scored on held-out seeds) is in the transition study's forecast table.\n"]
    rows, summary, notes = [], [], []
    alarms, sure = {}, {}                   # (signal, basis): [case]
    for r in records:
        e = fits.get(r.case, {})
        ews = e.get("early_warning", [])
        for w in ews:
            rows.append([r.case, f"{r.cstar:g}", w.get("signal", "height"), w["basis"], w["fraction"],
                         w.get("n_points", 0), w.get("t_window_s"), w.get("alpha"), w.get("alpha_se"), w.get("T"),
                         w.get("regime"), bool(w.get("regime_sure")), bool(_at_bound(w)), _fit_note(w)])
            notes.append((f"{r.case} {w.get('signal', 'height')}/{w['basis']} {100 * w['fraction']:.0f} %",
                          _fit_note(w)))
        if not ews:
            continue
        fit = e.get("fit") or {}
        cells = [r.case, f"{r.cstar:g}", "blocked" if r.blocked else f"T_d {r.T_d_text}", e.get("regime"),
                 fit.get("alpha"), fit.get("alpha_se"), bool(_at_bound(fit))]
        for name, _ in EW_SIGNALS:
            for basis in EW_BASES:
                ws = [w for w in ews if w.get("signal", "height") == name and w["basis"] == basis]
                unreached = [w for w in ws if w.get("n_points", 0) == 0 and "never reaches" in (w.get("message") or "")]
                alarm = _first(ws, lambda w: w.get("regime") not in (None, "mass flow"))
                own = ws[-1].get("regime") if ws else None       # this signal's whole-record regime
                settled = _settled(ws, own) if own else "never"
                fragile = [f"{100 * w['fraction']:.0f} %" for w in ws if w.get("regime_fragile")]
                if alarm != "never":
                    alarms.setdefault((name, basis), []).append(r.case)
                if settled != "never":
                    sure.setdefault((name, basis), []).append(r.case)
                cells += [alarm, own, settled, " ".join(fragile),
                          f"{100 * unreached[0]['fraction']:.0f} %" if unreached else ""]
        summary.append(cells)
    if not rows:
        text.append("(no partial fits: no records or no fracosc.fit)\n")
        return "\n".join(text), {}
    n_rec = len(summary)
    ok = [row for row in rows if row[-1].startswith("ok")]
    regimes = collections.Counter(row[10] or "none" for row in ok)
    text.append(f"[{csv_name}]({csv_name}): {len(rows)} partial fits of {n_rec} record(s) (signals "
                + ", ".join(t for _, t in EW_SIGNALS) + "; bases " + ", ".join(EW_BASES) + "; parts "
                + ", ".join(f"{100 * f:.0f}" for f in sorted({row[4] for row in rows})) + " %), "
                f"{len(ok)} of them fitted: regime " + ", ".join(f"{k} {v}" for k, v in sorted(regimes.items()))
                + f"; sure at ±2 se: {sum(1 for row in ok if row[11])}, alpha at its bound 1: "
                f"{sum(1 for row in ok if row[12])}.\n")
    text.append(f"[{summary_csv}]({summary_csv}): per record and signal/basis, 'alarm' = the first partial fit "
                "whose regime is not mass flow and 'sure from' = the first part from which every longer part gives "
                "the whole-record regime of the same signal (its 100 % row), sure at ±2 se. Over the "
                f"{n_rec} record(s):\n")
    for name, label in EW_SIGNALS:
        for basis in EW_BASES:
            a, s = alarms.get((name, basis), []), sure.get((name, basis), [])
            text.append(f"- {label}, by {basis}: an alarm on {len(a)}" + (f" ({', '.join(a)})" if a else "")
                        + f", a sure whole-record regime on {len(s)}" + (f" ({', '.join(s)})" if s else "") + ".")
    text.append("")
    text.append(grouped_notes(notes, "What the fitter says about the partial fits:"))
    head = ["case", "cstar", "signal", "basis", "fraction", "points", "up_to_t_s", "alpha", "alpha_se", "T_fitted_s",
            "regime", "sure_2se", "alpha_at_bound", "fitter_message"]
    shead = ["case", "cstar", "outcome", "full_record_regime", "alpha", "alpha_se", "alpha_at_bound"]
    for name, _ in EW_SIGNALS:
        for basis in EW_BASES:
            shead += [f"{name}_by_{basis}_{x}" for x in ("alarm", "regime", "sure_from", "fragile_parts",
                                                        "never_discharged")]
    return "\n".join(text), {csv_name: (head, rows), summary_csv: (shead, summary)}


def _capillary(records):
    """The capillary block of the first wet record's inputs (the calibration of the run), or None."""
    for r in records:
        cap = (r.meta.get("inputs") or {}).get("capillary")
        if r.cstar > 0 and cap:
            return cap
    return None


def section_liquid_bridge(records, shear_summary):
    """The bridge law the records used, its force against separation, and the shear box."""
    out = ["## 7b. Liquid bridge and what c* means\n"]
    cap = _capillary(records)
    if cap is None:
        out.append("No wet record: no capillary law to report.\n")
    else:
        cal = cap.get("calibration", {})
        out.append(f"Wet law of the records: {cap.get('model')}. Calibration `{cal.get('name')}`: force factor "
                   f"K = {cal.get('bridge_force_factor')}, dimensionless suction u* = {cal.get('u_star')} "
                   f"(bridge volume {cal.get('Vb_m3')} m^3 at contact between two d63 spheres), surface tension "
                   f"and suction both scaled by c* K, so F(D; c*) = c* F(D; 1) at every separation D "
                   f"(Sect. 4). Tables checksum {cap.get('tables')}. Walls carry no bridge with this law; "
                   "phi_w(c*) of Table 1 (21 -> 18 deg) is the walls' only change with c*.\n")
    out.append("Force against separation of one bridge (two 7.1 mm spheres, gamma 0.0725 N/m, K = 1): "
               "`figures/fig_bridge_force.png` -- eq. (3)-(7) as printed (a constant 0.13 mN that never "
               "ruptures), corrected (constant volume, 1.35 mN at contact, rupture 1.0 mm), the Laplace-Young "
               "bridge at constant suction and YADE's laws as `yade_scripts/two_spheres.py` measured them "
               "(`results/bridge/two_spheres.json`): Scholtes 1.386 mN at contact, rupture at 0.34 mm; "
               "ViscElCap Willett_numeric 0 while touching, 1.36 mN just apart; hertz-adhesion 1.62 mN "
               "at contact only. Corrections C1-C5 are named in `analysis/bridge_model.py`.\n")
    if not shear_summary:
        out.append("No shear-box summary (`results/shear/summary.json`).\n")
        return "\n".join(out)
    rows = []
    for s in shear_summary.get("series", []):
        if "peak" not in s or not str(s.get("tag", "")).startswith("low"):
            continue
        cal = s.get("calibration") or {}
        law = (s.get("law") or cal.get("wet_law") or "") if s["cstar"] > 0 else "dry"
        p, q = s["peak"], s.get("residual", {})
        rows.append((s["tag"], f"{s['cstar']:g}", law, num(cal.get("bridge_force_factor") if s["cstar"] > 0 else None),
                     f"{p['phi_deg']:.1f} +- {p['phi_se_deg']:.1f}", f"{p['c_Pa'] / 1e3:.2f} +- {p['c_se_Pa'] / 1e3:.2f}",
                     f"{q['phi_deg']:.1f} +- {q['phi_se_deg']:.1f}" if q else "n/a",
                     f"{q['c_Pa'] / 1e3:.2f} +- {q['c_se_Pa'] / 1e3:.2f}" if q else "n/a"))
    out.append("Virtual direct shear at silo stresses (60 x 60 mm box, plate loads 0.5-1.5 kPa, "
               "`yade_scripts/shear_box.py`, Mohr-Coulomb by least squares over 3 loads, se from the fit "
               "with 1 dof: it ignores packing-to-packing scatter, which the dry series shows is about "
               "+-0.1 kPa in c). Target at c* = 1: phi 39.1 deg (Sect. 2) and c >= 0.115 kPa, the cohesion "
               "whose uniaxial strength is Table 1's sigma_cp = 0.484 kPa. The force factor K of the records was "
               "chosen by a criterion stated before these runs; `results/shear/README.md` says why it met it "
               "only nominally (one packing per load scatters c by about +-0.2 kPa).\n")
    out.append(table(["series", "c*", "law", "K", "peak phi (deg)", "peak c (kPa)", "residual phi (deg)",
                       "residual c (kPa)"], rows))
    return "\n".join(out)


def commands_section(recs, fits, dem):
    """Report section: the `fracosc fit` command that reproduces each Fig. 7 fit from the CLI."""
    rows = [(r.case, fitting.cli_command(r, dem)) for r in recs
            if (fits.get(r.case) or {}).get("fit", {}).get("success")]
    if not rows:
        return ""
    return ("## The fits from the command line\n\nEach record's eq. (8) fit above (sect4) is reproduced by "
            "`fracosc fit` given the same T, h_bed and final loss (its defaults fit T and take h_bed from "
            "the first sample, so a bare `fracosc fit record.csv` gives another fit):\n\n"
            + "\n".join(f"- `{case}`: `{cmd}`" for case, cmd in rows) + "\n")


def csv_text(header, rows):
    """CSV text of `header` and `rows` (None as an empty cell, floats as printed by repr)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([["" if c is None else c for c in row] for row in rows])
    return buf.getvalue()


def _link(target, start):
    """A markdown link to `target` relative to the folder `start`."""
    rel = os.path.relpath(Path(target), Path(start)).replace(os.sep, "/")
    return f"[{rel}]({rel})"


def sweep_report(*, dem_dir, records, refused, missing, fits, fit_problem, table1_rows, fig5_summary, code_sha,
                 problems=(), shear_summary=None, snapshots_section=None, extra_sections=(), index_path=None,
                 here=None):
    """The sweep study's report (markdown) and its CSVs {name: (header, rows)}: sections 1-7c and
    `extra_sections`, the per-record tables that would repeat a line per record in CSV."""
    synthetic = [r.case for r in records if r.meta.get("synthetic")]
    alpha_text, alpha_csv = section_alpha_lambda(records, fits, fit_problem)
    ew_text, ew_csv = section_early_warning(records, fits)
    back = f" Index of every study: {_link(index_path, here)}." if index_path and here else ""
    parts = ["# The c* sweep against the paper: records, Figs. 4-8, Table 1, early warning\n",
             f"Generated by `python3 -m analysis` from the records under {dem_dir} (sha256 of the analysis/ "
             f"and fracosc/ sources: {code_sha}). Paper values come from `analysis/paper.py`, each with its "
             f"section.{back}\n",
             section_records(records, refused, missing, synthetic, problems),
             section_hbed_T(records, fits),
             alpha_text,
             section_conventions(),
             section_table1(table1_rows),
             section_fig5(fig5_summary),
             ew_text,
             section_liquid_bridge(records, shear_summary),
             snapshots_section or "## 7c. Snapshots\n\n(not drawn)\n",
             *[x for x in extra_sections if x]]
    return "\n".join(parts), {**alpha_csv, **ew_csv}
