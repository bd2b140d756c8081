"""Render the transition summary (`transition.analyse`, results/transition_summary.json): the
report sections and the figures fig_parch, fig_regime_map and fig8a_alpha_seeds. Reads only the
summary dict; computes nothing of the study (beside report.py and figures.py).
"""
from matplotlib.patches import Rectangle

from ..alpha import render as observables_render
from ..core import paper, records
from ..core.figure import note, plt, save_figure
from ..core.text import num, table
from ..sweep.figures import shade_regimes
from .compute import (ARCHED, BULK_FRACTION, EMPTIED, OUTCOME_ORDER, SLOW_FACTOR,
                         _cell_key, _parse_cell_key, k_text, values_text)


# ----------------------------------------------------------------------------- report sections
def _spread_text(s, fmt="{:.2f}"):
    if not s or not s.get("n"):
        return "n/a"
    text = fmt.format(s["median"])
    if s["n"] > 1 and fmt.format(s["min"]) == fmt.format(s["max"]):
        text += f" (all {s['n']})"
    elif s["n"] > 1:
        text += f" ({fmt.format(s['min'])}-{fmt.format(s['max'])}; IQR {fmt.format(s['q25'])}-{fmt.format(s['q75'])})"
    return text


def _counts_text(counts):
    short = {"empty": "empty", "empty-with-residue": "residue", records.CENSORED: "censored",
             "arched": "arched", "blocked": "blocked"}
    return ", ".join(f"{k} {short.get(o, o)}" for o, k in counts.items()) or "none"


def _records_section(s):
    """The records of the study: folders, time steps, the campaign, refused and synthetic records."""
    out = ["## Transition over seeds: records\n",
           f"{s['n_records']} record(s) in the study from `{s['folders']['transition']}` (stall window "
           f"{num(s['stall_t_s'], '{:g}')} s), {s['n_reruns']} stop-rule rerun(s), {s['n_dry_variants']} dry-"
           f"sensitivity record(s) from `{s['folders']['dry_sensitivity']}`. K is the bridge force factor "
           "(inputs.capillary.force_factor; K = 1 is the calibration); c* = 0 records are dry (no bridges) and "
           "serve every K. Statistics: P(arch) with exact Clopper-Pearson 95 % intervals; T_d median (min-max; "
           "IQR) over emptied seeds; a case still flowing at t_max is censored (T_d > t_max), counted, never "
           "dropped. Definitions: `analysis/transition/compute.py` and the summary's `definitions`.\n"]
    dts = sorted({x["dt_s"] for x in s["records"] if x.get("dt_s") is not None})
    if len(dts) > 1:
        out.append("Time steps of the study records: " + ", ".join(
            f"{dt:g} s ({sum(1 for x in s['records'] if x.get('dt_s') == dt)} records)" for dt in dts)
            + " (mixed: see the time-step study, results/bench/dt-study, for what that changes).\n")
    if s.get("campaign_tables"):
        tabs = s["campaign_tables"]
        done = ", ".join(t["table"] for t in tabs if t["done"] == t["planned"])
        part = ", ".join(f"{t['table']} ({t['done']}/{t['planned']})" for t in tabs if 0 < t["done"] < t["planned"])
        todo = ", ".join(t["table"] for t in tabs if t["done"] == 0)
        out.append(f"Campaign (`yade_scripts/tables/transition.sh`): {sum(t['done'] for t in tabs)} of "
                   f"{sum(t['planned'] for t in tabs)} planned cases have a record."
                   + (f" Complete: {done}." if done else "") + (f" Partly run: {part}." if part else "")
                   + (f" Not run yet: {todo}." if todo else "") + "\n")
    if s["refused"]:
        out.append("Refused records:\n")
        out += [f"- `{k}`: {v}" for k, v in sorted(s["refused"].items())]
        out.append("")
    if s["problems"] and not s["refused"]:
        out += [f"- {p}" for p in s["problems"]] + [""]
    synth = [x["case"] for x in s["records"] if x.get("synthetic")]
    if synth:
        out.append(f"**WARNING: SYNTHETIC records in the transition study: {', '.join(synth)} (NOT DEM).**\n")
    return out


