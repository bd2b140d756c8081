"""The bridge-model study's report (results/bridge_model.md) and figures (fig_bridge_model_map,
fig_bridge_model_alpha), rendered from the summary compute.analyse builds."""
from pathlib import Path

from ..alpha import observables
from ..core import paper, records
from ..core.figure import plt, save_figure
from ..core.text import DASH, FIXED, num
from .compute import (ALPHA_DESIGNS, DEM_OUTCOMES, DESIGNS, FAST_ARCH_S, MIN_IRREGULAR, MIN_SEEDS, SLOW_TD,
                      _paper_fit, alpha_sentence, physical_extremes)


def alpha_report(block):
    """The report's alpha section (criteria: results/bridge-model/README.md)."""
    out = ["", "## Alpha on the new designs\n"]
    if not block:
        return out + ["No alpha fits (fracosc not loaded).\n"]
    out += [f"fracosc.fit with profile-likelihood intervals on the paper's observable ({observables.PAPER_OBSERVABLE}-"
            "equivalent height loss, whole record; emptied: complete on t/T, arched: partial to the arrest). "
            "Criteria fixed before the fits: results/bridge-model/README.md. " + alpha_sentence(block) + "\n",
            "| design | c*K | records | emptied | alpha, median [min, max] | at bound 1 | fracosc regime |",
            "|---|---|---|---|---|---|---|"]
    for d, b in block.items():
        for c in b["cells"]:
            a = c["alpha"]
            out.append(f"| {d if c['cstarK'] else b['dry']} | {c['cstarK']:g} | {c['n']} | {c['n_emptied']} | "
                       f"{num(a['median'], '{:.3f}', DASH)} [{num(a['min'], '{:.3f}', DASH)}, {num(a['max'], '{:.3f}', DASH)}] | "
                       f"{c['n_at_bound']} | {', '.join(f'{k} {v}' for k, v in c['regimes'].items()) or '-'} |")
    out += dem_class_table(block)
    irr = [(d, x) for d, b in block.items() for x in b["irregular"]]
    if irr:
        out += ["", "The irregular seeds' alpha with its 95 % profile interval, against the lowest lower 95 % bound of "
                "the same design's emptied seeds that are not irregular:\n",
                "| case | c*K | T_d/dry | alpha [95 %] | beta* | rmse / h_bed | lowest 95 % bound of the others |",
                "|---|---|---|---|---|---|---|"]
        for d, x in irr:
            out.append(f"| {x['case'].split('/', 1)[1]} | {x['cstarK']:g} | {num(x['T_d_over_dry'], FIXED[2], DASH)} | "
                       f"{num(x['alpha'], '{:.3f}', DASH)} [{num(x['lo2'], '{:.3f}', DASH)}, {num(x['hi2'], '{:.3f}', DASH)}] | "
                       f"{num(x['beta'], '{:.3g}', DASH)} | {num(x['rmse_rel'], '{:.3f}', DASH)} | "
                       f"{num(block[d]['calm_lowest_lo2'], '{:.3f}', DASH)} |")
        calm = [b["calm_rmse_rel"] for b in block.values() if b["calm_rmse_rel"]["n"]]
        out.append("\nfigures/fig_bridge_model_alpha.png draws them beside their fits. "
                   "A large rmse / h_bed says eq. (8) does not follow the record's shape, whatever its alpha; "
                   "the emptied seeds that are not irregular: rmse / h_bed " +
                   ", ".join(f"{d} {num(b['calm_rmse_rel']['median'], '{:.3f}', DASH)} (max {num(b['calm_rmse_rel']['max'], '{:.3f}', DASH)})"
                             for d, b in block.items() if b["calm_rmse_rel"]["n"]) + ".")
    return out


def dem_class_table(block):
    """fracosc's class of each fitted record against the DEM's own outcome (descriptive: no criterion)."""
    classes = list(DEM_OUTCOMES.values())
    rows = [(d, dem, b["vs_dem"][dem]) for d, b in block.items() for dem in DEM_OUTCOMES if dem in b.get("vs_dem", {})]
    if not rows:
        return []
    out = ["", "fracosc's class of each fitted record (its alpha alone) against the DEM's outcome "
           "(arched; emptied and irregular; emptied and not), the dry controls included. Descriptive, no criterion; "
           "the class that should match the DEM's outcome is in bold.\n",
           "| design | DEM outcome | " + " | ".join(classes) + " | matched |", "|---|---|" + "---|" * (len(classes) + 1)]
    for d, dem, counts in rows:
        n = sum(counts.values())
        cells = [f"**{counts.get(g, 0)}**" if g == DEM_OUTCOMES[dem] else str(counts.get(g, 0)) for g in classes]
        out.append(f"| {d} | {dem} | " + " | ".join(cells) + f" | {counts.get(DEM_OUTCOMES[dem], 0)} of {n} |")
    return out


