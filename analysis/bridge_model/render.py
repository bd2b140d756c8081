"""The bridge-model study's report (results/bridge_model.md), its CSV tables (results/bridge-model/*.csv) and
figures (fig_bridge_model_map, fig_bridge_model_alpha), rendered from the summary compute.analyse builds."""
import csv
import io
from pathlib import Path

from ..alpha import observables
from ..core import classify, records
from ..core.figure import plt, save_figure
from ..core.text import DASH, FIXED, num
from .alpha_trend import ALPHA_DESIGNS, DESCRIBES_RMSE, _paper_fit
from .cells import MIN_IRREGULAR, MIN_SEEDS, OUTCOME_ORDER, SHAPE_ORDER, physical_extremes
from .load import DESIGNS
from .perturbation import EXTENSION_NOTE

CSV_DIR = "bridge-model"      # the CSV tables go to <results>/bridge-model/


def _counts(d):
    return "; ".join(f"{k} {v}" for k, v in d.items()) or "-"


def _csv(header, rows):
    """CSV text of `rows` (lists) under `header`; None as empty, floats to 6 significant digits."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if x is None else f"{x:.6g}" if isinstance(x, float) else x for x in row])
    return buf.getvalue()


def records_csv(summary):
    """Every record of the study's cells with its classifier label (one row per record)."""
    cols = ["case", "design", "cstarK", "vib_gamma", "seed", "stop_outcome", "outcome", "shape", "flags", "irregular",
            "paper_like", "residue", "wall_share", "T_d", "t90", "T_d_over_dry", "t90_over_dry", "n_stalls", "exit_rule",
            "stall_t_s", "sim_end_s"]
    rows = [[r["case"], r["design"], r["cstarK"], r["vib_gamma"], r["seed"], r["stop_outcome"], r["outcome"], r["shape"],
             "+".join(r["flags"] or ()), r["irregular"], r["paper_like"], r["residue"], r["wall_share"], r["T_d"], r["t90"],
             r["T_d_over_dry"], r["t90_over_dry"], len(r["stalls_s"] or ()), r["exit_rule"], r["stall_t_s"], r["sim_end_s"]]
            for r in summary["records"]]
    return _csv(cols, rows)


def cells_csv(summary):
    """One row per cell: the classifier's counts, P(arch) with its interval, t90/dry, T_d/dry, residue, wall share."""
    cols = (["design", "cstarK", "vib_gamma", "n", "seeds"] + [f"n_{o.replace(' ', '_')}" for o in OUTCOME_ORDER]
            + [f"n_{s.replace(' ', '_').replace('-', '_')}" for s in SHAPE_ORDER]
            + ["n_irregular", "n_paper_like", "irregular_regime", "p_arch", "p_arch_lo", "p_arch_hi", "t90_over_dry_min",
               "t90_over_dry_max", "T_d_over_dry_min", "T_d_over_dry_max", "residue_pct_min", "residue_pct_max",
               "wall_share_min", "wall_share_max"])
    rows = []
    for c in summary["cells"].values():
        rows.append([c["design"], c["cstarK"], c["vib_gamma"], c["n"], " ".join(str(s) for s in c["seeds"])]
                    + [c["outcomes"].get(o, 0) for o in OUTCOME_ORDER] + [c["shapes"].get(s, 0) for s in SHAPE_ORDER]
                    + [c["n_irregular_seeds"], c["n_paper_like"], c["irregular"], c["p_arch"], c["p_arch_lo"], c["p_arch_hi"],
                       c["t90_over_dry"]["min"], c["t90_over_dry"]["max"], c["T_d_over_dry"]["min"],
                       c["T_d_over_dry"]["max"], c["residue_pct"]["min"], c["residue_pct"]["max"],
                       c["wall_share"]["min"], c["wall_share"]["max"]])
    return _csv(cols, rows)


