"""results/jenike.md, figures/fig_jenike.png and the FINDINGS sentence of the Jenike study, rendered from
the summary compute.py computes (`python -m analysis.jenike` writes all three)."""
import math
from pathlib import Path

from ..core import paper
from ..core.figure import plt, save_figure
from ..core.text import DASH, FIXED, num
from ..findings.claims import jenike as jenike_claim
from .compute import DESIGNS, DESIGNS_CSTAR_K
from .materials import KNOWN_BOX_SEEDS, SCENE_LAWS
from .outlets import OUTLET_CSTAR, OUTLET_MIN_SEEDS, OUTLET_MIXED_SEEDS, dem_outlet_bounds


#: outlets narrower than this many particle diameters clog by discreteness (the clogging literature)
DISCRETE_BELOW_D = 10.0


def short_verdict(verdict):
    """A comparison verdict without the seeds it still waits for: 'pending (...; so far: x)' -> 'pending, so far x'."""
    if verdict.startswith("pending") and "so far: " in verdict:
        return "pending, so far " + verdict.rsplit("so far: ", 1)[1].removesuffix(")")
    return verdict


def _b_dem_text(row):
    """b_DEM of a comparison row in words: its value, or the bound when every width had one outcome."""
    if row["b_DEM_m"] is not None:
        return f"{cm(row['b_DEM_m'])} cm"
    lo, hi = row["b_DEM_68_m"]
    return f"< {cm(hi)} cm" if not lo else f"> {cm(lo)} cm"


def _gap(row):
    """The gap, e.g. '5.1 times b_DEM; ', of a row with a fitted b_DEM; else an empty string."""
    return f"{row['ratio']:.1f} times b_DEM; " if row.get("ratio") else ""


def sentence(summary):
    """The study's answer in one sentence (results/FINDINGS.md), from the summary: Jenike's b_crit on the
    silo's own law, the DEM's b_DEM and the verdict per c* K, the dry control, the known answers, the designs'
    verdicts."""
    ms = sorted((m for m in summary["materials"] if m.get("b_crit") and m["law"] in SCENE_LAWS and m["cstar_K"] > 0),
                key=lambda m: m["cstar_K"])
    if not ms:
        return "Jenike's b_crit has no wet flow function yet."
    outlet = f"the Fig. 1 outlet is {cm(summary['hopper']['b_outlet_m'])} cm"
    rows = summary.get("comparison") or []
    if rows:
        out = (f"Jenike's rule fed the DEM's own flow functions ({outlet}) asks, against the DEM silo's critical "
               "outlet b_DEM, for " + ", ".join(f"{cm(r['b_crit_m'])} cm at c* K {r['cstar_K']:g} against "
                                                 f"{_b_dem_text(r)} ({_gap(r)}{short_verdict(r['verdict'])})"
                                                 for r in rows))
    else:
        bc = [m["b_crit"]["b_crit"] for m in ms]
        out = (f"Jenike's rule fed the DEM's own flow functions asks for an outlet of {cm(min(bc))}-{cm(max(bc))} cm "
               f"at c* K = {ms[0]['cstar_K']:g}-{ms[-1]['cstar_K']:g} ({outlet})")
    for r in summary.get("dry_control") or []:
        out += (f"; the dry packing at {r['width_m'] * 100:g} cm arched in {r['dry'][0]} of {r['dry'][1]} seeds "
                f"against {r['wet'][0]} of {r['wet'][1]} at c* K {r['cstar_K']:g} (p = {r['fisher_p']:.2f}: "
                f"{r['reading'].split(':')[0]})")
    known = summary.get("known_answer")
    if known:
        ok = known["delta_ok"] and known["sigma_c_ok"]
        out += (f"; the procedure's cohesionless known answer is {'met' if ok else 'not met'} in the "
                f"{known['box_m'] * 1000:g} mm box")
        for k in summary.get("known_answer_other_boxes") or []:
            out += (f" and {'met' if k['delta_ok'] and k['sigma_c_ok'] else 'not met'} in the {k['box_m'] * 1000:g} mm"
                    + (f" ({k['reading']['text']})" if k.get("reading") else ""))
    designs = summary.get("designs") or []
    if designs:
        out += (f"; on the bridge-model designs at c* K {DESIGNS_CSTAR_K:g}: "
                + ", ".join(f"{r['design']} {r['verdict'].split(' (')[0]}" for r in designs))
    return out + "."


def cm(x):
    """A width in m as cm with 2 decimals; None (an open side) as "open"."""
    return "open" if x is None else f"{x * 100:.2f}"


