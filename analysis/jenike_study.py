"""Jenike's design rule against the DEM silo: flow functions from the virtual shear tests, b_crit(c* K).

Reads the yield-locus tests (yade_scripts/calibration.py yield-loci) under results/shear/jenike-*/:
one material per <tag>/cstar-<c>/ folder, one yield locus per pre-<P>kg/ folder, one failure point per
load-<L>kg/meta.json. Writes results/jenike_summary.json (compute), results/jenike.md and
figures/fig_jenike.png (render, from the summary only):

* per locus: sigma_pre, tau_pre and the failure points (normal stresses include the weight of the
  sample above the shear plane), c, phi_i, sigma_1, sigma_c, delta with standard errors (jenike.py);
* per material: the flow function sigma_c = sigma_c0 + a sigma_1, and Jenike's b_crit for the Fig. 1
  hopper with its 68 % interval;
* the known-answer check of the procedure on the cohesionless material: sigma_c within 2 se of 0 and
  delta within 2 deg of the peak friction angle of the direct-shear series at the same stresses
  (results/shear/summary.json, series `low-dry`).

Inputs of b_crit not measured here are named in the summary ("assumed"): the wall friction angle
phi_x is from the material's wall yield locus (shear_box.py --wall-plate, a jenike-wall* series) or, where
none was run, the contact's wall friction (params' phi_w of the record); the bulk density is the DEM silo's (mass / bed volume of the c* = 0 record).
Run: python3 -m analysis.jenike_study [--shear results/shear] [--results results]
"""
import argparse
import json
import math
import sys
from pathlib import Path

from . import figures, jenike, silo_theory
from .fitting import clean
from .records import case_io

KNOWN_DELTA_TOL_DEG = 2.0     # the procedure's known answer: delta of a cohesionless packing vs its peak phi
KNOWN_SIGMA_C_SE = 2.0        # ... and sigma_c within this many standard errors of 0
PEAK_SERIES = "low-dry"       # the direct-shear series at the same box and stresses (results/shear)
DRY_SILO_RECORD = "results/transition/K1-c0.00-s1/meta.json"
#: the c* K of the outlet campaign (yade_scripts/tables/jenike-outlet.table: c* = 0.75, K = 10, 15, 20)
OUTLET_CSTAR = 0.75
OUTLET_CSTAR_K = (7.5, 11.25, 15.0)
OUTLET_FOLDERS = ("results/jenike-outlet", "results/transition")


def load_material(folder):
    """(info, [YieldLocus]) of one material folder <tag>/cstar-<c>/; info: tag, c*, K, c* K, law, phi_w."""
    loci, info = [], None
    for pre in sorted(Path(folder).glob("pre-*kg"), key=lambda p: float(p.name[4:-2])):
        metas = []
        for path in sorted(pre.glob("load-*kg/meta.json")):
            m = json.loads(path.read_text())
            if m.get("status") == "complete" and "preshear" in m:
                metas.append(m)
        if len(metas) < 3:
            continue
        m0 = metas[0]
        if info is None:
            K = shear_force_factor(m0)
            info = {"tag": Path(folder).parent.name, "cstar": m0["cstar"], "K": K, "cstar_K": m0["cstar"] * K,
                    "law": m0["physics"]["contact_law"], "phi_w_deg": m0["physics"]["friction"]["phi_w_deg"],
                    "box_m": m0["box_m"], "seed": m0["seed"]}
        pres = [m["preshear"] for m in metas]
        ob = [m.get("sigma_overburden_Pa") or 0.0 for m in metas]
        sigma_pre = sum(p["sigma_n_steady_Pa"] + o for p, o in zip(pres, ob)) / len(metas)
        tau_pre = sum(p["tau_steady_Pa"] for p in pres) / len(metas)
        # the pre-shear is repeated in every test of the locus: their mean, with the scatter of the means
        se = [p["tau_steady_se_Pa"] or 0.0 for p in pres]
        tau_pre_se = math.sqrt(sum(s * s for s in se)) / len(se)
        loci.append(jenike.YieldLocus(sigma_pre, tau_pre,
                                      tuple(m["sigma_n_at_peak_Pa"] + o for m, o in zip(metas, ob)),
                                      tuple(m["tau_peak_Pa"] for m in metas), tau_pre_se=tau_pre_se,
                                      label=pre.name))
    return info, loci