def _cells_section(s):
    """P(arch), T_d and stalls per (K, c*) cell."""
    out = []
    rows = []
    for c in s["cells"]:
        st = c["stalls"]
        rows.append([k_text(c["K"]), f"{c['cstar']:g}", c["n"], _counts_text(c["counts"]), c["P_arch"]["text"],
                     _spread_text(c["T_d"]), _spread_text(c["T_d_over_dry"]),
                     ", ".join(c["censored_T_d_text"]) or "-",
                     f"{st['n_total']} ({', '.join(str(k) for k in st['n_per_seed'])})",
                     _spread_text(st["stalled_s"]), _spread_text({k: (None if v is None else 100 * v) if k != "n" else v
                                                                   for k, v in st["fraction"].items()}, "{:.1f}"),
                     f"{c['n_irregular']}/{c['n']}"])
    out.append("## Transition: P(arch), T_d and intermittency per (K, c*)\n")
    out.append(table(["K", "c*", "seeds", "outcomes", "P(arch) [95 % CI]", "T_d (s) median (min-max; IQR)",
                       "T_d / dry T_d", "censored", "stalls >= 0.05 s (per seed)", "stalled time (s)",
                       "% of time stalled", "irregular"], rows) if rows else "(no transition record yet)\n")
    out.append(f"Stalls are counted on the bulk discharge (until at most {100 * BULK_FRACTION:.0f} % of the spheres "
               "are left), as a measure; the irregular label is the classifier's (analysis/core/classify.py: a "
               "slowed body, intermittent or S-shaped discharge, not arched). Figure: `figures/fig_parch.png`.\n")
    return out


def _regime_section(s):
    """The regime map and the irregular-regime answer (with its claim marker)."""
    out = []
    out.append("## Transition: regime map and the irregular regime\n")
    exists = s["irregular"]["exists"]
    answer = "open" if exists is None else "yes" if exists else "no"
    out.append("**Does any (c*, K) cell show an irregular discharge (a slowed body, intermittent or S-shaped) in at "
               f"least 3 of its at least 5 seeds?** {s['irregular']['sentence']} "
               f"<!-- claim:transition.irregular={answer} -->\n")
    out.append("Map: `figures/fig_regime_map.png` (each cell: the fractions of the outcomes over its seeds; "
               "a thick outline marks a cell with an irregular record).\n")
    return out


def _alpha_section(s):
    """alpha(c*) over seeds (Fig. 8a)."""
    out = []
    out.append("## Transition: alpha(c*) over seeds (Fig. 8a)\n")
    rows = []
    for c in s["cells"]:
        per = "; ".join(f"s{a['seed']} {a['alpha']:.3f}±{num(a['alpha_se'], '{:.2g}')}"
                        + ("" if a["outcome"] in EMPTIED else f" ({'arched' if a['outcome'] in ARCHED else 'cens.'})")
                        for a in c["alpha_per_seed"])
        lam = ("; ".join(f"s{x['seed']} {x['lam']:.3g}±{num(x['lam_se'], '{:.2g}')}" for x in c["lam_per_seed"])
               or "not identified")
        rows.append([k_text(c["K"]), f"{c['cstar']:g}", f"{c['n_fitted']}/{c['n']}", _spread_text(c["alpha"], "{:.3f}"),
                     num(c["alpha_se"]["median"], "{:.2g}"), per or "-", lam])
    out.append(table(["K", "c*", "fitted", "alpha median (min-max; IQR)", "median se", "per seed (alpha ± se)",
                       "lambda (sect4) where identified"], rows) if rows else "(no fits)\n")
    out.append("Fits only of the flowing discharge (fracosc.fit, linearised standard errors, no profile "
               "likelihood): emptied records on t/T with h*(1) = h_bed; arched records up to the arrest (the last "
               "sphere exit) as partial records with h*(T) = h_bed; censored records as partial records. The "
               "arrest is the outcome 'arched', not an alpha. Figure: `figures/fig8a_alpha_seeds.png`.\n")
    return out