def _steady_state_lines(k, tol):
    """The known answer's diagnostic beside its criterion: the pre-shear's steady-state angle against the
    peak angle, and the failure points' excess over the steady line that inflates delta."""
    ss = k.get("steady_state")
    if not ss:
        return []
    d = ss["phi_ss_deg"] - k["peak_phi_deg"]
    pts = ", ".join(f"{p['excess_deg']:+.1f} +- {p['se_deg']:.1f} deg at sigma / sigma_pre = {p['sigma_over_pre']:.2f}"
                    for p in ss["points"])
    return [f"- Why (a diagnostic, not the criterion): the pre-shear's own steady-state angle atan(tau_pre / sigma_pre) "
            f"is {ss['phi_ss_deg']:.1f} +- {ss['phi_ss_se_deg']:.1f} deg, {d:+.1f} deg from the peak angle "
            f"({'within' if abs(d) <= tol else 'outside'} the {tol:g} deg of the criterion). The failure points of "
            f"the consolidated packing lie above that steady line by {pts}"
            + (f"; sheared below its consolidation stress the packing dilates (the lid rises at the peak: dilation "
               f"angle {ss['psi_peak_deg']:+.1f} +- {ss['psi_peak_se_deg']:.1f} deg over {ss['n_psi']} tests)"
               if ss.get("psi_peak_deg") is not None else "")
            + f". The yield locus passes above the steady point ({ss['n_below_locus']} of {ss['n_loci']} loci), "
              f"and the Mohr circle through that point tangent to the locus gives delta "
              f"{k['delta_deg'] - ss['phi_ss_deg']:+.1f} deg above phi_ss."]


def _known_answer_lines(summary):
    """The procedure on the cohesionless packing (each box): its known answers."""
    out = []
    for i, k in enumerate([summary["known_answer"]] + list(summary.get("known_answer_other_boxes") or [])):
        if not k:
            continue
        out += [f"## The procedure on a material with a known answer (cohesionless packing"
                f"{'' if i == 0 else ', ' + format(k['box_m'] * 1000, 'g') + ' mm box'})", "",
                f"- delta = {k['delta_deg']:.1f} +- {k['delta_se_deg']:.1f} deg against the peak friction angle "
                f"{k['peak_phi_deg']:.1f} +- {k['peak_phi_se_deg']:.1f} deg of the direct-shear series "
                f"`{k['peak_series']}` (the same {k['box_m'] * 1000:g} mm box and loads; packing seeds "
                f"{', '.join(str(x) for x in k['seeds'])}): difference {k['d_delta_deg']:+.1f} deg, "
                f"criterion |d| <= {summary['tolerances']['delta_deg']:g} deg: "
                f"**{'met' if k['delta_ok'] else 'not met'}**.",
                (f"- Beside the criterion: against the residual (steady-state) friction angle of the same series, "
                 f"{k['residual_phi_deg']:.1f} +- {k['residual_phi_se_deg']:.1f} deg, the difference is "
                 f"{k['delta_deg'] - k['residual_phi_deg']:+.1f} deg (Jenike's delta of a cohesionless material is its "
                 f"steady-state angle; the peak of a dense sample is higher by its dilatancy)."
                 if k.get("residual_phi_deg") is not None else "- (no residual line in the direct-shear series)"),
                *_steady_state_lines(k, summary["tolerances"]["delta_deg"]),
                f"- sigma_c / se per locus (consolidation load; over the seeds, their mean and the se of it): "
                + ", ".join(f"{c['consolidation']} {round(c['sigma_c_Pa']) + 0:.0f} +- {c['se_Pa']:.0f} Pa = {v:+.2f}"
                            + (f" ({c['n_seeds']} seeds)" if c["n_seeds"] > 1 else "")
                            for c, v in zip(k["sigma_c_per_consolidation"], k["sigma_c_over_se"]))
                + f" (criterion: within +-{summary['tolerances']['sigma_c_se']:g}): "
                  f"**{'met' if k['sigma_c_ok'] else 'not met'}**."]
        if k.get("reading"):
            out += [f"- What it says of the {summary['known_answer']['box_m'] * 1000:g} mm box (the reading fixed "
                    f"before its tests ran, results/shear/README.md): **{k['reading']['text']}**."]
        out += [""]
    return out