def shear_force_factor(meta):
    """The bridge force factor K of a shear test's record (physics.capillary.calibration); 0 when dry."""
    if not meta.get("cstar"):
        return 0.0
    cap = (meta.get("physics") or {}).get("capillary") or {}
    return float((cap.get("calibration") or {}).get("bridge_force_factor", 0.0))


def wall_friction(shear, c_star, K=0.0, walls="dry"):
    """Jenike's wall friction angle phi_x (deg) of the material (c_star, bridge force factor K) against
    a dry or wet wall from its wall yield locus (shear_box.py --wall-plate [--walls wet], series
    <shear>/jenike-wall*/cstar-<c>/load-*kg; a record without "walls" is dry): the mean of
    atan(tau_peak / sigma_wall_at_peak) over the loads, its standard error, the points; None when absent."""
    pts = []
    for path in sorted(Path(shear).glob(f"jenike-wall*/cstar-{c_star:g}/load-*kg/meta.json")):
        m = json.loads(path.read_text())
        if m.get("walls", "dry") != walls or abs(shear_force_factor(m) - K) > 1e-9:
            continue
        if m.get("status") == "complete" and m.get("wall_plate") and m.get("sigma_wall_at_peak_Pa"):
            pts.append((m["sigma_wall_at_peak_Pa"], m["tau_peak_Pa"]))
    if len(pts) < 2:
        return None
    angles = [math.degrees(math.atan(t / s_)) for s_, t in pts]
    mean = sum(angles) / len(angles)
    sd = math.sqrt(sum((a - mean) ** 2 for a in angles) / (len(angles) - 1))
    return {"phi_x_deg": mean, "phi_x_se_deg": sd / math.sqrt(len(angles)), "n": len(pts),
            "points": [{"sigma_wall_Pa": s_, "tau_Pa": t} for s_, t in pts]}


def outlet_outcomes(folders):
    """{c* K: [(outlet width m, arched 0/1, case)]} of the silo records (meta.json with an outcome) of
    the scene's own design (Scholtes bridges, dry walls, no vibration) at c* = OUTLET_CSTAR in `folders`: one record per
    (c* K, width, seed), the one with the shortest stall window (a stop-rule rerun is not a new seed)."""
    cells, seen = {}, {}
    for folder in folders:
        for path in sorted(Path(folder).glob("*/meta.json")):
            m = json.loads(path.read_text())
            inputs = m.get("inputs") or {}
            if m.get("status") != "complete" or "outcome" not in m or inputs.get("contact_law", "scholtes") not in \
                    ("scholtes", "hertz") or inputs.get("walls", "dry") != "dry" or inputs.get("vib_gamma"):
                continue
            cap = inputs.get("capillary") or {}
            K = float((cap.get("calibration") or {}).get("bridge_force_factor", 0.0)) if m["cstar"] > 0 else 0.0
            b = float((inputs.get("geometry") or {}).get("outlet_w_m", silo_theory.Geometry().b_outlet))
            if m["cstar"] != OUTLET_CSTAR:
                continue
            key = (round(m["cstar"] * K, 6), b, inputs.get("seed", m.get("seed")))
            stall = (inputs.get("record") or {}).get("stall_t_s", 0.0)
            if key not in seen or stall < seen[key][0]:
                seen[key] = (stall, (b, int(m["outcome"] == "arched"), m["case"]))
    for (cK, _, _), (_, row) in sorted(seen.items(), key=lambda kv: kv[1][1][2]):
        cells.setdefault(cK, []).append(row)
    return cells


def dem_critical_outlets(folders, cstar_K_values):
    """{c* K: critical_outlet(...) with the counts per width} at the c* K of the outlet campaign."""
    out = {}
    for cK, rows in sorted(outlet_outcomes(folders).items()):
        if cK not in cstar_K_values:
            continue
        widths = sorted({b for b, _, _ in rows})
        counts = {f"{b:g}": [sum(a for bb, a, _ in rows if bb == b), sum(1 for bb, _, _ in rows if bb == b)]
                  for b in widths}
        fit = jenike.critical_outlet([b for b, _, _ in rows], [a for _, a, _ in rows]) if len(widths) >= 2 else None
        out[f"{cK:g}"] = {"cstar_K": cK, "arched_of_n": counts, "fit": fit}
    return out