def support_lines(summary):
    """What each supported verdict rests on, beside the paper's T / dry at c* < 1."""
    lines = [f"- {v['hypothesis']}: " + "; ".join(v.get("support", [])) for v in summary["verdicts"] if v.get("support")]
    if not lines:
        return []
    _, paper_range = physical_extremes(summary.get("physical_row", {}))
    return ["How strong the support is (the irregular seeds of each supporting cell" +
            (f"; the paper's T is {paper_range[0]:.1f}-{paper_range[1]:.1f} x its dry T" if paper_range else "") + "):\n",
            *lines, ""]


def vibration_lines(comparison):
    """The report's sentence on vibrated cells against their twins (Fisher's exact test, not a criterion)."""
    if not comparison:
        return []
    return ["Beside the rule, not a criterion: each vibrated cell's irregular seeds against the same cell without "
            "vibration, with the two-sided Fisher exact p of the 2x2 table: " + "; ".join(
                f"{v['design']} c*K {v['cstarK']:g} Gamma {v['vib_gamma']:g}: {v['irregular_with']} of {v['n_with']} "
                f"against {v['irregular_without']} of {v['n_without']}, p = {v['fisher_p']:.2f}" for v in comparison) + ".\n"]


def report(summary):
    """Markdown of the study: verdicts, cells, intermittency per record, cost."""
    out = ["# Bridge-model study: wall bridges, constant-volume bridges, vibration\n",
           "Generated by `python -m analysis.bridge_study` from results/bridge-model and results/transition; designs, "
           "criteria (fixed before the runs) and plan: results/bridge-model/README.md.\n",
           summary["sentence"] + "\n", "## Verdicts\n", "| hypothesis | verdict | band cells | what is missing, or would decide it |",
           "|---|---|---|---|"]
    for v in summary["verdicts"]:
        out.append(f"| {v['hypothesis']} | **{v['verdict']}** | {v['band_cells']} | "
                   f"{'; '.join(v['cells_short_of_seeds']) or '-'} |")
    out += ["", "A verdict is open while a band cell has fewer than "
            f"{MIN_SEEDS} seeds: the irregular regime needs {MIN_IRREGULAR} of {MIN_SEEDS} seeds, and refuting needs "
            "every seed of the band; support also needs the matched cell without the hypothesis judged on "
            f"{MIN_SEEDS} seeds. Bands from the records: " +
            "; ".join(f"{d}: c*K {', '.join(f'{x:g}' for x in b) or 'none yet'}" for d, b in summary["bands"].items()) + ".\n",
            *support_lines(summary),
            *vibration_lines(summary.get("vibration_comparison", [])),
            "## Dry controls\n", "| family | records | T_d (s), median | T_d range (s) | time to 10 % (s) | "
            "steady rate (kg/s) |", "|---|---|---|---|---|---|"]
    for k, d in summary["dry_reference"].items():
        rng = f"{num(d.get('T_d_min_s'), FIXED[2], DASH)}-{num(d.get('T_d_max_s'), FIXED[2], DASH)}" if d.get("T_d_min_s") is not None else "-"
        out.append(f"| {'Hertz-Mindlin (SD, SW)' if k == 'S' else 'viscel-cap (VD, VW)'} | {d['n']} | {num(d['T_d_s'], FIXED[2], DASH)} | "
                   f"{rng} | "
                   f"{num(d['t10_s'], '{:.3f}', DASH)} | {num(d['steady_rate_kg_s'], '{:.3f}', DASH)} |")
    out += ["", "## Cells\n", "| design | c*K | Gamma | seeds | outcomes | P(arch) [95 %] | T_d/dry (median) | "
            "t90/dry (median) | slow fraction (max) | irregular seeds |", "|---|---|---|---|---|---|---|---|---|---|"]
    for c in summary["cells"].values():
        oc = ", ".join(f"{k} {v}" for k, v in c["outcomes"].items())
        out.append(f"| {c['design']} | {c['cstarK']:g} | {c['vib_gamma']:g} | {c['n']} | {oc} | {num(c['p_arch'], FIXED[2], DASH)} "
                   f"[{num(c['p_arch_lo'], FIXED[2], DASH)}, {num(c['p_arch_hi'], FIXED[2], DASH)}] | {num(c['T_d_over_dry']['median'], FIXED[2], DASH)} | "
                   f"{num(c.get('t90_over_dry', {}).get('median'), FIXED[2], DASH)} | "
                   f"{num(c['slow_fraction']['max'], FIXED[2], DASH)} | {c['n_irregular_seeds']} |")
    out += ["", "## The calibrated bridge (K = 1) against the paper\n",
            "The paper's emptying time T (Sect. 4) at its c*, and its ratio to its dry T of "
            f"{paper.T_TOTAL_S[0.0]:g} s, beside each design's records at K = 1 (no vibration): T_d median "
            "(min-max) in s and T_d over the design's own dry T_d; an arched or unfinished record has no T_d.\n",
            "| c* | paper T (s) | paper T/dry | " + " | ".join(DESIGNS) + " |", "|---|---|---|" + "---|" * len(DESIGNS)]
    for c, e in summary.get("physical_row", {}).items():
        cols = []
        for d in DESIGNS:
            x = e.get(d)
            if not x:
                cols.append("-")
                continue
            td, ratio = x["T_d_s"], x["T_d_over_dry"]
            oc = ", ".join(f"{k} {v}" for k, v in x["outcomes"].items())
            cols.append(f"{oc}: {num(td['median'], FIXED[2], DASH)} ({num(td['min'], FIXED[2], DASH)}-{num(td['max'], FIXED[2], DASH)}) s, {num(ratio['median'], FIXED[2], DASH)} x dry"
                        if td["n"] else oc)
        out.append(f"| {c} | {num(e['paper_T_s'], FIXED[2], DASH)} | {num(e['paper_over_dry'], '{:.1f}', DASH)} | " + " | ".join(cols) + " |")
    top, paper_range = physical_extremes(summary.get("physical_row", {}))
    if top and paper_range:
        out.append(f"\nAt c* < 1 the paper's T is {paper_range[0]:.1f}-{paper_range[1]:.1f} x its dry T (c* = 1 is its "
                   f"blockage, c = c_max); the slowest emptied K = 1 record of any design here took {top[0]:.2f} x its "
                   f"dry T_d ({top[1]}, c* {top[2]}).")
    out += ["", "## Intermittency per record (the new designs)\n",
            "Start-up = time to 10 % of the mass against dry; steady = rate over 10-90 % of the mass (of the mass that left, "
            "when a residue stays on the walls) against dry; t90 = time until 90 % of the mass that left had left, against "
            "dry (the body of the discharge, apart from a tail of late spheres that can set T_d; beside the criteria, not one of them); slow = "
            f"fraction of 0.05 s windows below {100 * records.SLOW_RATE:.0f} % of the dry rate with a restart after; "
            "stalls = no exit for >= 0.05 s, followed by a restart (the wait before the first exit is the start-up).\n",
            "| case | outcome | T_d (s) | T_d/dry | arrest (s) | start-up/dry | steady/dry | t90/dry | slow | stalls | CPU (s) |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary["records"]:
        if r["case"].startswith("bridge-model/"):
            out.append(f"| {r['case'].split('/', 1)[1]} | {r['outcome']} | {num(r['T_d_s'], FIXED[2], DASH)} | {num(r['T_d_over_dry'], FIXED[2], DASH)} | "
                       f"{num(r['arrest_s'], FIXED[2], DASH)} | {num(r['startup_over_dry'], FIXED[2], DASH)} | {num(r['steady_over_dry'], FIXED[2], DASH)} | "
                       f"{num(r.get('t90_over_dry'), FIXED[2], DASH)} | "
                       f"{num(r['slow_fraction'], FIXED[2], DASH)} | {r['stalls']['n']} | {num(r['cpu_s'], '{:.0f}', DASH)} |")
    out += alpha_report(summary.get("alpha"))
    out += ["", "## Stop rule: arched cases rerun with a longer stall window or the outlet-crossing exit rule\n",
            "Spheres left: the rerun's against its twin's; fewer in the rerun means the flow restarted after the "
            "twin's stop rule had ended it. That reading needs a replay: the same packing (h_bed), since one "
            "thread and one seed give the same trajectory whatever the stop rule; a twin made by older scene "
            "code from another fill is another packing, and restarted reads '-'. Exit rule: when a sphere has left the silo for the stop rule's clock: "
            "erasure (6 cm under the outlet; the records made before the crossing rule) or crossing (the count "
            "above the outlet plane falls to a new low: a sphere held under the outlet on a bridge has left). A "
            "crossing rerun with the study's 1 s window takes its twin's place in the cells.\n",
            "| rerun | stall window (s) | exit rule | outcome | T_d / dry | simulated (s) | twin | twin's outcome "
            "| spheres left (rerun / twin) | restarted |", "|---|---|---|---|---|---|---|---|---|---|"]
    out += [f"| {x['case']} | {x['stall_t_s']:g} | {x['exit_rule']} | {x['outcome']} | {num(x.get('T_d_over_dry'), FIXED[2], DASH)} | "
            f"{x['sim_end_s']:.2f} | {x['twin'] or '-'} | "
            f"{x['twin_outcome'] or '-'} | {num(x.get('n_left'), '{:.0f}', DASH)} / {num(x.get('twin_n_left'), '{:.0f}', DASH)} | "
            f"{('-' if x.get('replay', True) else '- (another packing)') if x.get('restarted') is None else ('yes' if x['restarted'] else 'no')} |"
            for x in summary["stop_rule"]] or ["| (none yet) | | | | | | | | | |"]
    early = summary.get("ended_early") or []
    late = [x for x in early if not x["at_opening"]]
    out += ["", f"Erasure-rule records the stop rule ended less than a window after a sphere last crossed the "
            f"outlet plane: {len(early)}, of which {len(early) - len(late)} arched at the opening (every crossing "
            f"within {FAST_ARCH_S:g} s of it: the crossing rule only runs them a little longer) and {len(late)} "
            "stopped after a flow, so that their T_d is a lower bound and an arch among them may be a pause "
            "(in the cells: not yet replaced by a crossing-rule rerun, and made with the study's window):\n",
            "| record | outcome | stopped at (s) | since the last crossing (s) | crossed in the last window | "
            "spheres left in the silo | in the cells |", "|---|---|---|---|---|---|---|"]
    out += [f"| {x['case']} | {x['outcome']} | {x['sim_end_s']:.2f} | {x['since_crossing_s']:.2f} | "
            f"{x['crossed_in_window']} | {num(x['n_left'], '{:.0f}', DASH)} | {'yes' if x.get('in_cells', True) else 'no'} |"
            for x in late] or ["| (none) | | | | | | |"]
    out += ["", "## Cost per case\n", "| design | cases | CPU per case (s), median [min, max] | "
            "discharge CPU per simulated s |", "|---|---|---|---|"]
    for d, c in summary["cost"].items():
        out.append(f"| {d} | {c['n']} | {num(c['cpu_s']['median'], '{:.0f}', DASH)} [{num(c['cpu_s']['min'], '{:.0f}', DASH)}, "
                   f"{num(c['cpu_s']['max'], '{:.0f}', DASH)}] | {num(c['discharge_cpu_per_sim_s']['median'], '{:.0f}', DASH)} |")
    return "\n".join(out) + "\n"


COLORS = {"empty": "#4daf4a", "empty-with-residue": "#b8e186", records.CENSORED: "#ff7f00",
          "arched": "#e41a1c", "blocked": "#984ea3"}


DRY_X = 0.05          # c*K axis position of the dry controls in the alpha panels (log axis: 0 cannot be drawn)


def figure(summary, path):
    """Per design, side by side: top, T_d / dry T_d of each record (arched: at the top) against c*K;
    middle, P(arch) per cell with its Clopper-Pearson 95 % interval (vibrated cells: triangles);
    bottom, alpha (paper's observable) of each fitted record with its 95 % profile interval, the
    design's dry controls at the left edge (irregular seeds: red)."""
    fig, axes = plt.subplots(3, 4, figsize=(13, 8.0), sharex=True, sharey="row")
    ratios = [r["T_d_over_dry"] for r in summary["records"] if r["T_d_over_dry"] is not None]
    top = max([5.0] + [1.1 * x for x in ratios])
    fits = summary.get("fits") or {}
    for k, d in enumerate(DESIGNS):
        ax, bx, cx = axes[0, k], axes[1, k], axes[2, k]
        rows = [r for r in summary["records"] if r["design"] == d]
        for r in rows:
            y = r["T_d_over_dry"] if r["T_d_over_dry"] is not None else top - 0.5
            ax.scatter(max(r["cstarK"], 0.1), y, c=COLORS.get(r["outcome"], "k"), s=22,
                       marker="v" if r["vib_gamma"] else "o", edgecolors="k", linewidths=0.3)
        for c in summary["cells"].values():
            if c["design"] == d:
                x = max(c["cstarK"], 0.1)
                bx.errorbar(x, c["p_arch"], yerr=[[c["p_arch"] - c["p_arch_lo"]], [c["p_arch_hi"] - c["p_arch"]]],
                            fmt="v" if c["vib_gamma"] else "o", color="C1" if c["vib_gamma"] else "k", ms=4, capsize=2)
        ax.axhline(SLOW_TD, ls=":", c="grey", lw=0.8)
        ax.set_xscale("log")
        ax.set_title(f"{d} ({len(rows)} records)", fontsize=9)
        cx.set_xlabel("c* K")
        if d not in ALPHA_DESIGNS:
            cx.text(0.5, 0.5, "alpha: the transition study", transform=cx.transAxes, ha="center", fontsize=8, color="0.4")
            continue
        for r in summary["records"]:
            f = _paper_fit(fits, r["case"])
            if r["design"] not in (d, ALPHA_DESIGNS[d]) or r["vib_gamma"] or not f.get("success"):
                continue
            iv = (f.get("intervals") or {}).get("alpha") or {}
            lo, hi = iv.get("lo2"), iv.get("hi2")
            yerr = None if lo is None or hi is None else [[f["alpha"] - lo], [hi - f["alpha"]]]
            cx.errorbar(r["cstarK"] or DRY_X, f["alpha"], yerr=yerr, fmt="o" if r["T_d_s"] is not None else "x",
                        color="#e41a1c" if r["irregular_seed"] else "k", ms=4, capsize=2, lw=0.8)
        cx.text(DRY_X, 0.05, "dry", ha="center", fontsize=7, color="0.4")
    axes[0, 0].set_ylabel("T_d / dry T_d (arched: top)")
    axes[0, 0].set_ylim(0, top)
    axes[1, 0].set_ylabel("P(arch), 95 % interval")
    axes[1, 0].set_ylim(-0.05, 1.05)
    axes[2, 0].set_ylabel("alpha (mass, whole), 95 %")
    axes[2, 0].set_ylim(0, 1.05)
    handles = [plt.Line2D([], [], marker="o", ls="", c=c, label=o) for o, c in COLORS.items()]
    fig.legend(handles=handles, loc="upper center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    save_figure(fig, Path(path).parent, Path(path).stem, exts=("png",), dpi=110, bbox_inches=None)


def alpha_fit_figure(summary, folders, fracosc, path, most=6):
    """Fig. 7 for the irregular seeds: each one's mass-equivalent loss / its final value against t/T
    beside its eq. (8) fit (fracosc.solve at the fitted alpha, beta*), and a dry control of the same
    family, so that an alpha can be read beside how well eq. (8) follows the record."""
    block = summary.get("alpha") or {}
    fits = summary.get("fits") or {}
    chosen = [x["case"] for b in block.values() for x in b["irregular"]][:most]
    dry = [r["case"] for r in summary["records"] if r["design"] == "dry-V" and r["case"] in fits][:1]
    cases = dry + chosen
    fig, axes = plt.subplots(1, max(len(cases), 1), figsize=(2.6 * max(len(cases), 1), 3.0), sharey=True,
                             squeeze=False)
    for ax, case in zip(axes[0], cases):
        folder, name = case.split("/", 1)
        rec = records.read_case(Path(folders[folder]) / name)
        s_, f = observables.series(rec, observables.PAPER_OBSERVABLE, "whole"), _paper_fit(fits, case)
        ax.plot(s_["t"] / s_["t_end"], s_["y"] / s_["y_end"], ".", ms=2, c="0.3", label="DEM")
        if f.get("success"):
            curve = fracosc.solve(f["alpha"], f["beta"], N=400, T=1.0, h_end=1.0)
            ax.plot(curve.t, curve.h, c="#e41a1c", lw=1.2, label=f"eq. (8): alpha {f['alpha']:.2f}")
            ax.text(0.03, 0.93, f"rmse / end {f['rmse'] / f['y_end_m']:.3f}", transform=ax.transAxes, fontsize=7)
        ax.set_title(f"{name}\nT = {rec.T:.2f} s", fontsize=7)
        ax.set_xlabel("t / T")
        ax.legend(fontsize=6, loc="lower right", frameon=False)
    axes[0, 0].set_ylabel("mass loss / its final value")
    fig.tight_layout()
    save_figure(fig, Path(path).parent, Path(path).stem, exts=("png",), dpi=110, bbox_inches=None)
