"""figures/fig_answer.png: the answer at a glance. One panel per bridge model (SD, SW, VD, VW): against the
bridge strength c*K, the slowdown of the discharge (t90 and T_d over the design's dry median, median and
range over seeds; left axis, log) and P(arch) with its exact 95 % interval (right axis), with the paper's
T / T_dry at its c* (K = 1, so c*K = c*) and its blockage at c* = 1 marked, and the classifier's slowed-body threshold (3 x dry)."""
import numpy as np

from ..core.classify import SLOWED_T90
from ..core.figure import plt, save_figure
from .claims import PAPER_T_OVER_DRY

DESIGNS = (("SD", "SD: Scholtès bridges, dry walls"), ("SW", "SW: Scholtès bridges, wet walls"),
           ("VD", "VD: constant-volume bridges, dry walls"), ("VW", "VW: constant-volume bridges, wet walls"))


def _cells(bridge_summary, design):
    """The design's cells without vibration, sorted by c*K."""
    cs = [c for c in bridge_summary["cells"].values() if c["design"] == design and not c["vib_gamma"]]
    return sorted(cs, key=lambda c: c["cstarK"])


def _spread_line(ax, x, spreads, **kw):
    pts = [(xi, s) for xi, s in zip(x, spreads) if s and s.get("n")]
    if not pts:
        return
    xs = np.array([p[0] for p in pts])
    med = np.array([p[1]["median"] for p in pts])
    err = np.array([[p[1]["median"] - p[1]["min"] for p in pts], [p[1]["max"] - p[1]["median"] for p in pts]])
    ax.errorbar(xs, med, yerr=err, capsize=2, lw=1, ms=4, **kw)


def draw(bridge_summary, figures_dir):
    """Draw and save fig_answer (png, pdf); the paths written."""
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.4), sharex=True, sharey=True, constrained_layout=True)
    for ax, (design, title) in zip(axes.flat, DESIGNS):
        cells = _cells(bridge_summary, design)
        x = [max(c["cstarK"], 0.03) for c in cells]
        _spread_line(ax, x, [c["t90_over_dry"] for c in cells], fmt="o-", color="C0", label="t90 / dry")
        _spread_line(ax, x, [c["T_d_over_dry"] for c in cells], fmt="s--", color="C1", mfc="none",
                     label="T_d / dry")
        ax.axhline(SLOWED_T90, color="0.5", lw=0.8, ls=":")
        ax.plot(list(PAPER_T_OVER_DRY), list(PAPER_T_OVER_DRY.values()), "*", color="C3", ms=11,
                label="paper: T / T_dry at c* 0.1, 0.25")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(0.5, 60)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.25, which="both", lw=0.4)
        twin = ax.twinx()
        p = np.array([c["p_arch"] if c["p_arch"] is not None else np.nan for c in cells])
        lo = np.array([c["p_arch_lo"] if c["p_arch_lo"] is not None else np.nan for c in cells])
        hi = np.array([c["p_arch_hi"] if c["p_arch_hi"] is not None else np.nan for c in cells])
        twin.errorbar(x, p, yerr=[p - lo, hi - p], fmt="^-", color="k", ecolor="0.82", elinewidth=0.7,
                      capsize=1.5, lw=0.9, ms=3.5, label="P(arch)")
        twin.plot([1.0], [1.0], "v", color="C3", mfc="none", ms=9, mew=1.5)     # the paper: blocked at c* = 1
        twin.set_ylim(-0.02, 1.05)
        if design in ("SW", "VW"):
            twin.set_ylabel("P(arch), 95 % interval", fontsize=8)
        else:
            twin.set_yticklabels([])
        twin.tick_params(labelsize=7)
        ax.tick_params(labelsize=7)
    for ax in axes[1]:
        ax.set_xlabel("bridge strength c*K (K = 1: the physical bridge)", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("slowdown over the dry silo", fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="k", lw=0.9, marker="^", ms=3.5))
    labels.append("P(arch), 95 % interval (right)")
    handles.append(plt.Line2D([], [], color="C3", marker="v", mfc="none", ms=8, mew=1.5, ls="none"))
    labels.append("paper: blocked at c* = 1")
    handles.append(plt.Line2D([], [], color="0.5", lw=0.8, ls=":"))
    labels.append(f"slowed body: t90 >= {SLOWED_T90:g} x dry")
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle("How much slower than dry, and how often it arches, as the bridges get stronger", fontsize=10)
    return save_figure(fig, figures_dir, "fig_answer", bbox_inches=None)
