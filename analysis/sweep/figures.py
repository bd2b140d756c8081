"""Figs. 4-8 of the paper redone from our records and fits, plus the early-warning figure.

Every function returns the list of files it wrote (PNG and PDF, written to a
temporary name first, then renamed).
"""
import json
import math
from pathlib import Path

import numpy as np

from ..alpha import fitting
from ..alpha.fitting import lam_identified  # noqa: F401  (a fit's property; computed in alpha/fitting.py)
from ..core import paper, silo_theory
from ..core.figure import note, plt, save_figure
from ..core.text import SIG3, pm
from ..core.records import YADE_SCRIPTS  # noqa: F401  (the records reader puts yade_scripts/ on sys.path)
from . import bridge_force
from .compute import record_for

import capillary  # noqa: E402  (yade_scripts/: the scene's Laplace-Young bridge at constant suction)
import capillary_tables  # noqa: E402
import params  # noqa: E402

REGIME_MARKERS = {"mass flow": "o", "irregular flow": "s", "blocked": "X", None: "."}


REGIME_COLORS = {"mass flow": "#d9f2d9", "irregular flow": "#fff2cc", "blocked": "#f8d7d7"}


def regime_bands(fracosc, n=2000):
    """[(alpha_lo, alpha_hi, regime)] of fracosc.classify, found by scanning alpha in (0, 1]."""
    alphas = np.linspace(1.0 / n, 1.0, n)
    regimes = [fitting.classify(fracosc, a) for a in alphas]
    bands, start = [], 0
    for i in range(1, n + 1):
        if i == n or regimes[i] != regimes[start]:
            bands.append((0.0 if start == 0 else alphas[start], alphas[i - 1], regimes[start]))
            start = i
    return bands


def shade_regimes(ax, fracosc):
    """Colour the alpha axis of `ax` by fracosc's regimes (nothing without fracosc)."""
    if fracosc is None:
        return
    for lo, hi, regime in regime_bands(fracosc):
        ax.axhspan(lo, hi, color=REGIME_COLORS.get(regime, "0.95"), zorder=0, lw=0)
        ax.text(1.0, (lo + hi) / 2, f" {regime}", transform=ax.get_yaxis_transform(), fontsize=7,
                va="center", ha="left", color="0.35")


def record_label(record):
    """Legend label of a record: DEM, or loudly SYNTHETIC for test records."""
    if record.meta.get("synthetic"):
        return f"SYNTHETIC {record.case} (not DEM)"
    return f"DEM {record.case}"