def _known_adhesion_lines(summary):
    """The procedure on the constant-adhesion material against Rumpf."""
    out = []
    ka = summary.get("known_adhesion")
    if ka:
        out += ["## The procedure on a second known case (constant adhesion against Rumpf)", "",
                f"`{ka['material']}`: YADE's DMT adhesion, a pull-off force F = 4 pi R* gamma_eff = "
                f"{ka['pull_off_N'] * 1e3:.1f} mN per contact (R* = d32 / 4, d32 = {ka['d32_m'] * 1e3:.2f} mm). Rumpf: "
                f"sigma_t = (1 - eps) / eps F / d32^2 at the sample's porosity eps, c = sigma_t tan(phi_i) with the "
                f"locus's own phi_i, sigma_c = 2 c cos(phi_i) / (1 - sin(phi_i)). The adhesion's part of sigma_c is the "
                f"material's less that of the cohesionless packing `{ka['dry_material']}` at the same consolidation (the "
                f"box's own apparent strength). Criterion: within a factor "
                f"{summary['tolerances']['adhesion_factor']:g} of Rumpf's at every locus: "
                f"**{'met' if ka['ok'] else 'not met'}**. The ratio's se: the adhesion material is one packing, "
                f"its scatter between packings taken as the dry seeds'.", "",
                "| locus | porosity | sigma_c | dry sigma_c | Rumpf's sigma_c | adhesion's part / Rumpf's |",
                "|---|---|---|---|---|---|"]
        out += [f"| {r['label']} | {r['porosity']:.3f} | {num(r['sigma_c_Pa'], FIXED[0], DASH)} | {num(r['dry_sigma_c_Pa'], FIXED[0], DASH)} | "
                f"{num(r['rumpf_sigma_c_Pa'], FIXED[0], DASH)} | {num(r['ratio'], FIXED[2], DASH)} +- {num(r.get('ratio_se'), FIXED[2], DASH)} |"
                for r in ka["loci"]]
        out.append("")
    return out


def _material_lines(summary):
    """Each material: its loci, flow function, wall friction and b_crit."""
    out = []
    for m in summary["materials"]:
        seeds = f", seeds {', '.join(str(x) for x in m['seeds'])} pooled" if len(m["seeds"]) > 1 else ""
        if m.get("seeds_in_progress"):
            seeds += f" (seeds {', '.join(str(x) for x in m['seeds_in_progress'])} under way: not all loci yet, left out)"
        out += [f"## {m['tag']}, c* = {m['cstar']:g}, K = {m['K']:g} (c* K = {m['cstar_K']:g}), law {m['law']}, "
                f"{m['box_m'] * 1000:g} mm box{seeds}", "",
                f"Pooled residual sd of the yield-locus fits {num(m['pooled_residual_sd_Pa'], FIXED[0], DASH)} Pa ({m['dof']} dof).", "",
                "| locus | sigma_pre | tau_pre | c | phi_i (deg) | sigma_1 | sigma_c | delta (deg) | steady point |",
                "|---|---|---|---|---|---|---|---|---|"]
        for lc in m["loci"]:
            v, s = lc["values"], lc["se"]
            if not lc["ok"]:
                out.append(f"| {lc['label']} | {num(lc['sigma_pre_Pa'], FIXED[0], DASH)} | {num(lc['tau_pre_Pa'], FIXED[0], DASH)} | {num(v['c'], FIXED[0], DASH)} | "
                           f"{num(v['phi_i_deg'], FIXED[1], DASH)} | - | - | - | locus does not rise |")
                continue
            out.append(f"| {lc['label']} | {num(lc['sigma_pre_Pa'], FIXED[0], DASH)} | {num(lc['tau_pre_Pa'], FIXED[0], DASH)} +- "
                       f"{num(lc['tau_pre_se_Pa'], FIXED[0], DASH)} | {num(v['c'], FIXED[0], DASH)} +- {num(s.get('c'), FIXED[0], DASH)} | {num(v['phi_i_deg'], FIXED[1], DASH)} +- "
                       f"{num(s.get('phi_i_deg'), FIXED[1], DASH)} | {num(v['sigma_1'], FIXED[0], DASH)} +- {num(s.get('sigma_1'), FIXED[0], DASH)} | "
                       f"{num(v['sigma_c'], FIXED[0], DASH)} +- {num(s.get('sigma_c'), FIXED[0], DASH)} | {num(v['delta_deg'], FIXED[1], DASH)} +- "
                       f"{num(s.get('delta_deg'), FIXED[1], DASH)} | {'put on the locus' if v['on_locus'] else 'below the locus'} |")
        ff = m["flow_function"]
        if ff:
            out += ["", f"Flow function: sigma_c = {ff['sigma_c0']:.0f} + {ff['a']:.3f} sigma_1 "
                        f"(se {math.sqrt(ff['cov'][0][0]):.0f} Pa, {math.sqrt(ff['cov'][1][1]):.3f}); "
                        f"ff_c = sigma_1 / sigma_c per locus: {', '.join(num(x, FIXED[1], DASH) for x in ff['ff_c'])}."]
        out.append(f"Wall friction angle phi_x = {m['phi_x_deg']:.1f} deg ({m['phi_x_source']}"
                   + (f", {m['wall']['n']} loads, se {m['wall']['phi_x_se_deg']:.1f} deg)." if m.get("wall") else ")."))
        bc = m.get("b_crit")
        if bc:
            out += [f"Jenike b_crit = {bc['b_crit'] * 100:.2f} cm (68 %: {bc['lo'] * 100:.2f}-{bc['hi'] * 100:.2f} cm; "
                    f"{bc['p_no_arch'] * 100:.0f} % of the draws cannot arch) against the outlet "
                    f"{summary['hopper']['b_outlet_m'] * 100:.2f} cm."]
        bn = m.get("b_crit_net")
        if bn:
            out += [f"Less the cohesionless packing's apparent strength (its flow function subtracted): b_crit = "
                    f"{bn['b_crit'] * 100:.2f} cm (68 %: {bn['lo'] * 100:.2f}-{bn['hi'] * 100:.2f} cm)."]
        bd = m.get("b_crit_delta_less_bias")
        if bd and bd.get("b_crit") is not None:
            out += [f"With delta less the cohesionless packing's excess over its steady-state angle in this box "
                    f"({bd['delta_bias_deg']:+.1f} deg): b_crit = {bd['b_crit'] * 100:.2f} cm "
                    f"(68 %: {bd['lo'] * 100:.2f}-{bd['hi'] * 100:.2f} cm)."]
        out.append("")
    return out