def dry_bulk_density(path=DRY_SILO_RECORD):
    """Bulk density of the DEM silo's bed (kg/m3): its mass over the volume of the Fig. 1 silo up to h_bed."""
    m = json.loads(Path(path).read_text())
    g = silo_theory.Geometry()
    b, W, hh = g.b_outlet, g.w_section, g.h_hopper
    volume = hh / 3.0 * (b * b + W * W + b * W) + W * W * (m["h_bed_m"] - hh)
    return m["mass_total_kg"] / volume


def peak_friction(shear):
    """The peak and residual Mohr-Coulomb fits of the direct-shear series PEAK_SERIES
    (results/shear/summary.json): (peak, residual), or (None, None)."""
    for s in json.loads((Path(shear) / "summary.json").read_text())["series"]:
        if s["tag"] == PEAK_SERIES and s["cstar"] == 0.0 and "peak" in s:
            return s["peak"], s.get("residual")
    return None, None




def analyse(shear="results/shear", silo_record=DRY_SILO_RECORD, outlet_folders=OUTLET_FOLDERS):
    """The summary (module doc) of every material under <shear>/jenike-*/cstar-*/, and the DEM's
    critical outlet at OUTLET_CSTAR_K from the silo records in outlet_folders."""
    rho_b = dry_bulk_density(silo_record)
    geom = silo_theory.Geometry()
    materials = []
    for folder in sorted(Path(shear).glob("jenike-*/cstar-*")):
        info, loci = load_material(folder)
        if not loci:
            continue
        results, s2, dof = jenike.analyse_loci(loci)
        ff = jenike.flow_function(results)
        entry = {**info, "pooled_residual_sd_Pa": math.sqrt(s2) if math.isfinite(s2) else None, "dof": dof,
                 "loci": [{"label": L.label, "sigma_pre_Pa": L.sigma_pre, "tau_pre_Pa": L.tau_pre,
                           "tau_pre_se_Pa": L.tau_pre_se, "sigma_Pa": list(L.sigma), "tau_Pa": list(L.tau),
                           "ok": r.ok, "values": r.values, "se": r.se} for L, r in zip(loci, results)],
                 "flow_function": ff}
        ok = [r for r in results if r.ok]
        if ok:
            # weighted mean of the loci's delta; its se scaled by the Birge ratio when the loci disagree
            # by more than their errors (scatter between loci the within-locus errors do not hold)
            w = [1.0 / max(r.se.get("delta_deg", 0.0), 0.1) ** 2 for r in ok]
            delta = sum(wi * r.values["delta_deg"] for wi, r in zip(w, ok)) / sum(w)
            chi2 = sum(wi * (r.values["delta_deg"] - delta) ** 2 for wi, r in zip(w, ok))
            birge = math.sqrt(chi2 / (len(ok) - 1)) if len(ok) > 1 else 1.0
            entry["delta_deg"], entry["delta_se_deg"] = delta, max(1.0, birge) / math.sqrt(sum(w))
            entry["delta_birge_ratio"] = birge
        wall = wall_friction(shear, info["cstar"], info["K"])      # the scene's design: dry walls
        entry["wall"] = wall
        entry["phi_x_deg"] = wall["phi_x_deg"] if wall else info["phi_w_deg"]
        entry["phi_x_source"] = "wall yield locus" if wall else "assumed: the contact wall friction phi_w"
        if ff is not None and ok:
            entry["b_crit"] = jenike.b_crit(ff, entry["delta_deg"], entry["delta_se_deg"], entry["phi_x_deg"], rho_b,
                                            geom.theta_deg, geom.b_outlet)
        materials.append(entry)
    known = None
    peak, residual = peak_friction(shear)
    dry = [m for m in materials if m["cstar_K"] == 0.0 and "delta_deg" in m]
    if dry and peak:
        m = dry[0]
        sc = [(lc["values"]["sigma_c"], lc["se"].get("sigma_c", math.inf)) for lc in m["loci"] if lc["ok"]]
        known = {"material": f"{m['tag']}/c*={m['cstar']:g}", "peak_series": PEAK_SERIES,
                 "peak_phi_deg": peak["phi_deg"], "peak_phi_se_deg": peak["phi_se_deg"],
                 "delta_deg": m["delta_deg"], "delta_se_deg": m["delta_se_deg"],
                 "d_delta_deg": m["delta_deg"] - peak["phi_deg"],
                 "sigma_c_over_se": [v / s if s > 0 else math.inf for v, s in sc],
                 "delta_ok": abs(m["delta_deg"] - peak["phi_deg"]) <= KNOWN_DELTA_TOL_DEG,
                 "sigma_c_ok": all(abs(v) <= KNOWN_SIGMA_C_SE * s for v, s in sc),
                 # beside the criterion: Jenike's delta of a cohesionless material is its steady-state angle,
                 # which the residual (critical-state) line of the direct shear measures
                 "residual_phi_deg": (residual or {}).get("phi_deg"),
                 "residual_phi_se_deg": (residual or {}).get("phi_se_deg")}
    return {"materials": materials, "known_answer": known,
            "dem_critical_outlet": dem_critical_outlets([f for f in outlet_folders if Path(f).is_dir()], OUTLET_CSTAR_K), "tolerances": {"delta_deg": KNOWN_DELTA_TOL_DEG,
                                                                         "sigma_c_se": KNOWN_SIGMA_C_SE},
            "hopper": {"kind": geom.hopper, "theta_deg": geom.theta_deg, "b_outlet_m": geom.b_outlet,
                       "enstad_m": 1, "H": 1.0},
            "assumed": {"rho_b_kg_m3": rho_b, "rho_b_source": f"mass / bed volume of {silo_record}",
                        "phi_x": "from the material's wall yield locus (jenike-wall* series) where one was run, else "
                                 "the contact wall friction phi_w of the shear tests' physics (per material: "
                                 "phi_x_source)"}}