def fig4_bcrit(rows, figures_dir):
    """Fig. 4: sigma_1, sigma_cs, sigma_cp against the local outlet width b."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8), sharey=True)
    wet_rows = [r for r in rows if r["paper"].sigma_cp > 0]
    b = np.linspace(0, 0.08, 200)
    b_si = paper.B_OUTLET_M
    for ax, r in zip(axes, wet_rows):
        p = r["paper"]
        ax.plot(b * 100, p.sigma_1 * b / b_si / 1e3, "k-", label=r"$\sigma_1$ (Table 1, $\propto b$)")
        ax.plot(b * 100, p.sigma_cs * b / b_si / 1e3, "b-", label=r"$\sigma_{cs}$ (Table 1, $\propto b$)")
        ax.plot(b * 100, np.full_like(b, p.sigma_cp / 1e3), "r--",
                label=r"$\sigma_{cp}$ constant (assumption A)")
        ax.plot(b * 100, p.sigma_cp * b / b_si / 1e3, "r:",
                label=r"$\sigma_{cp}\propto\sigma_1$ (B: no crossing)")
        c0, a = r["flow_function_implied"]
        ax.plot(b * 100, (c0 + a * p.sigma_1 * b / b_si) / 1e3, "m-.",
                label=rf"$\sigma_{{cp}}$ = {c0:.0f} Pa + {a:.2f} $\sigma_1$ (implied by paper)")
        ax.axvline(b_si * 100, color="0.5", lw=0.8)
        ax.text(b_si * 100, 1.27, rf" $b_{{si}}$ = {100 * b_si:.2f} cm", color="0.3", fontsize=8,
                va="top", ha="left", zorder=5)
        ax.axvline(r["b_crit_paper"] * 100, color="m", lw=0.8, ls=":")
        ax.plot([r["b_crit_const"] * 100], [p.sigma_cp / 1e3], "ro")
        ax.text(0.98, 0.03, f"{p.material}, w = {p.moisture_pct:.2f} %\nb_crit: paper "
                f"{r['b_crit_paper'] * 100:.2f} cm (dotted), A {r['b_crit_const'] * 100:.2f} cm (dot)",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
        ax.set_xlabel("local outlet width b (cm)")
        ax.set_xlim(0, 8)
        ax.set_ylim(0, 1.3)
        # below the axes: inside, the legend hid the b_si label and the lines' upper-left part
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    axes[0].set_ylabel("stress (kPa)")
    tan_t = math.tan(math.radians(silo_theory.Geometry().theta_deg))
    for ax in axes:   # b = 2 h tan(theta): the paper's distance h to the virtual apex
        top = ax.secondary_xaxis("top", functions=(lambda b_cm: b_cm / (2 * tan_t),
                                                   lambda h_cm: h_cm * 2 * tan_t))
        top.set_xlabel("distance to the virtual hopper apex h (cm)", fontsize=8)
    fig.suptitle("Fig. 4 redone: critical outlet b_crit from Table 1 (sigma_cp(b) is not given by the paper)",
                 fontsize=10)
    fig.tight_layout()
    return save_figure(fig, figures_dir, "fig4_bcrit")


def fig5_wall_stress(dry, figures_dir):
    """Fig. 5: wall normal stress along the height, DEM (if recorded) and theory, dry peas."""
    row = paper.table1_row("dry")
    geom = silo_theory.geometry_from_meta(dry.meta) if dry is not None else silo_theory.Geometry()
    h_bed = dry.h_bed if dry is not None else paper.H_BED_DEM_DRY_M
    fig, ax = plt.subplots(figsize=(5.5, 6))
    for hopper, style in ((geom.hopper, "k-"), ({"pyramid": "wedge", "wedge": "pyramid"}[geom.hopper], "k--")):
        g = silo_theory.Geometry(hopper, geom.b_outlet, geom.w_section, geom.h_hopper)
        prof = silo_theory.wall_stress_profile(g, h_bed, row.rho_b, row.phi_deg, row.delta_deg, row.phi_w_deg)
        ax.plot(prof.sigma_n, prof.z, style, lw=1.5 if style == "k-" else 1,
                label=f"theory, {hopper} hopper (K = {prof.K:.2f}, K_h = {prof.K_h:.2f})")
    if dry is not None and dry.wall_stress is not None:
        window = dry.meta.get("wall_stress_window_s")
        when = f", t = {window[0]:g}-{window[1]:g} s" if isinstance(window, list) and len(window) == 2 else ""
        ax.plot(dry.wall_stress.sigma_n, dry.wall_stress.z, "ro", ms=4, label=record_label(dry) + when)
    else:
        why = dry.wall_stress_problem if dry is not None and dry.wall_stress_problem else \
            "no DEM wall-stress record" + ("" if dry is not None else " (no c* = 0 record)")
        ax.text(0.97, 0.80, why, transform=ax.transAxes, ha="right", va="top", fontsize=8,
                color="r", wrap=True)
    ax.axhline(geom.h_hopper, color="0.5", lw=0.8, ls=":")
    ax.text(0.0, geom.h_hopper, " transition", ha="left", va="bottom",
            fontsize=8, color="0.4")
    ax.set_ylim(-0.01, 1.1 * h_bed)
    ax.set_xlabel(r"wall normal stress $\sigma_n$ (Pa)")
    ax.set_ylabel("height above the outlet z (m)")
    ax.set_title(f"Fig. 5 redone: dry peas, h_bed = {h_bed:.3f} m\n"
                 f"Janssen above, hopper slice + switch below (Table 1 dry row)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return save_figure(fig, figures_dir, "fig5_wall_stress")


def fig6_dry_discharge(dry, figures_dir):
    """Fig. 6: dry DEM discharge h(t) against the experiment's h_bed and T_d."""
    fig, ax = plt.subplots(figsize=(6, 4))
    if dry is not None:
        ax.plot(dry.t, dry.h, "b.-", ms=3, label=record_label(dry))
        if dry.T_d is not None:
            ax.axvline(dry.T_d, color="b", ls=":", lw=1)
            ax.text(dry.T_d, paper.H_BED_EXP_DRY_M * 0.5, f"our T_d = {dry.T_d:.2f} s ",
                    color="b", fontsize=8, ha="right")
    else:
        note(ax, "no DEM record for c* = 0")
    ax.errorbar([0, paper.T_D_EXP_S], [paper.H_BED_EXP_DRY_M, 0], xerr=[[0, paper.T_D_EXP_ERR_S]] * 2,
                fmt="ks", capsize=4, label=f"experiment: h_bed = {paper.H_BED_EXP_DRY_M} m, "
                                           f"T_d = {paper.T_D_EXP_S} ± {paper.T_D_EXP_ERR_S} s")
    ax.errorbar([0, paper.T_D_DEM_S], [paper.H_BED_DEM_DRY_M, 0], xerr=[[0, 0.04]] * 2, fmt="g^",
                capsize=4, label=f"paper's DEM: h_bed = {paper.H_BED_DEM_DRY_M} m, T_d = {paper.T_D_DEM_S} s")
    ax.set_xlabel("time from opening t (s)")
    ax.set_ylabel("bed height above the outlet h (m)")
    ax.set_title("Fig. 6 redone: dry peas (the paper publishes only h_bed and T_d\n"
                 "of the experiment, not its h(t))", fontsize=9)
    ax.set_ylim(bottom=-0.005)
    ax.set_xlim(left=-0.02)
    ax.legend(fontsize=7)
    return save_figure(fig, figures_dir, "fig6_dry_discharge")