def _forecast_section(s):
    """The observables section and the arch forecast on held-out seeds."""
    out = []
    out += observables_render.report_section(s.get("observables"))
    out.append("## Transition: arch forecast from the first part of a record (held-out seeds)\n")
    rows = []
    for f in s["forecast"]:
        rows.append([f["basis"], f"{100 * f['fraction']:.0f} %", f"{f['feature']} ({f.get('arch_when', 'below')})",
                     f"{f['n_scored']} ({f['n_arched']} arched, {f['n_not_arched']} not)",
                     f["hit_rate"]["text"], f["false_alarm_rate"]["text"],
                     f"{f['n_no_forecast']} ({f['n_arched_before_point']} arched before)",
                     num(f["threshold_all_seeds"], "{:.3g}")])
    out.append(table(["basis", "first", "feature (arch when)", "scored records", "hit rate: hits/arched [95 % CI]",
                       "false-alarm rate: alarms/unarched [95 % CI]", "no forecast", "threshold (all seeds)"], rows)
               if rows else "(no records)\n")
    out.append("Basis 'mass': the forecast is made when the stated fraction of the initial mass has left the silo "
               "(what an operator knows); 'time': at that fraction of the record's flowing time (retrospective). "
               "Features: 'rate' = discharged fraction of the initial mass per second so far (the rule: arch when "
               "below the threshold); 'alpha' = eq. (8) fitted to the discharged mass so far (arch when below); "
               "'beta' = beta* of the same fit (arch when above); 'delay' = the start-up delay, the time until the "
               "first 10 % of the mass has left (arch when above). "
               "The threshold is learnt on the other seeds (maximum of hit rate minus false-alarm rate) and "
               "scored on the held-out seed, for every seed in turn. 'undefined' means there was no record of "
               "that class to score, not a rate of 0. An arched record that arched before the forecast point "
               "got no forecast (no warning in time).\n")
    return out


def _dry_section(s):
    """The dry T_d against the contact parameters."""
    out = []
    ds = s["dry_sensitivity"]
    out.append("## Transition: dry T_d sensitivity to the contact parameters\n")
    rows = [["base (study, c* = 0)", _vals(ds["base"]["values"]), ", ".join(f"s{k}: {v}" for k, v in
                                                                             ds["base"]["T_d_per_seed"].items()),
             num(ds["base"]["T_d_mean_s"], "{:.3f}"), "-", "yes" if ds["base"]["in_band"] else "no"]]
    for r in ds["rows"]:
        rows.append([r["variant"], _vals(r["values"]) + f" (base {_vals(r['base_values'])})",
                     ", ".join(f"s{k}: {v}" for k, v in r["T_d_per_seed"].items()),
                     num(r["T_d_mean_s"], "{:.3f}") + ("" if r["n_emptied"] == r["n"] else
                                                      f" ({r['n_emptied']} of {r['n']} emptied)"),
                     (f"{r['change_s']:+.3f} s ({r['change_pct']:+.0f} %)" if r["change_s"] is not None else "n/a"),
                     "yes" if r["in_band"] else "no"])
    out.append(table(["variant", "parameter value", "T_d per seed", "mean T_d (s)", "change vs base",
                       f"in {ds['band_s'][0]:.2f}-{ds['band_s'][1]:.2f} s"], rows))
    out.append(ds["sentence"] + "\n")
    return out


def _stop_rule_section(s):
    """Each stop-rule rerun beside its twin."""
    out = []
    sr = s["stop_rule"]
    out.append("## Transition: the stop rule does not decide the outcome\n")
    if sr["rows"]:
        out.append(table(["rerun", "stall window (s)", "outcome", "T_d", "n_left", "twin", "twin window (s)",
                           "twin outcome", "twin T_d", "same"], [[r["case"], num(r["stall_t_s"], "{:g}"), r["outcome"], r["T_d_text"], r["n_left"],
                            r["twin"] or "none", num(r["twin_stall_t_s"], "{:g}"), r["twin_outcome"] or "-",
                            r["twin_T_d_text"] or "-", {True: "yes", False: "NO", None: "-"}[r["same_outcome"]]]
                           for r in sr["rows"]]))
    out.append(sr["sentence"] + "\n")
    return out