def same_trajectory_paragraph(window):
    """The longer-window reruns read with the study's 1 s window on their own trajectories
    (classify.replay_shorter_window), beside how many are replays of their twins (the same packing)."""
    if not window:
        return ""
    read = [p for p in window if "same_trajectory_changed" in p]
    changed = [p for p in read if p["same_trajectory_changed"]]
    later = [p for p in read if p["replay_stop_s"] is not None]
    undecided = [p for p in read if p["same_trajectory_changed"] is None]
    replays = [p for p in window if p["twin"] and p.get("diverge_s") is None]
    early = [p["diverge_s"] for p in window if p.get("diverge_s") is not None]
    parted = (f"; the others part at {min(early):.2f}-{max(early):.2f} s after the opening (the same packing or not: "
              "runs on other machines and code versions do not repeat each other's bits), so beside its twin such a "
              "rerun is another realisation of the seed" if early else "")
    return (f"A rerun replays its twin only where their records agree: {len(replays)} of {len(window)} do{parted}. "
            "Read on its own trajectory (a reading added on 2026-12-25, after the twin comparison was seen), the 1 s "
            f"window would have stopped {len(later)} of the {len(read)} longer-window reruns earlier (a gap of 1 s "
            "or more between exits, followed by more exits" + (": " + "; ".join(
                f"{p['case'].split('/', 1)[1]} at {p['replay_stop_s']:.2f} s, {p['replay_spheres_after']} spheres after"
                for p in later) if later else "") + f"), and it changes the label of {len(changed)}" +
            (": " + "; ".join(f"{p['case'].split('/', 1)[1]} ({p['outcome']}, {p['shape'] or '-'} -> "
                              f"{p['replay_outcome']}, {p['replay_shape'] or '-'})" for p in changed) if changed else "")
            + (f"; undecided for {len(undecided)} still flowing at their cap (" + ", ".join(
                p["case"].split("/", 1)[1] for p in undecided) + ")" if undecided else "")
            + " (the outcome of a cut record is read from its residue alone; the arch test at the cut is not in the "
              "record).\n")


def stoprule_csv(summary):
    """Each stop-rule rerun beside its 1 s twin: both labels, T_d, t90, sim_end (s), whether the label changed."""
    cols = ["rerun", "kind", "stall_t_s", "exit_rule", "t_max_s", "outcome", "shape", "T_d_s", "t90_s", "sim_end_s",
            "twin", "twin_stall_t_s", "twin_exit_rule", "twin_outcome", "twin_shape", "twin_T_d_s", "twin_t90_s",
            "twin_sim_end_s", "label_changed", "stop_outcome", "twin_stop_outcome", "n_left", "twin_n_left", "restarted",
            "replay", "diverge_s", "replay_stop_s", "replay_spheres_after", "replay_outcome", "replay_shape", "replay_T_d_s",
            "same_trajectory_changed"]
    keys = ["case"] + cols[1:]
    return _csv(cols, [[x.get(k) for k in keys] for x in summary["stop_rule"]])


def labels_old_new_csv(summary):
    """Per cell: irregular seeds and outcomes of the old summary beside the classifier's."""
    cols = ["design", "cstarK", "vib_gamma", "n_old", "n_new", "irregular_old", "irregular_new", "paper_like_new",
            "outcomes_old", "outcomes_new", "shapes_new"]
    return _csv(cols, [[x["design"], x["cstarK"], x["vib_gamma"], x["n_old"], x["n_new"], x["irregular_old"],
                        x["irregular_new"], x["paper_like_new"], _counts(x["outcomes_old"]), _counts(x["outcomes_new"]),
                        _counts(x["shapes_new"])] for x in summary.get("labels_old_new") or []])


def csv_tables(summary):
    """{file name: CSV text} of the study's tables."""
    out = {"records.csv": records_csv(summary), "cells.csv": cells_csv(summary), "stoprule.csv": stoprule_csv(summary),
           "alpha.csv": alpha_csv(summary)}
    if summary.get("labels_old_new"):
        out["labels_old_new.csv"] = labels_old_new_csv(summary)
    return out


def _pct(x):
    return num(None if x is None else 100 * x, "{:+.0f}", DASH)