def _model_curve(fracosc, fit):
    t, h = fracosc.solve(fit["alpha"], fit["beta"], N=400, T=fit.get("T") or 1.0,
                         h_end=fit["h_end"])
    return t, h


def _lam_text(fit):
    """lambda ± se for Fig. 7, or why it is not given."""
    good, why = lam_identified(fit)
    return pm(fit.get("lam"), fit.get("lam_se"), SIG3) if good else f"not identified ({why})"


def short_fit_failure(message, width=36, lead=""):
    """A failed fit's reason in a few words for a figure panel (the report's CSV holds the whole message):
    'eq. (8) does not describe this record' with its residual/noise ratio, else the first clause that is not
    the optimiser's termination text, wrapped to `width` characters."""
    import re
    import textwrap
    message = message or "failed"
    ratio = re.search(r"residuals are ([\d.]+) x the noise", message)
    if "does not describe" in message:
        text = "eq. (8) does not describe this record" + (f" (residuals {ratio.group(1)} x the noise)" if ratio else "")
    else:
        clauses = [c for c in message.split("; ") if c and "termination condition" not in c]
        text = clauses[0] if clauses else message
    return "\n".join(textwrap.wrap(lead + text, width)[:3])


def fig7_fits(records, fits, fracosc, figures_dir):
    """Fig. 7: h*(t*) for c* = 0, 0.1, 0.25, 1 with the eq. (8) fit; four panels sharing their axes (one
    axis label for the column and the row), sized to be read at half a page width."""
    fig, axes = plt.subplots(2, 2, figsize=(6.4, 5.4), sharex=True, sharey=True, layout="constrained")
    for ax, cstar, letter in zip(axes.flat, paper.FIG7_CSTARS, "abcd"):
        record = record_for(records, cstar)
        ax.set_title(f"({letter}) c* = {cstar:g}; paper: T = {paper.T_TOTAL_S[cstar]:.2f} s", fontsize=9)
        ax.tick_params(labelsize=8)
        if record is None:
            note(ax, f"no DEM record for c* = {cstar:g}")
            continue
        entry = fits.get(record.case, {})
        t_obs, h_obs = fitting.discharge_window(record)      # the observable the paper's curves are
        ax.plot(t_obs / record.T, h_obs, "k.", ms=2, label="DEM")
        fit = entry.get("fit")
        if record.blocked:
            text = f"T = {record.T:.2f} s (blocked: sim. time)"
        elif record.censored:
            text = (f"T = {record.T:.2f} s (sim. time; still flowing,\nT_d {record.T_d_text}, censored"
                    + (f"; partial fit\nT_d = {entry['T_d_fit_s']:.3g} s)" if entry.get("T_d_fit_s") else ")"))
        elif record.residue:
            text = f"T = {record.T:.2f} s (<= 1 % left;\nT_d = {record.T_d:.2f} s)"
        else:
            text = f"T = T_d = {record.T:.2f} s"
        if fit and fit.get("success") and fracosc is not None:
            t, h = _model_curve(fracosc, fit)
            ax.plot(t, h, "r-", lw=1.2, label="eq. (8) fit")
            for convention, style in (("sect4", "g--"), ("sect3", "m:")):
                check = (entry.get("paper_curve") or {}).get(convention)
                if check:
                    tp, hp = fracosc.solve(paper.ALPHA_DRY, check["beta"], N=400, T=1.0, h_end=record.h_bed)
                    ax.plot(tp, hp, style, lw=1, label=f"paper's curve ({convention})")
            text += (f"\nalpha = {pm(fit['alpha'], fit.get('alpha_se'), SIG3)}"
                     f"\nlambda ({fit.get('convention')}) = {_lam_text(fit)}"
                     f"\nregime: {entry.get('regime')}")
            if not record.emptied:
                gone = 100 * record.discharged_fraction
                text += f"\n{gone:.1f} % of the mass discharged ({100 - gone:.1f} % left)"
        elif fit:
            text += "\n" + short_fit_failure(fit.get("message"), lead="no eq. (8) curve: ")
        else:
            text += "\nno fit (fracosc.fit unavailable)"
        # an arched or censored record rises early and flattens: its text goes below the plateau
        where = (0.03, 0.97) if record.emptied else (0.25, 0.5)
        ax.text(*where, text, transform=ax.transAxes, va="top", fontsize=7,
                bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "none", "pad": 1.5})
        ax.legend(fontsize=7, loc="lower right", handlelength=1.5, borderaxespad=0.3)
        ax.set_xlim(0, 1.02)
    fig.supxlabel("t* = t / T (-)", fontsize=9)
    fig.supylabel("h* = h_bed (1 - m/m0) (m)", fontsize=9)
    fig.suptitle("Fig. 7 redone: mass-equivalent height loss h* over t*, with eq. (8)", fontsize=10)
    return save_figure(fig, figures_dir, "fig7_height_loss")