def _dem_and_comparison_lines(summary):
    """The DEM's critical outlet, Beverloo, the dry control, Jenike against the DEM, the designs, the assumptions."""
    out = []
    out += ["## The DEM's critical outlet b_DEM (P(arch) = 0.5, logistic fit, 68 % profile interval)", "",
            "| c* K | arched / cases per outlet width (m) | b_DEM (cm) | 68 % (cm) | T_d of the emptied cases (s): "
            "mean +- sd (n) per width |", "|---|---|---|---|---|"]
    censored = []
    for cell in [*summary["dem_critical_outlet"].values(), *(summary.get("dem_dry_control") or {}).values()]:
        f = cell["fit"] or {}
        counts = ", ".join(f"{b}: {k}/{n}" for b, (k, n) in cell["arched_of_n"].items())
        b50 = "-" if not f else (f"all {f['all']}" if f.get("b50") is None else cm(f["b50"]))
        iv = "-" if not f or f.get("b50") is None else f"{cm(f['lo'])}-{cm(f['hi'])}"
        t_d = ", ".join(f"{b}: {m:.2f}" + (f" +- {sd:.2f}" if sd is not None else "") + f" ({n})"
                        for b, (m, sd, n) in (cell.get("T_d_s") or {}).items()) or "-"
        label = f"{cell['cstar_K']:g}" + (" (dry control)" if cell["cstar_K"] == 0 else "")
        out.append(f"| {label} | {counts} | {b50} | {iv} | {t_d} |")
        censored += [f"{n} at c* K {cell['cstar_K']:g}, {b} m" for b, n in (cell.get("censored") or {}).items()]
    out += ["", "Cases still flowing at t_max (censored) count as not arched: "
            + (", ".join(censored) if censored else "none") + ".", ""]
    out += beverloo_lines(summary) + dry_control_lines(summary.get("dry_control") or [])
    out += comparison_section(summary.get("comparison") or [])
    out += half_angle_lines(summary.get("half_angle_check") or [])
    out += designs_section(summary.get("designs") or [], summary["hopper"])
    a = summary["assumed"]
    out += ["## Inputs assumed, not measured", "",
            f"- bulk density {a['rho_b_kg_m3']:.0f} kg/m3 ({a['rho_b_source']});",
            f"- phi_x: {a['phi_x']};",
            f"- hopper: {summary['hopper']['kind']}, half-angle {summary['hopper']['theta_deg']:.1f} deg, Enstad's "
            f"conical field (m = {summary['hopper']['enstad_m']}), H = {summary['hopper']['H']:g}.", ""]
    return out


