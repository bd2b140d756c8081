"""The observables' report section and figure (alpha and beta* per observable and window), drawn
from the summary's 'observables' block alone."""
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


def figure(block, figures_dir):
    """alpha(c*K) and beta*(c*K), one column per observable (rows: alpha, beta*), both windows, every
    record with the fitter's ~95 % interval; the paths written."""
    fig, axes = plt.subplots(2, len(OBSERVABLES), figsize=(13, 7), sharex=True)
    recs = (block or {}).get("records") or {}
    cells = {(c["K"], c["cstar"]): c for c in (block or {}).get("cells") or []}
    styles = {"whole": ("o", "C0"), "late": ("s", "C3")}
    any_pt = False
    for j, name in enumerate(OBSERVABLES):
        for i, param in enumerate(("alpha", "beta")):
            ax = axes[i][j]
            for w in WINDOWS:
                marker, color = styles[w]
                xs, ys, lo, hi = [], [], [], []
                for case, per in recs.items():
                    f = (per.get(name) or {}).get(w) or {}
                    if not f.get("success") or f.get(param) is None:
                        continue
                    xs.append(per["cK"])
                    ys.append(f[param])
                    lo.append(f[param] - (f.get(f"{param}_lo2") if f.get(f"{param}_lo2") is not None else f[param]))
                    hi.append((f.get(f"{param}_hi2") if f.get(f"{param}_hi2") is not None else f[param]) - f[param])
                if xs:
                    any_pt = True
                    jitter = 1.04 if w == "late" else 0.96
                    ax.errorbar(np.asarray(xs) * jitter + (0.004 if w == "late" else 0.0), ys, yerr=[lo, hi],
                                fmt=marker, color=color, ms=3, alpha=0.55, elinewidth=0.5, capsize=0,
                                label=f"{WINDOW_TEXT[w]}")
                med = sorted((c["cK"], c["observables"][name][w][param]["median"]) for c in cells.values()
                             if c["observables"][name][w][param]["median"] is not None)
                if med:
                    ax.plot([m[0] for m in med], [m[1] for m in med], "-", color=color, lw=1, alpha=0.8)
            ax.set_xscale("symlog", linthresh=0.05)
            if i == 0:
                ax.set_ylim(0.5, 1.03)
                ax.axhline(1.0, color="0.5", lw=0.6, ls=":")
                ax.set_title(f"'{name}': {OBSERVABLE_TEXT[name]}", fontsize=8)
            else:
                ax.set_yscale("log")
                ax.set_xlabel("c* K (-), symlog; 0 = dry")
            ax.set_ylabel("alpha (-)" if i == 0 else "beta* (-, on t/T)")
            if i == 0 and j == 0 and ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, loc="lower left")
    if not any_pt:
        for ax in axes.flat:
            note(ax, "no fitted record")
    fig.suptitle("alpha and beta* of eq. (8) per observable and window over every transition record "
                 "(bars: the fitter's ~95 % intervals; lines: per-cell medians)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, figures_dir, "fig_alpha_beta_observables")
