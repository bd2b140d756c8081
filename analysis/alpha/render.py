"""The observables' report section and figure (alpha and beta* per observable and window), drawn
from the summary's 'observables' block alone."""
import math
import textwrap

import matplotlib.ticker
import numpy as np

from ..core.figure import note, plt, save_figure
from ..core.text import table
from .observable import OBSERVABLE_TEXT, OBSERVABLES
from .observables import WINDOW_TEXT, WINDOWS


def _spread(s, fmt="{:.3f}"):
    if not s or not s.get("n"):
        return "-"
    return fmt.format(s["median"]) + ("" if s["n"] == 1 else f" ({fmt.format(s['min'])}-{fmt.format(s['max'])})")


def report_section(block):
    """Markdown of the summary's 'observables' block: which observable the paper meant, alpha and
    beta* per observable and window per (K, c*) cell, and the rank-correlation sentence."""
    if not block:
        return []
    out = ["## Which observable: alpha and beta* per observable and window\n",
           "Observables (`analysis/observables.py`, also `fracosc fit --observable`): "
           + "; ".join(f"'{n}' = {t}" for n, t in block["observables"].items())
           + ". Windows: " + "; ".join(f"'{n}' = {t}" for n, t in block["windows"].items()) + ".\n"]
    pm = block.get("paper_match")
    if pm:
        out.append(f"**Which observable the paper's Fig. 7 curves are.** {pm['sentence']}\n")
    out.append(f"**Does alpha or beta* carry a cohesion signal?** {block['sentence']}\n")
    rows = []
    for c in block["cells"]:
        row = ["dry" if c["K"] is None else f"{c['K']:g}", f"{c['cstar']:g}", f"{c['cK']:g}", c["n"]]
        for name in OBSERVABLES:
            for w in WINDOWS:
                x = c["observables"][name][w]
                row.append(f"{_spread(x['alpha'])}" + (f" [{x['n_at_bound']}/{x['n_fitted']} at 1]"
                                                       if x["n_at_bound"] else "")
                           + f"; {_spread(x['beta'], '{:.3g}')}")
        rows.append(row)
    head = ["K", "c*", "c*K", "seeds"] + [f"{n}, {w}: alpha; beta*" for n in OBSERVABLES for w in WINDOWS]
    out.append(table(head, rows) if rows else "(no record)\n")
    out.append("Per cell: median (min-max over the seeds with a fit); '[k/n at 1]': k of the n fits have alpha at "
               "its bound 1. Arched and censored records are fitted as partial records (beta* on t/T_fit). Each "
               "record's alpha and beta* with the fitter's standard errors and ~95 % intervals: the summary's "
               "`observables.records`. Figure: `figures/fig_alpha_beta_observables.png`.\n")
    return out


#: beta*'s upper bound in the fit (fracosc/fitting.py BETA_MAX); its lower bound is 0
BETA_BOUND = 1e4
#: a beta* below this sits at its lower bound 0 (the fit drove it there)
BETA_FLOOR = 1e-6
#: a ~95 % interval wider than this many decades identifies nothing
MAX_DECADES = 3.0


def beta_identified(f):
    """True when a fit's beta* is identified: it is off its bounds and its ~95 % interval is closed (neither
    side reaches a bound of the fit) and spans at most MAX_DECADES decades (an open lower side, lo2 = 0,
    with a closed upper one is an upper bound: identified, drawn down to the frame)."""
    b, lo, hi = f.get("beta"), f.get("beta_lo2"), f.get("beta_hi2")
    if b is None or b < BETA_FLOOR or hi is None or hi >= 0.5 * BETA_BOUND:
        return False
    return not (lo and lo > 0 and math.log10(hi / lo) > MAX_DECADES)


COLORS = {"surface": "C0", "mass": "C2", "section": "C3"}
MARKERS = {"whole": "o", "late": "s"}


def _points(recs, name, w, param):
    """[(c*K, value, lo2, hi2, identified)] of the usable fits of one observable and window."""
    out = []
    for per in recs.values():
        f = (per.get(name) or {}).get(w) or {}
        if not f.get("success") or f.get(param) is None:
            continue
        ok = beta_identified(f) if param == "beta" else True
        out.append((per["cK"], f[param], f.get(f"{param}_lo2"), f.get(f"{param}_hi2"), ok))
    return out


def _symlog_ticks(ax, x_max):
    """c* K ticks that do not collide: 0 (dry), then the decades up to x_max, plain numbers."""
    ticks = [0.0] + [10.0 ** k for k in range(-1, 3) if 10.0 ** k <= 1.5 * x_max]
    ax.set_xticks(ticks)
    ax.set_xticklabels(["0\n(dry)"] + [f"{t:g}" for t in ticks[1:]])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())