def vibration_lines(comparison):
    """The perturbation's differences in proportions (irregular with minus without) with their exact intervals."""
    if not comparison:
        return []
    out = ["| cell | seeds | irregular with | without | difference [95 %] | Fisher p |", "|---|---|---|---|---|---|"]
    for v in comparison:
        out.append(f"| {v['design']} c*K {v['cstarK']:g} Gamma {v['vib_gamma']:g} | "
                   f"{v['seeds']}{' (exploratory)' if v['exploratory'] else ''} | "
                   f"{v['irregular_with']}/{v['n_with']} | {v['irregular_without']}/{v['n_without']} | "
                   f"{_pct(v['difference'])} % [{_pct(v['difference_lo'])}, {_pct(v['difference_hi'])}] | "
                   f"{v['fisher_p']:.2f} |")
    return out


def alpha_csv(summary):
    """Alpha against c* K per design: records that did not arch, alpha median, lowest lower and highest upper 95 %
    bound, the fit's rmse in % of h_bed, how many fits describe their records, irregular records, fracosc classes."""
    cols = ["design", "cstarK", "n", "n_not_arched", "alpha_median", "alpha_min", "alpha_max", "alpha_lo95", "alpha_hi95",
            "rmse_pct_h_bed_min", "rmse_pct_h_bed_max", "n_described", "n_irregular", "n_fracosc_reading", "fracosc_classes"]
    rows = []
    for d, b in (summary.get("alpha") or {}).items():
        for c in b["cells"]:
            a, rm = c["alpha"], c["rmse_pct_h_bed"]
            rows.append([d if c["cstarK"] else b["dry"], c["cstarK"], c["n"], c["n_flowed"], a["median"], a["min"], a["max"],
                         c["alpha_lo2"], c["alpha_hi2"], rm["min"], rm["max"], c["n_described"], c["n_irregular"],
                         c["n_reading"], _counts(c["regimes"])])
    return _csv(cols, rows)


def alpha_lines(block):
    """One line per design: alpha against c* K with its 95 % bounds and the fit's rmse in % of h_bed."""
    out = []
    for d, b in (block or {}).items():
        bits = []
        for c in b["cells"]:
            if not c["n_flowed"] or c["alpha"]["median"] is None:
                continue
            rm = c["rmse_pct_h_bed"]
            star = "*" if c["n_described"] == c["n_flowed"] else ""
            span = f"{rm['min']:.1f}" if f"{rm['min']:.1f}" == f"{rm['max']:.1f}" else f"{rm['min']:.1f}-{rm['max']:.1f}"
            a, lo, hi = (num(v, FIXED[2], DASH) for v in (c["alpha"]["median"], c["alpha_lo2"], c["alpha_hi2"]))
            bits.append(f"{c['cstarK']:g}: {a}" + ("" if a == lo == hi else f" [{lo}, {hi}]") + f", {span} %{star}")
        out.append(f"- {d}: " + "; ".join(bits))
    return out