def report_sections(summary, figures_written=()):
    """Markdown sections of the report (a list of strings)."""
    s = summary
    out = []
    for section in (_records_section, _cells_section, _regime_section, _alpha_section, _forecast_section,
                    _dry_section, _stop_rule_section):
        out += section(s)
    out.append(f"Transition analysis: {s['n_records'] + s['n_reruns']} record(s) "
               "(fits reused from the previous summary where the inputs are byte-identical).\n")
    if figures_written:
        out.append("Transition figures: " + ", ".join(f"`{p}`" for p in figures_written) + "\n")
    return out


def _vals(values):
    """transition.values_text, '-' when there is no value."""
    return values_text(values) or "-"


# ----------------------------------------------------------------------------- figures
OUTCOME_COLORS = {"empty": "#4daf4a", "empty-with-residue": "#b8e186", records.CENSORED: "#ff7f00",
                  "arched": "#e41a1c", "blocked": "#984ea3"}


def _k_colors(Ks):
    cmap = plt.get_cmap("viridis")
    Ks = sorted(k for k in Ks if k is not None)
    return {k: cmap(0.1 + 0.8 * i / max(len(Ks) - 1, 1)) for i, k in enumerate(Ks)}


def fig_parch(summary, figures_dir):
    """P(arch) against c* per K with the Clopper-Pearson 95 % bars."""
    fig, ax = plt.subplots(figsize=(6.5, 4.3))
    cl = summary["cells"]
    Ks = sorted({c["K"] for c in cl if c["K"] is not None})
    colors = _k_colors(Ks)
    dry = [c for c in cl if c["K"] is None]
    offsets = {k: 0.008 * (i - (len(Ks) - 1) / 2) for i, k in enumerate(Ks)}
    single = False
    for K in Ks:
        sel = sorted([c for c in cl if c["K"] == K] + dry, key=lambda c: c["cstar"])
        x = [c["cstar"] + (offsets[K] if c["K"] is not None else 0.0) for c in sel]
        p = [c["P_arch"]["p"] for c in sel]
        ax.plot(x, p, "-", color=colors[K], lw=1, alpha=0.8)
        # a bar only where there are seeds to bound: one seed's interval spans nearly [0, 1] and hides the rest
        many = [c for c in sel if c["n"] > 1 and c["K"] is not None]     # the dry cell: drawn once, below
        if many:
            ax.errorbar([c["cstar"] + offsets[K] for c in many], [c["P_arch"]["p"] for c in many],
                        yerr=[[c["P_arch"]["p"] - c["P_arch"]["lo"] for c in many],
                              [c["P_arch"]["hi"] - c["P_arch"]["p"] for c in many]],
                        fmt="o", color=colors[K], capsize=2.5, ms=5, elinewidth=1)
        one = [c for c in sel if c["n"] == 1 and c["K"] is not None]
        single = single or bool(one)
        ax.plot([c["cstar"] + offsets[K] for c in one], [c["P_arch"]["p"] for c in one], "o", mfc="white",
                color=colors[K], ms=5)
        seeds = sorted({c["n"] for c in sel if c["K"] == K})
        ax.plot([], [], "o-", color=colors[K], ms=5, lw=1, mfc="white" if seeds == [1] else colors[K],
                label=f"K = {K:g} ({'/'.join(map(str, seeds))} seed{'' if seeds == [1] else 's'})")
    if dry:
        c = dry[0]
        ax.errorbar([0], [c["P_arch"]["p"]], yerr=[[c["P_arch"]["p"] - c["P_arch"]["lo"]],
                                                  [c["P_arch"]["hi"] - c["P_arch"]["p"]]], fmt="ko", capsize=3,
                    ms=5, zorder=5, label=f"dry, c* = 0 ({c['n']} seeds)")
    if not cl:
        note(ax, "no transition record yet")
    ax.set_xlabel("dimensionless capillary cohesion c* (-)")
    ax.set_ylabel("P(arch) over seeds (-)")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlim(-0.04, 1.04)
    ax.set_title("P(arch) per c* and bridge force factor K; bars: exact 95 % (Clopper-Pearson)\n"
                 "c* = 0 is the dry case (no bridges), shared by every K", fontsize=9)
    if single:
        ax.plot([], [], "o", mfc="white", color="0.4", ms=5, label="a cell of one seed (open): no bar,\n"
                "its 95 % interval is [0, 0.97] or [0.03, 1]")
    if Ks:                                  # beside the axes: inside it hides the interval bars
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    return save_figure(fig, figures_dir, "fig_parch")