def figure(block, figures_dir):
    """alpha(c*K) and beta*(c*K) of every usable fit, one colour per observable and one marker per window,
    with the fitter's ~95 % interval. A beta* that the data do not identify (beta_identified) is an open
    marker on the lower frame without a bar, and the beta* axis (linear) spans the identified values and
    their intervals only. The observable/window pairs without any usable fit are named in the figure.
    Sized to be read at half a page width; the paths written."""
    fig, (ax_a, ax_b) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True, layout="constrained")
    recs = (block or {}).get("records") or {}
    cells = {(c["K"], c["cstar"]): c for c in (block or {}).get("cells") or []}
    none_usable, unidentified, closed, fitted_cK = [], [], [], []
    x_max = max([per["cK"] for per in recs.values()] or [1.0])
    for name in OBSERVABLES:
        for w in WINDOWS:
            alpha_pts, beta_pts = _points(recs, name, w, "alpha"), _points(recs, name, w, "beta")
            if not alpha_pts:
                none_usable.append(f"'{name}' {w}")
                continue
            fitted_cK += [p[0] for p in alpha_pts]
            color, marker = COLORS[name], MARKERS[w]
            jitter = 1.04 if w == "late" else 0.96
            x = np.asarray([p[0] for p in alpha_pts]) * jitter
            ax_a.errorbar(x, [p[1] for p in alpha_pts],
                          yerr=[[p[1] - (p[2] if p[2] is not None else p[1]) for p in alpha_pts],
                                [(p[3] if p[3] is not None else p[1]) - p[1] for p in alpha_pts]],
                          fmt=marker, color=color, ms=4, alpha=0.7, elinewidth=0.7, capsize=0,
                          label=f"'{name}', {WINDOW_TEXT[w]} ({len(alpha_pts)} usable fits)")
            good = [p for p in beta_pts if p[4]]
            bad = [p for p in beta_pts if not p[4]]
            if good:
                ax_b.errorbar(np.asarray([p[0] for p in good]) * jitter, [p[1] for p in good],
                              yerr=[[p[1] - (p[2] or 0.0) for p in good], [p[3] - p[1] for p in good]],
                              fmt=marker, color=color, ms=4, alpha=0.7, elinewidth=0.7, capsize=0)
                closed += [p[3] for p in good]
            if bad:
                unidentified.append((np.asarray([p[0] for p in bad]) * jitter, marker, color))
            for ax, param in ((ax_a, "alpha"), (ax_b, "beta")):
                if param == "beta":       # a median over unidentified values is no reading: identified only
                    by = {}
                    for p in good:
                        by.setdefault(p[0], []).append(p[1])
                    med = sorted((k, float(np.median(v))) for k, v in by.items())
                else:
                    med = sorted((c["cK"], c["observables"][name][w][param]["median"]) for c in cells.values()
                                 if c["observables"][name][w][param]["median"] is not None)
                if len(med) > 1:
                    ax.plot([m[0] for m in med], [m[1] for m in med], "-", color=color, lw=0.8, alpha=0.6)
    ax_a.set_ylim(0.5, 1.03)
    ax_a.axhline(1.0, color="0.5", lw=0.6, ls=":")
    ax_a.set_ylabel("alpha (-)", fontsize=9)
    ax_b.set_ylim(0.0, 1.1 * max(closed) if closed else 1.0)
    for x, marker, color in unidentified:      # on the lower frame, no bar: nothing to read there
        ax_b.plot(x, np.full(len(x), 0.0), marker, mfc="white", mec=color, ms=5, mew=1.0, clip_on=False,
                  transform=ax_b.get_xaxis_transform(), zorder=5)
    if unidentified:
        ax_a.plot([], [], "s", mfc="white", mec="0.3", ms=5,
                  label=f"beta* not identified ({sum(len(x) for x, *_ in unidentified)} fits: its ~95 % interval\n"
                        "reaches a bound of the fit): on the lower frame, no bar")
    ax_b.set_ylabel("beta* (-, on t/T)", fontsize=9)
    for ax in (ax_a, ax_b):
        ax.set_xscale("symlog", linthresh=0.05)
        ax.set_xlim(-0.01, 1.5 * x_max)
        ax.tick_params(labelsize=8)
    _symlog_ticks(ax_b, x_max)
    ax_b.set_xlabel("c* K (-); 0 = dry", fontsize=9)
    if not fitted_cK:
        for ax in (ax_a, ax_b):
            note(ax, "no usable fit")
    missing = ([f"no usable fit of {', '.join(none_usable)} (eq. (8) does not describe the record, or the fit "
                "failed)"] if none_usable else []) + (
        [f"no usable fit at all at c* K > {max(fitted_cK):g}"] if fitted_cK and max(fitted_cK) < x_max else [])
    handles, labels = ax_a.get_legend_handles_labels()
    if handles:
        ax_a.legend(handles, labels, fontsize=7, loc="lower left", frameon=False,
                    title="\n".join(textwrap.fill(m, 80) for m in missing) or None, title_fontsize=7,
                    alignment="left")
    fig.suptitle("alpha and beta* of eq. (8) per observable and window, every transition record\n"
                 "(bars: the fitter's ~95 % intervals; lines: per-cell medians)", fontsize=9)
    return save_figure(fig, figures_dir, "fig_alpha_beta_observables")