def report(summary):
    """results/jenike.md from the summary."""
    headline = jenike_claim(summary)
    out = ["# Jenike's flow properties of the DEM material and his b_crit", "",
           f"{headline.sentence} {headline.marker}", "",
           "Generated by `python3 -m analysis.jenike` from the yield-locus tests under `results/shear/jenike-*`"
           " (`yade_scripts/calibration.py yield-loci`: pre-shear at the consolidation load, then shear to failure"
           " at 0.25, 0.5, 0.75 of it). Stresses in Pa; +- one standard error (Monte Carlo, pooled"
           " residual variance of the loci of a material). The tests of a locus share one pre-shear. A material"
           " run on one packing seed holds only the scatter about each locus's line; for one run on several (tags"
           " <tag>-s<N>) the packing is the replicate: delta and the flow function are the means of the seeds'"
           " own, with errors that hold the scatter between packings.", ""]
    for section in (_known_answer_lines, _known_adhesion_lines, _material_lines, _dem_and_comparison_lines):
        out += section(summary)
    return "\n".join(out)


def beverloo_lines(summary):
    """Beverloo's law on each c* K's emptied outlet cases (dem_critical_outlets' 'beverloo'), b0 = k d also in
    units of the particles' d63; [] where no c* K has 3 widths that emptied."""
    d63 = next((m["psd"]["d63_m"] for m in summary["materials"] if (m.get("psd") or {}).get("d63_m")), None)
    parts = []
    for cell in summary["dem_critical_outlet"].values():
        f = cell.get("beverloo")
        if f:
            k = f" = {f['b0_m'] / d63:.2f} d63 [{f['lo'] / d63:.2f}, {f['hi'] / d63:.2f}]" if d63 else ""
            parts.append(f"c* K {cell['cstar_K']:g}: b0 = {f['b0_m'] * 1e3:.1f} mm [{f['lo'] * 1e3:.1f}, "
                         f"{f['hi'] * 1e3:.1f}]{k}, C = {f['C']:.2f}, rms residual {100 * f['rms_rel']:.1f} % of the "
                         f"rate ({f['n']} cases at {f['widths']} widths)")
    if not parts:
        return []
    return ["Beside b_DEM: Beverloo's law, rate = C rho_b sqrt(g) (b - b0)^(5/2) for the square outlet of side b, fitted "
            "to the steady rates (10-90 % of the mass gone) of the emptied cases, C with the dry bulk density; b0 = k d "
            "is the empty annulus, 68 % intervals: " + "; ".join(parts) + ". Beverloo et al. (1961) give C of about 0.58 and k of "
            "about 1.4 for a round orifice in a flat bottom; a hopper raises C. The hopper's half-angle changes with b "
            "(the silo keeps its section and hopper height), which the law leaves out.", ""]


def dry_control_lines(rows):
    """The dry control's reading per width (compute.dry_control), with its rule."""
    if not rows:
        return []
    def p(k, n, lo, hi):
        return f"{k}/{n} ({lo:.2f}-{hi:.2f})"
    parts = [f"at {r['width_m'] * 100:g} cm the dry packing arched in {p(*r['dry'])} of its seeds and c* K "
             f"{r['cstar_K']:g} in {p(*r['wet'])} (68 % exact intervals), one-sided Fisher p = {r['fisher_p']:.3f}: "
             f"{r['reading']}" for r in rows]
    return ["Dry control, by the rule fixed before its seeds ran: the arch needs the bridges where the wet material "
            "arches more often than the dry packing (one-sided Fisher p < 0.05), it is the discrete clogging of the "
            "narrow outlet where the dry packing arches in at least as large a share of its seeds, else undecided; "
            "pending below 5 seeds on either side. " + (text := "; ".join(parts))[:1].upper() + text[1:] + ".", ""]