def fig_regime_map(summary, figures_dir):
    """The c* x K map: each cell a bar split into its outcome fractions; irregular cells outlined."""
    cl = summary["cells"]
    plan = [_parse_cell_key(k) for k in summary.get("planned_cells") or []]
    Ks = sorted({c["K"] for c in cl if c["K"] is not None} | {K for K, _ in plan if K is not None})
    rows_ = Ks + ([None] if any(c["K"] is None for c in cl) or any(K is None for K, _ in plan) else [])
    cs = sorted({c["cstar"] for c in cl} | {c for _, c in plan})
    # sized for half a page width: a cell about 0.42 in square, the legend below the map
    fig, ax = plt.subplots(figsize=(min(7.5, max(5.0, 0.42 * len(cs) + 1.2)), max(3.0, 0.42 * len(rows_) + 1.9)))
    if not cl:
        note(ax, "no transition record yet")
    irregular = set(summary["irregular"].get("cells") or [])
    planned = set(summary.get("planned_cells") or [])
    for j, K in enumerate(rows_):
        for i, c in enumerate(cs):
            cell = next((x for x in cl if x["K"] == K and x["cstar"] == c), None)
            if cell is None:
                if (K is None) != (c == 0):      # the dry row has only c* = 0; K rows start at c* > 0
                    continue
                if planned and _cell_key(K, c) not in planned:
                    continue                     # not in the campaign tables: left blank
                ax.add_patch(Rectangle((i + 0.05, j + 0.05), 0.9, 0.9, facecolor="none", edgecolor="0.8",
                                       hatch="///", lw=0.5))
                continue
            y0 = j + 0.05
            for outcome in OUTCOME_ORDER:
                k = cell["counts"].get(outcome, 0)
                if k:
                    h = 0.9 * k / cell["n"]
                    ax.add_patch(Rectangle((i + 0.05, y0), 0.9, h, facecolor=OUTCOME_COLORS[outcome],
                                           edgecolor="white", lw=0.5))
                    y0 += h
            edge = "k" if cell["key"] in irregular else "0.5"
            ax.add_patch(Rectangle((i + 0.05, j + 0.05), 0.9, 0.9, facecolor="none", edgecolor=edge,
                                   lw=2.5 if cell["key"] in irregular else 0.6))
            label = f"n={cell['n']}"
            if cell["T_d_over_dry"]["n"]:
                label += f"\n{cell['T_d_over_dry']['median']:.2f}x"
            if cell["key"] in irregular:
                label += "\nIRREG."
            ax.text(i + 0.5, j + 0.5, label, ha="center", va="center", fontsize=6.5, color="k", linespacing=1.0)
    ax.set_xlim(0, max(len(cs), 1))
    ax.set_ylim(0, max(len(rows_), 1))
    ax.set_xticks([i + 0.5 for i in range(len(cs))])
    ax.set_xticklabels([f"{c:g}" for c in cs], fontsize=7.5, rotation=90 if len(cs) > 12 else 0)
    ax.set_yticks([j + 0.5 for j in range(len(rows_))])
    ax.set_yticklabels(["dry" if K is None else f"K = {K:g}" for K in rows_], fontsize=7.5)
    ax.set_xlabel("c* (-)", fontsize=9)
    ax.set_ylabel("bridge force factor K (K = 1: calibration)", fontsize=8)
    handles = [Rectangle((0, 0), 1, 1, facecolor=OUTCOME_COLORS[o], label=o) for o in OUTCOME_ORDER
               if any(o in c["counts"] for c in cl)]
    handles.append(Rectangle((0, 0), 1, 1, facecolor="none", edgecolor="k", lw=2.5,
                             label="irregular: slowed body, intermittent or S-shaped"))
    handles.append(Rectangle((0, 0), 1, 1, facecolor="none", edgecolor="0.8", hatch="///",
                             label="planned, no record yet" if planned else "no record"))
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    ax.set_title("Outcome fractions over seeds per (c*, K)\ntext: seeds n, median T_d / dry T_d", fontsize=9)
    ax.set_aspect("auto")
    fig.tight_layout()
    return save_figure(fig, figures_dir, "fig_regime_map")