OUTCOME_MARKERS = {"emptied": "o", "censored": "D", "blocked": "X"}
OUTCOME_LABELS = {"emptied": "emptied", "censored": "still flowing at t_max (censored)",
                  "blocked": "blocked"}


def outcome_kind(record):
    """'emptied', 'censored' or 'blocked'."""
    return "blocked" if record.blocked else ("censored" if record.censored else "emptied")


def fig8_params(records, fits, figures_dir, fracosc=None):
    """Fig. 8: alpha(c*) and lambda(c*) with the fits' standard errors and the paper's marks.
    lambda is drawn only where it is identified (`lam_identified`); the figure names the others."""
    fig, (ax_a, ax_l) = plt.subplots(1, 2, figsize=(10, 4.3))
    pts = []
    for record in records:
        fit = fits.get(record.case, {}).get("fit") or {}
        if fit.get("success") and fit.get("alpha") is not None:
            pts.append((record, fit))
    not_identified = {}                      # convention: [(c*, reason)]
    lams = []
    for kind in ("emptied", "censored", "blocked"):
        sel = [(r, f) for r, f in pts if outcome_kind(r) == kind]
        if not sel:
            continue
        marker, label = OUTCOME_MARKERS[kind], f"our fit ({OUTCOME_LABELS[kind]})"
        ax_a.errorbar([r.cstar for r, _ in sel], [f["alpha"] for _, f in sel],
                      yerr=[f.get("alpha_se") or 0 for _, f in sel], fmt=marker, color="b", capsize=3,
                      label=label)
        for key, color, mfc, conv_label in (("fit", "b", None, "Sect. 4"),
                                            ("fit_sect3", "g", "none", "Sect. 3 (beta = lambda^alpha)")):
            ok = []
            for r, _ in sel:
                f = fits.get(r.case, {}).get(key) or {}
                good, why = lam_identified(f)
                if good:
                    ok.append((r.cstar, f["lam"], f["lam_se"]))
                else:
                    not_identified.setdefault(conv_label.split(" (")[0], []).append((r.cstar, why))
            if ok:
                c, lam, se = zip(*ok)
                lams += list(lam)
                ax_l.errorbar(c, lam, yerr=se, fmt=marker, color=color, mfc=mfc, capsize=3,
                              label=f"{label}, lambda by {conv_label}")
    whole_mass = [(r.cstar, w["alpha"], w.get("alpha_se") or 0) for r in records
                  for w in fits.get(r.case, {}).get("early_warning", [])
                  if w.get("signal") == "mass" and w["basis"] == "time" and w["fraction"] == 1.0
                  and w.get("success") and w.get("alpha") is not None]
    if whole_mass:
        cm, am, em = zip(*whole_mass)
        ax_a.errorbar(cm, am, yerr=em, fmt="s", mfc="none", color="g", capsize=3,
                      label="fit of the discharged mass m0 - m (T free)")
    ax_a.plot([0], [paper.ALPHA_DRY], "r*", ms=12, label=f"paper: alpha = {paper.ALPHA_DRY} at c* = 0")
    ax_a.axhline(paper.ALPHA_BLOCKED, color="r", ls="--", lw=1,
                 label=f"paper: blockage at alpha = {paper.ALPHA_BLOCKED}")
    ax_l.plot([0], [paper.LAM_DRY], "r*", ms=12, label=f"paper: lambda = {paper.LAM_DRY:g} at c* = 0")
    ax_l.axvline(paper.CSTAR_LAMBDA_JUMP, color="r", ls=":", lw=1,
                 label=f"paper: lambda jumps at c* = {paper.CSTAR_LAMBDA_JUMP}")
    positive = [v for v in lams + [paper.LAM_DRY] if v > 0]
    if positive and max(positive) / min(positive) > 50:
        ax_l.set_yscale("log")
    if not pts:
        note(ax_a, "no fitted DEM record")
        note(ax_l, "no fitted DEM record")
    elif not_identified:
        lines = ["lambda NOT identified, so not drawn, for" + (" any of our fits:" if not lams else ":")]
        for conv, items in sorted(not_identified.items()):
            lines.append(f"  {conv}: c* = " + ", ".join(f"{c:g}" for c, _ in sorted(items)))
        lines += ["(no value, infinite standard error, standard error >= lambda,",
                  "or beta at a bound of the fit; values in the report)"]
        # inside the axes when nothing is drawn, else below them (where it hides no point)
        ax_l.text(0.03 if not lams else 0.0, 0.5 if not lams else -0.2, "\n".join(lines),
                  transform=ax_l.transAxes, fontsize=7.5, va="center" if not lams else "top",
                  ha="left", color="0.2", bbox={"facecolor": "white", "alpha": 0.9, "edgecolor": "0.6"})
    conv = next((fits[r.case]["fit"].get("convention") for r in records
                 if (fits.get(r.case, {}).get("fit") or {}).get("convention")), "sect4")
    ax_a.set_xlabel("dimensionless capillary cohesion c* (-)")
    ax_a.set_ylabel("fractional order alpha (-); filled: fit of h* on t*")
    ax_l.set_xlabel("dimensionless capillary cohesion c* (-)")
    ax_l.set_ylabel(f"lambda on t* (-); filled: {conv}, open: sect3")
    ax_a.set_xlim(-0.05, 1.05)
    ax_a.set_ylim(0, 1.05)
    shade_regimes(ax_a, fracosc)
    ax_l.set_xlim(-0.05, 1.05)
    ax_a.legend(fontsize=7)
    if lams:                    # head room for the legend above the points
        lo, hi = ax_l.get_ylim()
        ax_l.set_ylim(lo, hi * (hi / lo) ** 0.45 if ax_l.get_yscale() == "log" else hi + 0.45 * (hi - lo))
    ax_l.legend(fontsize=7, loc="upper left")
    ax_a.set_title("(a) alpha(c*)", fontsize=9)
    ax_l.set_title("(b) lambda(c*) where identified, error bars: fit standard errors", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, figures_dir, "fig8_alpha_lambda")