def comparison_section(rows):
    """The report's 'Jenike against the DEM' section from compare()'s rows (after clean(): an open side None)."""
    out = ["## Jenike against the DEM", "",
           "Verdict per c* K, fixed before the outlet campaign: Jenike is **conservative** where his b_crit's 68 % "
           "interval lies wholly above the DEM's b_DEM's (his rule asks for a wider outlet than this silo needs), "
           "**unsafe** where wholly below, and the two agree where the intervals overlap. The clogging literature "
           f"finds that discreteness dominates below an outlet of about {DISCRETE_BELOW_D:g} particle diameters. A verdict waits for "
           f"{OUTLET_MIN_SEEDS} seeds at every outlet width of its c* K, {OUTLET_MIXED_SEEDS} at a width whose "
           "outcomes are mixed.", ""]
    if not rows:
        return out + ["No c* K has both a Jenike b_crit and a fitted b_DEM yet.", ""]
    out += ["| c* K | material | Jenike b_crit (cm) [68 %] | b_DEM (cm) [68 %] | b_crit / b_DEM [range] | "
            "b_DEM / d63 | b_crit / d63 | b_crit less the dry packing's strength (cm) | verdict |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lo, hi = r["b_DEM_68_m"]
        bdem = (cm(r["b_DEM_m"]) if r["b_DEM_m"] is not None else "-") + f" [{cm(lo)}, {cm(hi)}]"
        rr = r["ratio_range"]
        ratio = ("-" if r["ratio"] is None else f"{r['ratio']:.1f}") + \
            f" [{num(rr[0], FIXED[1], DASH)}, {'open' if rr[1] is None else num(rr[1], FIXED[1], DASH)}]"
        out.append(f"| {r['cstar_K']:g} | {r['material']} | {cm(r['b_crit_m'])} [{cm(r['b_crit_68_m'][0])}, "
                   f"{cm(r['b_crit_68_m'][1])}] | {bdem} | {ratio} | {num(r['b_DEM_over_d63'], FIXED[1], DASH)} | "
                   f"{num(r['b_crit_over_d63'], FIXED[1], DASH)} | {cm(r.get('b_crit_net_m')) if r.get('b_crit_net_m') is not None else '-'} | "
                   f"{r['verdict']} |")
    fitted = [r for r in rows if r["ratio"] is not None]
    out += ["", f"{sum(r['verdict'] == 'conservative' for r in rows)} of {len(rows)} c* K conservative, "
                f"{sum(r['verdict'] == 'unsafe' for r in rows)} unsafe, "
                f"{sum(r['verdict'].startswith('pending') for r in rows)} pending. "
            + ("Whether the gap follows the outlet / particle ratio: "
               + ", ".join(f"b_crit / b_DEM {r['ratio']:.1f} at b_DEM = {r['b_DEM_over_d63']:.1f} d63"
                           + (f" (below {DISCRETE_BELOW_D:g} d63, where discreteness dominates)"
                              if r["b_DEM_over_d63"] < DISCRETE_BELOW_D else "")
                           for r in fitted)
               + ("; with fewer than 4 c* K, no trend can be claimed." if len(fitted) < 4 else ".")
               if fitted and all(r["b_DEM_over_d63"] for r in fitted) else
               "No c* K has a b_DEM inside the widths tried, so the gap has only bounds."), ""]
    beside = [r for r in rows if r.get("other_boxes")]
    if beside:
        def box(x):
            return f"{x['box_m'] * 1000:g} mm box" if x.get("box_m") else "box"
        out += ["Each verdict takes b_crit from the box whose cohesionless known answer is met once that box has "
                f"{KNOWN_BOX_SEEDS} packing seeds, else from the smallest box. Beside it: " + "; ".join(
                    f"c* K {r['cstar_K']:g} takes {r['material']} ({box(r)})" + "".join(
                        f", and {x['material']} ({box(x)}, seeds {', '.join(map(str, x['seeds'] or []))}) gives "
                        f"{cm(x['b_crit_m'])} [{cm(x['b_crit_68_m'][0])}, {cm(x['b_crit_68_m'][1])}] cm"
                        for x in r["other_boxes"]) for r in beside) + ".", ""]
    above = [r for r in rows if r["b_DEM_m"] is None and r["b_DEM_68_m"][1] is None]
    if above:
        out += [f"Where every width arched (c* K {', '.join(format(r['cstar_K'], 'g') for r in above)}), "
                f"b_DEM lies above the widest width tried. The Fig. 1 silo cannot close that interval: its section is "
                f"{paper.W_SECTION_M * 100:g} cm wide, the widest outlet its hopper allows.", ""]
    return out


def half_angle_lines(rows):
    """One paragraph: b_crit at each tried width's own hopper half-angle against the Fig. 1 half-angle's."""
    if not rows:
        return []
    spans = []
    for r in rows:
        rel = [w["b_crit_m"] / r["b_crit_m"] - 1.0 for w in r["widths"] if r["b_crit_m"]]
        th = [w["theta_deg"] for w in r["widths"]]
        spans.append(f"c* K {r['cstar_K']:g}: {cm(min(w['b_crit_m'] for w in r['widths']))}-"
                     f"{cm(max(w['b_crit_m'] for w in r['widths']))} cm at half-angles {min(th):.1f}-{max(th):.1f} deg "
                     f"({100 * min(rel):+.1f} to {100 * max(rel):+.1f} % of {cm(r['b_crit_m'])} cm)" if rel else
                     f"c* K {r['cstar_K']:g}: -")
    return ["Beside the verdicts: the DEM silo keeps its section and hopper height, so each outlet width tried has its "
            f"own hopper half-angle; the verdicts take b_crit at the Fig. 1 half-angle ({rows[0]['theta_deg']:.1f} deg). "
            "Jenike's b_crit estimate at each width's own half-angle: " + "; ".join(spans) + ".", ""]


def designs_section(rows, hopper):
    """The report's section on the bridge-model designs against Jenike (design_rows' rows; hopper: the
    summary's)."""
    if not rows:
        return []
    b = hopper["b_outlet_m"]
    out = [f"## Jenike on the four bridge-model designs (c* K = {DESIGNS_CSTAR_K:g}, the Fig. 1 outlet {b * 100:.2f} cm)",
           "", "The walls and the law moved the DEM's arching band (results/bridge_model.md). Each design's b_crit takes "
           "its material's flow function and delta and the phi_x of its own wall (dry or wet). The rule, fixed before "
           "the runs (results/shear/README.md): Jenike predicts arching at this outlet when his b_crit's 68 % interval "
           "lies wholly above it, flow when wholly below; the DEM arches when P(arch)'s 68 % interval lies wholly above "
           "0.5, flows when wholly below; conservative is Jenike arching where the DEM flows, unsafe the reverse. "
           "Beside the rule: Jenike's mass-flow limit theta_c for a conical hopper (Arnold and McLean's fit); the "
           f"hopper's half-angle is {hopper['theta_deg']:.1f} deg, and above theta_c his arching rule does not apply "
           "(funnel flow)."
           + "".join(f" The {r['design']} cell holds c* = {', '.join(f'{c:g}' for c in r['cell_cstar'])} records, the "
                     f"materials c* = {OUTLET_CSTAR:g} (the same c* K; the friction mu_st(c*) differs by under 1 %)."
                     for r in rows if r["cell_cstar"] and r["cell_cstar"] != [OUTLET_CSTAR]), "",
           "| design | law, walls | material | phi_x (deg) | mass-flow limit theta_c (deg) | Jenike b_crit (cm) [68 %] | "
           "Jenike | DEM arched / seeds | P(arch) [68 %] | DEM | verdict |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        bc = r["b_crit"]
        lo, hi = r["p_arch_68"]
        bc_text = f"{cm(bc['b_crit'])} [{cm(bc['lo'])}, {cm(bc['hi'])}]" if bc else "-"
        out.append(f"| {r['design']} | {r['law']}, {r['walls']} | {r['material'] or '-'} | "
                   + (f"{r['phi_x_deg']:.1f} +- {r['phi_x_se_deg']:.1f}" if r["phi_x_deg"] is not None else "-")
                   + f" | {num(r['mass_flow_theta_c_deg'], FIXED[1], DASH)} | {bc_text} | {r['jenike'] or '-'} | "
                   f"{r['arched_of_n'][0]} / {r['arched_of_n'][1]} | "
                   + (f"{r['p_arch']:.2f} [{lo:.2f}, {hi:.2f}]" if r["p_arch"] is not None else "-")
                   + f" | {r['dem'] or '-'} | {r['verdict']} |")
    ranked = [r for r in rows if r["b_crit"] and r["p_arch"] is not None]
    if len(ranked) >= 2:
        by_jenike = [r["design"] for r in sorted(ranked, key=lambda r: r["b_crit"]["b_crit"])]
        by_dem = [r["design"] for r in sorted(ranked, key=lambda r: r["p_arch"])]
        out += ["", f"Ordered by Jenike's b_crit: {' < '.join(by_jenike)}; by the DEM's P(arch): {' < '.join(by_dem)} "
                    f"({'the same order' if by_jenike == by_dem else 'not the same order'}; ties in P(arch) in "
                    f"design order)."]
    return out + [""]


#: the b axis of fig_jenike ends this far above the silo's section width (the widest outlet the silo can have)
AXIS_OVER_SECTION = 1.8


def _off_range(ax, x, value_cm, top, color):
    """A value above the frame `top` (cm): an arrow up to the top of the axis from the marker's place, the
    value printed upright beside it (narrow: close neighbours keep their labels apart)."""
    ax.annotate("", xy=(x, top * 0.995), xytext=(x, top * 0.86),
                arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.2, "mutation_scale": 10})
    ax.text(x + 0.1, top * 0.99, f"{value_cm:.1f} cm", color=color, fontsize=7.5, ha="left", va="top",
            rotation=90)


def figure(summary, path):
    """figures/fig_jenike.png: Jenike's b_crit (per material, 68 % interval) and the DEM's b_DEM (P(arch) =
    0.5, 68 % profile interval; an open side drawn to the frame; a bound where every width had one outcome)
    against c* K, with the Fig. 1 outlet. The axis ends a little above the silo's section width (the widest
    outlet this silo can have): a b_crit above it is an arrow at the top with its value printed, the band
    above the section is shaded as off the silo."""
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    section = paper.W_SECTION_M * 100
    top = AXIS_OVER_SECTION * section
    boxes = sorted({m["box_m"] for m in summary["materials"] if m.get("b_crit")})
    off = []
    for m in summary["materials"]:
        bc = m.get("b_crit")
        if bc:
            scene = m["law"] in SCENE_LAWS          # the silo's own law; else a design's law or a known case
            vcap = m["law"] == DESIGNS["VD"][0]
            larger = m["box_m"] > boxes[0]          # a larger shear box: drawn hollow, a little to the right
            x, b = m["cstar_K"] + (0.3 if larger else 0.0), bc["b_crit"] * 100
            color = "tab:blue" if scene else "tab:green" if vcap else "0.5"
            label = ((f"Jenike b_crit, {m['box_m'] * 1000:g} mm shear box" if larger else
                      "Jenike b_crit (DEM flow function)") if scene else
                     f"Jenike b_crit, {m['law']} (designs VD, VW; dry wall)" if vcap else
                     f"Jenike b_crit, {m['law']} (the known case, not the silo's law)")
            fmt = "s" if scene else "^" if vcap else "D"
            if b > top:                             # off the silo and off the frame: arrow and value
                off.append((x, b, color))
                ax.plot([x], [top * 0.86], fmt, mfc="none" if larger else color, color=color, label=label)
                if bc["lo"] * 100 < top * 0.86:     # the part of the interval inside the frame
                    ax.plot([x, x], [bc["lo"] * 100, top * 0.86], color=color, lw=1.2)
                continue
            ax.errorbar([x], [b], yerr=[[b - bc["lo"] * 100], [min(bc["hi"] * 100, top) - b]],   # to the frame
                        fmt=fmt, mfc="none" if larger else None, color=color, capsize=3, label=label)
    curve = sorted((m["cstar_K"] + 0.0, min(m["b_crit"]["b_crit"] * 100, top * 0.86)) for m in summary["materials"]
                   if m.get("b_crit") and m["law"] in SCENE_LAWS and m["box_m"] == boxes[0])
    if len(curve) > 1:                                  # b_crit(c* K) of the silo's own law, as a curve
        ax.plot(*zip(*curve), color="tab:blue", lw=1, ls=":", alpha=0.7)   # a guide between measured points
    for cell in summary["dem_critical_outlet"].values():
        f = cell["fit"]
        if f and f.get("b50") is None:             # one outcome at every width: b_DEM has only a bound
            _, lo, hi = dem_outlet_bounds(cell)
            flowed = f.get("all") == "flowed"
            ax.plot([cell["cstar_K"]], [min((hi if flowed else lo) * 100, top)], "v" if flowed else "^",
                    color="tab:red", mfc="none", label="DEM: all flowed, b_DEM below" if flowed else
                    "DEM: all arched, b_DEM above")
        if f and f.get("b50") is not None:
            lo = 0.0 if f["lo"] is None else f["lo"] * 100
            hi = top if f["hi"] is None else min(f["hi"] * 100, top)
            ax.errorbar([cell["cstar_K"]], [f["b50"] * 100], yerr=[[f["b50"] * 100 - lo], [hi - f["b50"] * 100]],
                        fmt="o", color="tab:red", capsize=3, label="DEM b_DEM (P(arch) = 0.5)")
    ax.axhline(summary["hopper"]["b_outlet_m"] * 100, color="0.5", ls="--", lw=1, label="Fig. 1 outlet")
    ax.axhspan(section, top, color="0.92", zorder=0, lw=0,
               label=f"wider than the silo's section ({section:.1f} cm): off the silo")
    for x, b, color in off:
        _off_range(ax, x, b, top, color)
    if off:
        ax.plot([], [], ls="none", marker=r"$\uparrow$", color="0.3", ms=8,
                label="b_crit above the frame: arrow, its value printed")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    fig.legend(uniq.values(), uniq.keys(), fontsize=7.5, loc="lower center", ncol=2, frameon=False)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.94, bottom=0.3)   # the legend below the axes, off the points
    ax.set_xlabel("c* K (bridge force / physical bridge at c* = 1)", fontsize=9)
    ax.set_ylabel("critical outlet width (cm)", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.set_ylim(0.0, top)
    xs = [m["cstar_K"] for m in summary["materials"]] + [c["cstar_K"] for c in summary["dem_critical_outlet"].values()]
    ax.set_xlim(-0.5, max([16.0] + [x + 1.0 for x in xs]))
    ax.set_title("Jenike's b_crit against the DEM silo's critical outlet", fontsize=9)
    save_figure(fig, Path(path).parent, Path(path).stem, exts=("png",), dpi=120, png_metadata={"Software": None})