def fig8a_alpha_seeds(summary, figures_dir, fracosc=None):
    """alpha against c* per K: every seed (with its fit se) and the median with the seed range."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    cl = summary["cells"]
    Ks = sorted({c["K"] for c in cl if c["K"] is not None})
    colors = _k_colors(Ks)
    colors[None] = "k"
    offsets = {k: 0.012 * (i - (len(Ks) - 1) / 2) for i, k in enumerate(Ks)}
    offsets[None] = 0.0
    any_pt = False
    for K in [None] + Ks:
        sel = sorted([c for c in cl if c["K"] == K and c["n_fitted"]], key=lambda c: c["cstar"])
        if not sel:
            continue
        any_pt = True
        for c in sel:
            for a in c["alpha_per_seed"]:
                open_ = a["outcome"] not in EMPTIED
                ax.errorbar([c["cstar"] + offsets[K] + 0.004], [a["alpha"]], yerr=[a["alpha_se"] or 0], fmt="." if
                            not open_ else "^", color=colors[K], mfc="none" if open_ else colors[K], alpha=0.6,
                            ms=4 if not open_ else 5, elinewidth=0.6, capsize=1.5)
        x = [c["cstar"] + offsets[K] for c in sel]
        med = [c["alpha"]["median"] for c in sel]
        err = [[m - c["alpha"]["min"] for m, c in zip(med, sel)], [c["alpha"]["max"] - m for m, c in zip(med, sel)]]
        ax.errorbar(x, med, yerr=err, fmt="s-", color=colors[K], mfc="none", mew=1.5, ms=8, lw=1.0, capsize=4,
                    elinewidth=2, alpha=0.8, label=("dry" if K is None else f"K = {K:g}")
                    + ": median (open square), bar = seed min-max")
    ax.plot([0], [paper.ALPHA_DRY], "r*", ms=12, label=f"paper: alpha = {paper.ALPHA_DRY} at c* = 0")
    ax.axhline(paper.ALPHA_BLOCKED, color="r", ls="--", lw=1, label=f"paper: blockage at alpha = {paper.ALPHA_BLOCKED}")
    ax.plot([], [], "k.", label="one seed, fit se (filled: emptied)")
    ax.plot([], [], "k^", mfc="none", label="one seed, flowing part of an arched\nor censored record")
    if not any_pt:
        note(ax, "no fitted transition record")
    shade_regimes(ax, fracosc)
    ax.set_xlim(-0.04, 1.04)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("dimensionless capillary cohesion c* (-)")
    ax.set_ylabel("fractional order alpha of eq. (8) (-)")
    ax.set_title("Fig. 8a over seeds: alpha of the mass-equivalent height loss h_bed (1 - m/m0) of the flowing "
                 "discharge per c* and K", fontsize=9)
    ax.legend(fontsize=6.5, loc="lower left")
    fig.tight_layout()
    return save_figure(fig, figures_dir, "fig8a_alpha_seeds")


def make_figures(summary, figures_dir, fracosc=None):
    """The transition figures (PNG and PDF) and the observables' alpha/beta* figure; the paths written."""
    return (fig_parch(summary, figures_dir) + fig_regime_map(summary, figures_dir)
            + fig8a_alpha_seeds(summary, figures_dir, fracosc)
            + observables_render.figure(summary.get("observables"), figures_dir))