def _f(x, nd=0):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def report(summary):
    """results/jenike.md from the summary."""
    out = ["# Jenike's flow properties of the DEM material and his b_crit", "",
           "Generated by `python3 -m analysis.jenike_study` from the yield-locus tests under `results/shear/jenike-*`"
           " (`yade_scripts/calibration.py yield-loci`: pre-shear at the consolidation load, then shear to failure"
           " at 0.25, 0.5, 0.75 of it; 60 mm box). Stresses in Pa; +- one standard error (Monte Carlo, pooled"
           " residual variance of the loci of a material). The tests of one material share one packing (one"
           " seed), and those of a locus one pre-shear: the errors hold the scatter about each locus's line, not"
           " the scatter between packings, which replicate seeds would measure.", ""]
    k = summary["known_answer"]
    if k:
        out += ["## The procedure on a material with a known answer (cohesionless packing)", "",
                f"- delta = {k['delta_deg']:.1f} +- {k['delta_se_deg']:.1f} deg against the peak friction angle "
                f"{k['peak_phi_deg']:.1f} +- {k['peak_phi_se_deg']:.1f} deg of the direct-shear series "
                f"`{k['peak_series']}` (same box, loads and packing seed): difference {k['d_delta_deg']:+.1f} deg, "
                f"criterion |d| <= {summary['tolerances']['delta_deg']:g} deg: "
                f"**{'met' if k['delta_ok'] else 'not met'}**.",
                (f"- Beside the criterion: against the residual (steady-state) friction angle of the same series, "
                 f"{k['residual_phi_deg']:.1f} +- {k['residual_phi_se_deg']:.1f} deg, the difference is "
                 f"{k['delta_deg'] - k['residual_phi_deg']:+.1f} deg (Jenike's delta of a cohesionless material is its "
                 f"steady-state angle; the peak of a dense sample is higher by its dilatancy)."
                 if k.get("residual_phi_deg") is not None else "- (no residual line in the direct-shear series)"),
                f"- sigma_c / se per locus: {', '.join(f'{v:+.2f}' for v in k['sigma_c_over_se'])} (criterion: "
                f"within +-{summary['tolerances']['sigma_c_se']:g}): **{'met' if k['sigma_c_ok'] else 'not met'}**.",
                ""]
    for m in summary["materials"]:
        out += [f"## {m['tag']}, c* = {m['cstar']:g}, K = {m['K']:g} (c* K = {m['cstar_K']:g}), law {m['law']}", "",
                f"Pooled residual sd of the yield-locus fits {_f(m['pooled_residual_sd_Pa'])} Pa ({m['dof']} dof).", "",
                "| locus | sigma_pre | tau_pre | c | phi_i (deg) | sigma_1 | sigma_c | delta (deg) | steady point |",
                "|---|---|---|---|---|---|---|---|---|"]
        for lc in m["loci"]:
            v, s = lc["values"], lc["se"]
            if not lc["ok"]:
                out.append(f"| {lc['label']} | {_f(lc['sigma_pre_Pa'])} | {_f(lc['tau_pre_Pa'])} | {_f(v['c'])} | "
                           f"{_f(v['phi_i_deg'], 1)} | - | - | - | locus does not rise |")
                continue
            out.append(f"| {lc['label']} | {_f(lc['sigma_pre_Pa'])} | {_f(lc['tau_pre_Pa'])} +- "
                       f"{_f(lc['tau_pre_se_Pa'])} | {_f(v['c'])} +- {_f(s.get('c'))} | {_f(v['phi_i_deg'], 1)} +- "
                       f"{_f(s.get('phi_i_deg'), 1)} | {_f(v['sigma_1'])} +- {_f(s.get('sigma_1'))} | "
                       f"{_f(v['sigma_c'])} +- {_f(s.get('sigma_c'))} | {_f(v['delta_deg'], 1)} +- "
                       f"{_f(s.get('delta_deg'), 1)} | {'put on the locus' if v['on_locus'] else 'below the locus'} |")
        ff = m["flow_function"]
        if ff:
            out += ["", f"Flow function: sigma_c = {ff['sigma_c0']:.0f} + {ff['a']:.3f} sigma_1 "
                        f"(se {math.sqrt(ff['cov'][0][0]):.0f} Pa, {math.sqrt(ff['cov'][1][1]):.3f}); "
                        f"ff_c = sigma_1 / sigma_c per locus: {', '.join(_f(x, 1) for x in ff['ff_c'])}."]
        out.append(f"Wall friction angle phi_x = {m['phi_x_deg']:.1f} deg ({m['phi_x_source']}"
                   + (f", {m['wall']['n']} loads, se {m['wall']['phi_x_se_deg']:.1f} deg)." if m.get("wall") else ")."))
        bc = m.get("b_crit")
        if bc:
            out += [f"Jenike b_crit = {bc['b_crit'] * 100:.2f} cm (68 %: {bc['lo'] * 100:.2f}-{bc['hi'] * 100:.2f} cm; "
                    f"{bc['p_no_arch'] * 100:.0f} % of the draws cannot arch) against the outlet "
                    f"{summary['hopper']['b_outlet_m'] * 100:.2f} cm."]
        out.append("")
    out += ["## The DEM's critical outlet b_DEM (P(arch) = 0.5, logistic fit, 68 % profile interval)", "",
            "| c* K | arched / cases per outlet width (m) | b_DEM (cm) | 68 % (cm) |", "|---|---|---|---|"]
    for cell in summary["dem_critical_outlet"].values():
        f = cell["fit"] or {}
        counts = ", ".join(f"{b}: {k}/{n}" for b, (k, n) in cell["arched_of_n"].items())
        cm = (lambda x: "open" if x is None else f"{x * 100:.2f}")
        b50 = "-" if not f else (f"all {f['all']}" if f.get("b50") is None else cm(f["b50"]))
        iv = "-" if not f or f.get("b50") is None else f"{cm(f['lo'])}-{cm(f['hi'])}"
        out.append(f"| {cell['cstar_K']:g} | {counts} | {b50} | {iv} |")
    out.append("")
    a = summary["assumed"]
    out += ["## Inputs assumed, not measured", "",
            f"- bulk density {a['rho_b_kg_m3']:.0f} kg/m3 ({a['rho_b_source']});",
            f"- phi_x: {a['phi_x']};",
            f"- hopper: {summary['hopper']['kind']}, half-angle {summary['hopper']['theta_deg']:.1f} deg, Enstad's "
            f"conical field (m = {summary['hopper']['enstad_m']}), H = {summary['hopper']['H']:g}.", ""]
    return "\n".join(out)