def cstar_colors(records):
    """{c*: colour}: the turbo map sampled evenly over the distinct c* values in order (not by
    value, so close c* stay apart), so every c* has its own colour however many there are."""
    values = sorted({r.cstar for r in records})
    cmap = plt.get_cmap("turbo")
    if len(values) == 1:
        return {values[0]: cmap(0.05)}
    return {c: cmap(0.05 + 0.9 * i / (len(values) - 1)) for i, c in enumerate(values)}


def fig_early_warning(records, fits, figures_dir, fracosc=None):
    """Early warning: alpha and regime of partial-record fits against the fraction fitted;
    rows: the fitted signal (h*, discharged mass), columns: by mass discharged, by time."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), sharey=True, sharex=True)
    colors = cstar_colors(records)
    any_point = False
    legend_items = {}
    for row_axes, name in zip(axes, ("height", "mass")):
        for ax, basis in zip(row_axes, ("mass", "time")):
            for record in records:
                rows = [r for r in fits.get(record.case, {}).get("early_warning", [])
                        if r.get("signal", "height") == name and r["basis"] == basis
                        and r.get("success") and r.get("alpha") is not None]
                if not rows:
                    continue
                any_point = True
                color = colors[record.cstar]
                kind = outcome_kind(record)
                # the whole record of a case that never emptied is drawn at the fraction of the
                # mass it actually discharged, open, and labelled: not at "100 % discharged"
                x = [100 * (record.discharged_fraction if basis == "mass" and r["fraction"] >= 1.0
                            and kind != "emptied" else r["fraction"]) for r in rows]
                y = [r["alpha"] for r in rows]
                label = f"c* = {record.cstar:g}" + ("" if kind == "emptied" else
                                                    " (arched)" if kind == "blocked" else " (t_max, flowing)")
                line, = ax.plot(x, y, "-" if kind == "emptied" else "--", color=color, lw=1.2)
                legend_items.setdefault(label, line)
                for xi, yi, r in zip(x, y, rows):
                    whole_unfinished = kind != "emptied" and r["fraction"] >= 1.0
                    ax.errorbar([xi], [yi], yerr=[r.get("alpha_se") or 0], color=color, capsize=2,
                                marker=REGIME_MARKERS.get(r.get("regime"), "."), ms=8,
                                mec=color if whole_unfinished else "k",
                                mfc="none" if whole_unfinished else color,
                                mew=1.5 if whole_unfinished else 1.0, elinewidth=0.8, alpha=0.9)
                    if whole_unfinished and basis == "mass" and xi < 90:   # legend names the rest
                        ax.annotate("arched" if kind == "blocked" else "t_max", (xi, yi), xytext=(4, 4),
                                    textcoords="offset points", fontsize=6, color=color)
            ax.axhline(paper.ALPHA_BLOCKED, color="r", ls="--", lw=1)
            if fracosc is not None:
                for lo, hi, regime in regime_bands(fracosc):
                    ax.axhspan(lo, hi, color=REGIME_COLORS.get(regime, "0.95"), zorder=0, lw=0)
            signal_text = "h* = h_bed - h" if name == "height" else "discharged mass m0 - m"
            ax.set_title(f"fit of {signal_text}, by {basis}", fontsize=9)
            ax.set_xlim(0, 105)
        row_axes[0].set_ylabel("alpha of the partial fit (-)")
    axes[0][0].set_ylim(0, 1.05)
    for ax in axes[1]:
        ax.set_xlabel("first part of the record fitted (% of mass discharged | % of T)")
    axes[1][0].set_xlabel("first part fitted (% of the initial mass discharged)")
    axes[1][1].set_xlabel("first part fitted (% of T)")
    handles = [plt.Line2D([], [], ls="", marker=m, color="k", label=str(k))
               for k, m in REGIME_MARKERS.items() if k]
    handles.append(plt.Line2D([], [], ls="--", marker="o", mfc="none", color="0.3",
                              label="whole record of a case that\nnever emptied, at the mass\nit discharged"))
    if any_point:
        fig.legend(list(legend_items.values()), list(legend_items.keys()), fontsize=7,
                   loc="upper left", bbox_to_anchor=(1.0, 0.93), title="c* (colour)", title_fontsize=8)
        axes[1][0].legend(handles=handles, fontsize=7, loc="lower left", title="fracosc.classify")
        if fracosc is not None:
            for lo, hi, regime in regime_bands(fracosc):
                axes[0][1].text(1.0, (lo + hi) / 2, f" {regime}", transform=axes[0][1].get_yaxis_transform(),
                                fontsize=7, va="center", ha="left", color="0.35")
    else:
        for ax in axes.flat:
            note(ax, "no partial fits (no records or no fracosc.fit)")
    fig.suptitle(f"Early warning: alpha of partial records (red: paper's blockage alpha = {paper.ALPHA_BLOCKED:.2f}; "
                 "missing points: the record never got that far or the fit failed)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, figures_dir, "early_warning")


BRIDGE_JSON = Path(__file__).resolve().parents[2] / "results" / "bridge" / "two_spheres.json"


def fig_bridge_force(figures_dir, yade_json=BRIDGE_JSON):
    """Force against separation of one liquid bridge: eq. (3)-(7) as printed and
    corrected, Laplace-Young at the scene's suction, and YADE's laws as two_spheres.py measured
    them (results/bridge/two_spheres.json)."""
    fig = force_separation_figure(yade_json=str(yade_json) if Path(yade_json).is_file() else None)
    return save_figure(fig, figures_dir, "fig_bridge_force")


def force_separation_figure(yade_json=None, volume=1.0e-9, radius=None, gamma=None, u_star=None):
    """Force against gap: printed eq. (3)-(7), corrected, Laplace-Young at constant suction, YADE.

    yade_json: output of yade_scripts/two_spheres.py (e.g. results/bridge/two_spheres.json); its
    radius and gamma are used when given. Returns the matplotlib figure unsaved."""
    data = None
    if yade_json is not None:
        with open(yade_json) as fh:
            data = json.load(fh)
    radius = radius or (data["radius_m"] if data else params.D63_M / 2)
    gamma = gamma or (data["gamma_N_m"] * data["force_factor"] if data else params.GAMMA)
    if u_star is None:
        u_star = data["laws"]["scholtes"]["u_star"] if data and "scholtes" in data["laws"] else capillary.U_STAR_VB_1E9
    gaps = np.linspace(0.0, 1.3e-3, 400)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    mn = 1e3
    printed = [bridge_force.printed_model(g, volume, radius, radius, gamma)["force_N"] for g in gaps]
    corrected = [bridge_force.corrected_model(g, volume, radius, radius, gamma)["force_N"] for g in gaps]
    branch = capillary_tables.stable_branch(1.0, u_star)
    ly = []
    for g in gaps:
        b = capillary_tables.bridge_at_gap(1.0, u_star, g / radius, branch)
        ly.append(0.0 if b is None else b["F"] * 2 * math.pi * gamma * radius)
    ax.plot(gaps * 1e3, np.array(printed) * mn, "k:", label="eq. (3)-(7) as printed")
    ax.plot(gaps * 1e3, np.array(corrected) * mn, "k-", label="eq. (3)-(7) corrected (C1-C5), const. V")
    ax.plot(gaps * 1e3, np.array(ly) * mn, "C0--", label=f"Laplace-Young, const. suction u*={u_star:g}")
    ax.axhline(bridge_force.fisher_force(radius, gamma) * mn, color="0.6", lw=0.8, label=r"Fisher $2\pi R\gamma$")
    styles = {"scholtes": ("C0", "o", "YADE Scholtès (tables)"), "viscel": ("C3", "s", "YADE ViscElCap Willett_numeric"),
              "hertz-adhesion": ("C2", "^", "YADE Hertz + adhesion"),
              "viscel-cap": ("C4", "D", "YADE ViscElCap (viscel-cap)")}
    if data:
        for law, info in data["laws"].items():
            if law not in styles:        # the sphere-wall geometry ('wall') is not a two-sphere force
                continue
            pts = [p for p in info["points"] if p["gap_m"] >= 0]
            col, mk, lab = styles[law]
            ax.plot([p["gap_m"] * 1e3 for p in pts], [p["f_attr_N"] * mn for p in pts], mk, color=col,
                    mfc="none", label=lab)
    ax.set_xlabel("gap between surfaces (mm)")
    ax.set_ylabel("attractive bridge force (mN)")
    ax.set_title(f"two spheres R = {radius * 1e3:.2f} mm, gamma = {gamma:g} N/m, V = {volume:.2g} m$^3$",
                 fontsize=9)
    ax.set_ylim(bottom=-0.05 * bridge_force.fisher_force(radius, gamma) * mn)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