def report(summary):
    """Markdown of the study: the headline, the claims table, what each factor does, the perturbation, alpha, the
    stop rule; big tables are the CSVs of results/bridge-model."""
    cells = summary["cells"]
    out = ["# Bridge-model study: wall bridges, constant-volume bridges, vibration\n",
           summary["headline"] + "\n",
           "Generated by `python -m analysis.bridge_model` from results/bridge-model and results/transition. Every label "
           "is the discharge classifier's (`analysis/core/classify.py`; irregular = not arched and S-shaped, intermittent "
           "or a slowed body, never a tail or a wall film alone). Designs: SD Scholtès bridges + "
           "dry walls, SW Scholtès + wet walls, VD viscel-cap (constant-volume) + dry walls, VW viscel-cap + wet walls; "
           "c*K is the bridge strength (c* the liquid content, K the force factor); criteria: "
           "results/bridge-model/README.md.\n",
           "## Answers\n",
           f"A regime: >= {MIN_IRREGULAR} of >= {MIN_SEEDS} seeds of a cell; paper-like: residue <= 2 %, t90 >= 10x dry, "
           "S-shaped; a factor produces it where its cell shows it and the matched cell does not (full questions: "
           "the summary's `answers`).\n",
           "| question | answer | because |", "|---|---|---|"]
    out += [f"| {a.get('short') or a['question']} | **{a['answer']}** | {a['because']} "
            f"<!-- claim:{a['id']}={a['answer']} --> |" for a in summary["answers"]]
    out += ["", "## What each factor does\n"]
    out += [f"- {s}" for s in summary["factor_sentences"] if not s.startswith("Vibration")]
    out += ["", f"Pre-registered rule, its per-seed part the classifier's irregular: a factor is supported where a cell "
            f"with it has >= {MIN_IRREGULAR} of >= {MIN_SEEDS} irregular seeds and the matched cell without it has not; "
            "refuted where every band seed arches within 0.5 s or empties within 2x dry: " +
            "; ".join(f"{v['hypothesis']} {v['verdict']}" for v in summary["verdicts"]) + ". Bands (from the classifier's P(arch)): " +
            "; ".join(f"{d} c*K {', '.join(f'{x:g}' for x in b) or '-'}" for d, b in summary["bands"].items()) + ".\n"]
    out += ["## Perturbation (vibration)\n",
            "The verdict rests on seeds 1-5 (fixed in advance) of each vibrated cell and its matched cell; seeds 6-10 "
            f"of SD c*K 11.25 Gamma 0.2 are exploratory ({EXTENSION_NOTE}) and enter no verdict. Difference = "
            "irregular with minus without; exact conservative 95 % interval: Clopper-Pearson at level sqrt(0.95) "
            "each, combined as [lo1 - hi0, hi1 - lo0].\n", *vibration_lines(summary.get("vibration_comparison")), ""]
    out += ["## Alpha per design\n", (summary.get("alpha_sentence") or "") + " fracosc itself reads "
            f"{sum(b['n_reading'] for b in (summary.get('alpha') or {}).values())} of the "
            f"{sum(b['n_fitted'] for b in (summary.get('alpha') or {}).values())} fits as a reading. Per c*K, alpha "
            "median [lowest, highest 95 % bound], rmse in % of h_bed (* where eq. (8) describes every record):\n",
            *alpha_lines(summary.get("alpha")), ""]
    pairs = summary["stop_rule"]
    window = [p for p in pairs if p["kind"] == "stall window"]
    changed = [p for p in pairs if p["label_changed"]]
    capped = [p for p in pairs if p["twin"] and p["label_changed"] is None]
    out += ["## Stop rule\n", f"{len(window)} reruns with a longer stall window and "
            f"{len(pairs) - len(window)} with the outlet-crossing exit rule beside their 1 s twins "
            "(`results/bridge-model/stoprule.csv`); labels (outcome, shape) changed: " +
            ("; ".join(f"{p['case'].split('/', 1)[1]} ({p['twin_outcome']}, {p['twin_shape'] or '-'} -> {p['outcome']}, "
                       f"{p['shape'] or '-'})" for p in changed) or "none") +
            (f"; undecided ({len(capped)}: still flowing at a shorter t_max than the twin's): " +
             ", ".join(p["case"].split("/", 1)[1] for p in capped) if capped else "") + ".\n",
            same_trajectory_paragraph(window)]
    default = next((a for a in summary.get("answers", []) if a["id"] == "stop_rule.default"), None)
    if default:
        out += [f"The 1 s stall window stays the campaigns' default: {default['answer']} ({default['because']}).\n"]
    top, paper_range = physical_extremes(summary.get("physical_row", {}))
    if top and paper_range:
        out += ["## The calibrated bridge (K = 1) against the paper\n",
                f"At c* < 1 the paper's T is {paper_range[0]:.1f}-{paper_range[1]:.1f} x its dry T; the slowest K = 1 "
                f"record of any design here that did not arch took {top[0]:.2f} x its dry T_d ({top[1]}, c* {top[2]}).\n"]
    n_irr = sum(c["n_irregular_seeds"] for c in cells.values())
    old = summary.get("labels_old_new") or []
    out += ["## Tables\n",
            f"- `results/bridge-model/cells.csv`: {len(cells)} cells (design, c*K, Gamma): outcome and shape counts, "
            f"P(arch) [95 %], t90/dry, T_d/dry, residue %, wall share; {n_irr} irregular seeds in all.",
            f"- `results/bridge-model/records.csv`: {len(summary['records'])} records with their labels.",
            "- `results/bridge-model/stoprule.csv`: the stop-rule reruns beside their twins.",
            "- `results/bridge-model/alpha.csv`: alpha per design and c*K, its 95 % bounds, the fit's rmse in % of h_bed.",
            (f"- `results/bridge-model/labels_old_new.csv`: per cell, the old summary's irregular seeds "
             f"({sum(x['irregular_old'] or 0 for x in old)}) and outcomes beside the classifier's ({n_irr})."
             if old else "- labels_old_new.csv: the old summary was not at hand."),
            "- Dry controls: " + "; ".join(f"{'Hertz-Mindlin (SD, SW)' if k == 'S' else 'viscel-cap (VD, VW)'} "
                                            f"T_d {num(d['T_d_s'], FIXED[2], DASH)} s, t90 {num(d['t90_s'], FIXED[2], DASH)} s "
                                            f"({d['n']} seeds)" for k, d in summary["dry_reference"].items()) + "."]
    return "\n".join(out) + "\n"