def figure(summary, path):
    """figures/fig_jenike.png: Jenike's b_crit (per material, 68 % interval) and the DEM's b_DEM (P(arch) =
    0.5, 68 % profile interval; an open side drawn to the frame) against c* K, with the Fig. 1 outlet."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for m in summary["materials"]:
        bc = m.get("b_crit")
        if bc:
            ax.errorbar([m["cstar_K"]], [bc["b_crit"] * 100], yerr=[[(bc["b_crit"] - bc["lo"]) * 100],
                                                                   [(bc["hi"] - bc["b_crit"]) * 100]],
                        fmt="s", color="tab:blue", capsize=3, label="Jenike b_crit (DEM flow function)")
    top = 10.0
    for cell in summary["dem_critical_outlet"].values():
        f = cell["fit"]
        if f and f.get("b50") is not None:
            lo = 0.0 if f["lo"] is None else f["lo"] * 100
            hi = top if f["hi"] is None else f["hi"] * 100
            ax.errorbar([cell["cstar_K"]], [f["b50"] * 100], yerr=[[f["b50"] * 100 - lo], [hi - f["b50"] * 100]],
                        fmt="o", color="tab:red", capsize=3, label="DEM b_DEM (P(arch) = 0.5)")
    ax.axhline(summary["hopper"]["b_outlet_m"] * 100, color="0.5", ls="--", lw=1, label="Fig. 1 outlet")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), fontsize=8, loc="upper left")
    ax.set_xlabel("c* K (bridge force / physical bridge at c* = 1)")
    ax.set_ylabel("critical outlet width (cm)")
    ax.set_ylim(0.0, top)
    xs = [m["cstar_K"] for m in summary["materials"]] + [c["cstar_K"] for c in summary["dem_critical_outlet"].values()]
    ax.set_xlim(-0.5, max([16.0] + [x + 1.0 for x in xs]))
    ax.set_title("Jenike's b_crit against the DEM silo's critical outlet", fontsize=9)
    fig.tight_layout()
    figures.save(fig, Path(path).parent, Path(path).stem, exts=("png",), dpi=120, png_metadata={"Software": None})


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m analysis.jenike_study", description=__doc__.split("\n")[0])
    p.add_argument("--shear", default="results/shear")
    p.add_argument("--results", default="results")
    p.add_argument("--figures", default="figures")
    p.add_argument("--silo-record", default=DRY_SILO_RECORD)
    p.add_argument("--outlet-folders", nargs="*", default=list(OUTLET_FOLDERS),
                   help="folders of silo records for the DEM's critical outlet (missing ones are skipped)")
    a = p.parse_args(argv)
    for path in (Path(a.shear) / "summary.json", Path(a.silo_record)):
        if not path.is_file():
            print(f"jenike_study: {path}: no such file", file=sys.stderr)
            return 2
    for name in ("results", "figures"):
        if not Path(getattr(a, name)).is_dir():
            print(f"jenike_study: --{name} {getattr(a, name)}: no such folder", file=sys.stderr)
            return 2
    summary = clean(analyse(a.shear, a.silo_record, a.outlet_folders))
    case_io.write_atomic(Path(a.results) / "jenike_summary.json", json.dumps(summary, indent=1, sort_keys=True) + "\n")
    case_io.write_atomic(Path(a.results) / "jenike.md", report(summary))
    figure(summary, Path(a.figures) / "fig_jenike.png")
    print(f"jenike_study: {len(summary['materials'])} materials; known answer: "
          + ("none" if not summary["known_answer"] else
             f"delta {'ok' if summary['known_answer']['delta_ok'] else 'NOT ok'}, "
             f"sigma_c {'ok' if summary['known_answer']['sigma_c_ok'] else 'NOT ok'}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