COLORS = {"empty": "#4daf4a", "wall film": "#1f78b4", "still flowing": "#ff7f00", "arched": "#e41a1c"}
DRY_X = 0.05          # c*K axis position of the dry controls in the alpha panels (log axis: 0 cannot be drawn)


def figure(summary, path):
    """Per design, side by side: top, t90 / dry t90 of each record that did not arch (arched: at the top), coloured
    by the classifier's outcome, irregular records ringed; middle, P(arch) per cell with its Clopper-Pearson 95 %
    interval (vibrated cells: triangles); bottom, alpha (paper's observable) with its 95 % profile interval, filled
    where eq. (8) describes the record (rmse <= 3 % of h_bed), hollow where it does not (no reading)."""
    fig, axes = plt.subplots(3, 4, figsize=(13, 8.0), sharex=True, sharey="row")
    ratios = [r["t90_over_dry"] for r in summary["records"] if r["t90_over_dry"] is not None and r["outcome"] != "arched"]
    top = max([5.0] + [1.1 * x for x in ratios])
    fits = summary.get("fits") or {}
    for k, d in enumerate(DESIGNS):
        ax, bx, cx = axes[0, k], axes[1, k], axes[2, k]
        rows = [r for r in summary["records"] if r["design"] == d]
        for r in rows:
            y = r["t90_over_dry"] if r["outcome"] != "arched" and r["t90_over_dry"] is not None else top - 0.5
            ax.scatter(max(r["cstarK"], 0.1), y, c=COLORS.get(r["outcome"], "k"), s=22,
                       marker="v" if r["vib_gamma"] else "o", edgecolors="k" if r["irregular"] else "none",
                       linewidths=1.0 if r["irregular"] else 0.0)
        for c in summary["cells"].values():
            if c["design"] == d:
                x = max(c["cstarK"], 0.1)
                bx.errorbar(x, c["p_arch"], yerr=[[c["p_arch"] - c["p_arch_lo"]], [c["p_arch_hi"] - c["p_arch"]]],
                            fmt="v" if c["vib_gamma"] else "o", color="C1" if c["vib_gamma"] else "k", ms=4, capsize=2)
        ax.axhline(classify.SLOWED_T90, ls=":", c="grey", lw=0.8)
        ax.set_xscale("log")
        ax.set_title(f"{d} ({len(rows)} records)", fontsize=9)
        cx.set_xlabel("c* K")
        if d not in ALPHA_DESIGNS:
            cx.text(0.5, 0.5, "alpha: the transition study", transform=cx.transAxes, ha="center", fontsize=8, color="0.4")
            continue
        for r in summary["records"]:
            f = _paper_fit(fits, r["case"])
            if (r["design"] not in (d, ALPHA_DESIGNS[d]) or r["vib_gamma"] or f.get("alpha") is None
                    or r["outcome"] not in ("empty", "wall film") or f.get("partial")):
                continue
            iv = (f.get("intervals") or {}).get("alpha") or {}
            lo, hi = iv.get("lo2"), iv.get("hi2")
            yerr = None if lo is None or hi is None else [[f["alpha"] - lo], [hi - f["alpha"]]]
            good = f.get("rmse") is not None and r.get("h_bed_m") and f["rmse"] / r["h_bed_m"] <= DESCRIBES_RMSE
            color = "#e41a1c" if r["irregular"] else "k"
            cx.errorbar(r["cstarK"] or DRY_X, f["alpha"], yerr=yerr, fmt="o", color=color,
                        mfc=color if good else "none", ms=4, capsize=2, lw=0.8)
        cx.text(DRY_X, 0.05, "dry", ha="center", fontsize=7, color="0.4")
    axes[0, 0].set_ylabel("t90 / dry t90 (arched: top)")
    axes[0, 0].set_ylim(0, top)
    axes[1, 0].set_ylabel("P(arch), 95 % interval")
    axes[1, 0].set_ylim(-0.05, 1.05)
    axes[2, 0].set_ylabel("alpha (hollow: eq. 8 misfit)")
    axes[2, 0].set_ylim(0, 1.05)
    handles = [plt.Line2D([], [], marker="o", ls="", c=c, label=o) for o, c in COLORS.items()]
    handles.append(plt.Line2D([], [], marker="o", ls="", mfc="w", mec="k", label="irregular (ringed)"))
    fig.legend(handles=handles, loc="upper center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    save_figure(fig, Path(path).parent, Path(path).stem, exts=("png",), dpi=110, bbox_inches=None)


def alpha_fit_figure(summary, folders, fracosc, path, most=6):
    """Fig. 7 for the irregular records: each one's mass-equivalent loss / its final value against t/T beside its
    eq. (8) fit (fracosc.solve at the fitted alpha, beta*), and a dry control of the same family, so that an
    alpha can be read beside how well eq. (8) follows the record."""
    fits = summary.get("fits") or {}
    chosen = [r["case"] for r in summary["records"] if r["irregular"] and r["case"] in fits
              and _paper_fit(fits, r["case"]).get("alpha") is not None][:most]
    dry = [r["case"] for r in summary["records"] if r["design"] == "dry-V" and r["case"] in fits][:1]
    cases = dry + chosen
    fig, axes = plt.subplots(1, max(len(cases), 1), figsize=(2.6 * max(len(cases), 1), 3.0), sharey=True,
                             squeeze=False)
    for ax, case in zip(axes[0], cases):
        folder, name = case.split("/", 1)
        rec = records.read_case(Path(folders[folder]) / name)
        s_, f = observables.series(rec, observables.PAPER_OBSERVABLE, "whole"), _paper_fit(fits, case)
        ax.plot(s_["t"] / s_["t_end"], s_["y"] / s_["y_end"], ".", ms=2, c="0.3", label="DEM")
        if f.get("alpha") is not None:
            curve = fracosc.solve(f["alpha"], f["beta"], N=400, T=1.0, h_end=1.0)
            ax.plot(curve.t, curve.h, c="#e41a1c", lw=1.2, label=f"eq. (8): alpha {f['alpha']:.2f}")
            h_bed = rec.meta.get("h_bed_m")
            if h_bed:
                ax.text(0.03, 0.93, f"rmse {100 * f['rmse'] / h_bed:.1f} % of h_bed", transform=ax.transAxes, fontsize=7)
        ax.set_title(f"{name}\nT = {rec.T:.2f} s", fontsize=7)
        ax.set_xlabel("t / T")
        ax.legend(fontsize=6, loc="lower right", frameon=False)
    axes[0, 0].set_ylabel("mass loss / its final value")
    fig.tight_layout()
    save_figure(fig, Path(path).parent, Path(path).stem, exts=("png",), dpi=110, bbox_inches=None)
