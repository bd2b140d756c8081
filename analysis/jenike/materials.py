"""The shear-box materials of the Jenike study: one material per results/shear/jenike-*/<tag>/cstar-<c>/ folder
(packing seeds pooled), its yield loci and flow function (theory.py), the wall friction, and the procedure's
known answers (cohesionless: sigma_c within 2 se of 0, delta within 2 deg of the peak angle; constant adhesion:
sigma_c within a factor of Rumpf's).
"""
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np

from . import theory as jenike


KNOWN_DELTA_TOL_DEG = 2.0     # the procedure's known answer: delta of a cohesionless packing vs its peak phi
KNOWN_SIGMA_C_SE = 2.0        # ... and sigma_c within this many standard errors of 0
KNOWN_ADHESION_FACTOR = 2.0   # the second known case: constant adhesion's sigma_c within this factor of Rumpf's
PEAK_SERIES = "low-dry"       # the direct-shear series at the same box and stresses (results/shear)
KNOWN_BOX_SEEDS = 3           # packing seeds of a larger box's known answer before it is read (box_reading)
SCENE_LAWS = ("scholtes", "hertz")   # the silo's own contact laws (wet, dry); others are known cases
#: a series tag's packing-seed suffix: jenike-dry-s2 is seed 2 of the material jenike-dry
SEED_SUFFIX = re.compile(r"-s(\d+)$")


def base_tag(tag):
    """The material's tag without its packing-seed suffix (jenike-dry-s2 -> jenike-dry)."""
    return SEED_SUFFIX.sub("", tag)


def load_material(folder):
    """(info, [YieldLocus]) of one material folder <tag>/cstar-<c>/; info: tag, c*, K, c* K, law, phi_w."""
    loci, info = [], None
    for pre in sorted(Path(folder).glob("pre-*kg"), key=lambda p: float(p.name[4:-2])):
        metas = []
        paths = []
        for path in sorted(pre.glob("load-*kg/meta.json")):
            m = json.loads(path.read_text())
            if m.get("status") == "complete" and "preshear" in m:
                metas.append(m)
                paths.append(path)
        if len(metas) < 3:
            continue
        m0 = metas[0]
        if info is None:
            K = shear_force_factor(m0)
            info = {"tag": Path(folder).parent.name, "cstar": m0["cstar"], "K": K, "cstar_K": m0["cstar"] * K,
                    "law": m0["physics"]["contact_law"], "phi_w_deg": m0["physics"]["friction"]["phi_w_deg"],
                    "box_m": m0["box_m"], "seed": m0["seed"], "psd": m0["physics"].get("psd"),
                    "gamma_eff_N_m": (m0["physics"].get("capillary") or {}).get("gamma_eff_N_m")}
        pres = [m["preshear"] for m in metas]
        ob = [m.get("sigma_overburden_Pa") or 0.0 for m in metas]
        sigma_pre = sum(p["sigma_n_steady_Pa"] + o for p, o in zip(pres, ob)) / len(metas)
        tau_pre = sum(p["tau_steady_Pa"] for p in pres) / len(metas)
        # the pre-shear is repeated in every test of the locus: their mean, with the scatter of the means
        se = [p["tau_steady_se_Pa"] or 0.0 for p in pres]
        tau_pre_se = math.sqrt(sum(s * s for s in se)) / len(se)
        porosity = [sample_porosity(m) for m in metas]
        info.setdefault("porosity_per_locus", []).append(
            sum(porosity) / len(porosity) if all(x is not None for x in porosity) else None)
        info.setdefault("psi_peak_deg", []).extend(
            x for x in (dilation_at_peak(path.parent, m) for path, m in zip(paths, metas)) if x is not None)
        loci.append(jenike.YieldLocus(sigma_pre, tau_pre,
                                      tuple(m["sigma_n_at_peak_Pa"] + o for m, o in zip(metas, ob)),
                                      tuple(m["tau_peak_Pa"] for m in metas), tau_pre_se=tau_pre_se,
                                      label=pre.name))
    return info, loci


PSI_WINDOW_M = 0.0005        # the dilation angle at the peak: the plate's rise over +- this shear displacement


def dilation_at_peak(folder, meta):
    """The dilation angle psi = atan(dz / dx) (deg) of a shear-to-failure test at its peak: the slope of the
    lid's height plate_z_m against the displacement (shear.csv) over +- PSI_WINDOW_M about disp_peak_m;
    positive when the sample expands. None without the record's columns."""
    try:
        rows = np.genfromtxt(Path(folder) / "shear.csv", delimiter=",", names=True)
        x, z = rows["disp_m"], rows["plate_z_m"]
    except (OSError, ValueError, KeyError):
        return None
    near = np.abs(x - meta.get("disp_peak_m", np.nan)) <= PSI_WINDOW_M
    if near.sum() < 3:
        return None
    return math.degrees(math.atan(np.polyfit(x[near], z[near], 1)[0]))


def sauter_diameter(psd):
    """The Sauter mean diameter d32 (m) of the Rosin-Rammler size distribution of a record's physics.psd
    (d63, n): d63 Gamma(1 + 3/n) / Gamma(1 + 2/n), the tails of the sampled quantiles ignored."""
    return psd["d63_m"] * math.gamma(1.0 + 3.0 / psd["n"]) / math.gamma(1.0 + 2.0 / psd["n"])


def sample_porosity(meta):
    """Porosity of a shear test's consolidated sample: 1 - n E[V] / (box^2 h_consolidated), E[V] from the
    Rosin-Rammler distribution (pi / 6 d63^3 Gamma(1 + 3/n)); None when the record lacks an input."""
    psd = (meta.get("physics") or {}).get("psd") or {}
    if not (meta.get("n_particles") and meta.get("box_m") and meta.get("h_consolidated_m") and psd.get("d63_m")):
        return None
    solid = meta["n_particles"] * math.pi / 6.0 * psd["d63_m"] ** 3 * math.gamma(1.0 + 3.0 / psd["n"])
    return 1.0 - solid / (meta["box_m"] ** 2 * meta["h_consolidated_m"])


def adhesion_known_answer(materials, dry):
    """The second known case: a constant-adhesion material (law hertz-adhesion, YADE's DMT pull-off
    F = 4 pi R* gamma_eff, R* = d32 / 4 for equal spheres) against Rumpf's estimate (jenike.rumpf_sigma_c at
    the locus's own phi_i and the sample's porosity): per locus the adhesion's part of sigma_c (its sigma_c
    less the cohesionless packing's at the same consolidation, the box's own apparent strength) over Rumpf's,
    ok within a factor KNOWN_ADHESION_FACTOR. None without such a material or the dry one."""
    wet = [m for m in materials if m["law"] == "hertz-adhesion" and m["cstar"] > 0 and m.get("gamma_eff_N_m")]
    if not wet or dry is None:
        return None
    m = max(wet, key=lambda x: (len(x["seeds"]), x["cstar_K"]))
    d32 = sauter_diameter(m["psd"])
    pull_off = 4.0 * math.pi * (d32 / 4.0) * m["gamma_eff_N_m"]
    pre = lambda lc: lc["label"].split()[-1]       # the consolidation (pre-<P>kg), whatever the seed
    dry_sc = {c: (sigma_c, n, se) for c, n, sigma_c, se in consolidation_sigma_c(dry["loci"])}   # over the dry seeds
    rows = []
    for lc, eps in zip(m["loci"], m["porosity_per_locus"]):
        if not lc["ok"] or eps is None or pre(lc) not in dry_sc:
            continue
        r = jenike.rumpf_sigma_c(pull_off, d32, eps, lc["values"]["phi_i_deg"])
        dry_mean, n_dry, dry_se = dry_sc[pre(lc)]
        part = lc["values"]["sigma_c"] - dry_mean
        # se of the part: one packing of the adhesion material, whose scatter between packings is taken as
        # the dry seeds' (n_dry se^2, the spread of one packing about their mean) when that exceeds its own
        # fit's se, and the se of the dry mean
        part_se = math.sqrt(max(lc["se"].get("sigma_c", 0.0) ** 2, n_dry * dry_se ** 2) + dry_se ** 2)
        ratio = part / r["sigma_c"] if r["sigma_c"] > 0 else math.inf
        rows.append({"label": lc["label"], "porosity": eps, "rumpf_sigma_c_Pa": r["sigma_c"],
                     "sigma_c_Pa": lc["values"]["sigma_c"], "dry_sigma_c_Pa": dry_mean,
                     "ratio": ratio, "ratio_se": part_se / r["sigma_c"] if r["sigma_c"] > 0 else math.inf,
                     "ok": 1.0 / KNOWN_ADHESION_FACTOR <= ratio <= KNOWN_ADHESION_FACTOR})
    return {"material": f"{m['tag']}/c*={m['cstar']:g}", "dry_material": dry["tag"], "d32_m": d32,
            "pull_off_N": pull_off, "gamma_eff_N_m": m["gamma_eff_N_m"], "loci": rows,
            "ok": bool(rows) and all(r["ok"] for r in rows)}


def shear_force_factor(meta):
    """The bridge force factor K of a shear test's record (physics.capillary.calibration); 0 when dry."""
    if not meta.get("cstar"):
        return 0.0
    cap = (meta.get("physics") or {}).get("capillary") or {}
    return float((cap.get("calibration") or {}).get("bridge_force_factor", 0.0))


def wall_friction(shear, c_star, K=0.0, walls="dry", law=None):
    """Jenike's wall friction angle phi_x (deg) of the material (c_star, bridge force factor K, contact law:
    any when None) against a dry or wet wall from its wall yield locus (shear_box.py --wall-plate [--walls
    wet], series <shear>/jenike-wall*/cstar-<c>/load-*kg; a record without "walls" is dry): the mean of
    atan(tau_peak / sigma_wall_at_peak) over the loads, its standard error, the points; None when absent."""
    pts = []
    for path in sorted(Path(shear).glob(f"jenike-wall*/cstar-{c_star:g}/load-*kg/meta.json")):
        m = json.loads(path.read_text())
        if m.get("walls", "dry") != walls or abs(shear_force_factor(m) - K) > 1e-9 or \
                (law is not None and (m.get("physics") or {}).get("contact_law", law) != law):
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


def peak_friction(shear, box_m=None):
    """The peak and residual Mohr-Coulomb fits of the dry direct-shear series PEAK_SERIES (results/shear/
    summary.json) in the box of side box_m (m; PEAK_SERIES-b<mm> for another box than its own), its seeds
    (-s<N>) pooled: (peak, residual, [tags]), or (None, None, []). One series: its own fits; several: one
    line through all their points (phi_deg, phi_se_deg, c_Pa, c_se_Pa, n)."""
    names = {PEAK_SERIES} | ({f"{PEAK_SERIES}-b{box_m * 1000:g}"} if box_m else set())
    series = [s for s in json.loads((Path(shear) / "summary.json").read_text())["series"]
              if base_tag(s["tag"]) in names and s["cstar"] == 0.0 and "peak" in s
              and (box_m is None or s.get("box_m", box_m) == box_m)]
    if len(series) <= 1:
        return (series[0]["peak"], series[0].get("residual"), [series[0]["tag"]]) if series else (None, None, [])
    fits = []
    for at in ("at_peak", "residual"):
        pts = [(p[f"sigma_n_{at}_Pa"] + (p.get("sigma_overburden_Pa") or 0.0),
                p["tau_peak_Pa" if at == "at_peak" else "tau_residual_Pa"]) for s in series for p in s["points"]]
        c, mu, rss, xtx_inv = jenike.line_fit([a for a, _ in pts], [b for _, b in pts])
        s2 = rss / (len(pts) - 2)
        fits.append({"phi_deg": math.degrees(math.atan(mu)),
                     "phi_se_deg": math.degrees(math.sqrt(s2 * xtx_inv[1, 1]) / (1.0 + mu * mu)),
                     "c_Pa": c, "c_se_Pa": math.sqrt(s2 * xtx_inv[0, 0]), "n": len(pts)})
    return fits[0], fits[1], sorted(s["tag"] for s in series)


def load_materials(shear):
    """[(info, [YieldLocus], [the seed of each locus])] of every material under <shear>/jenike-*/cstar-*/:
    the seeds of a material (tags <tag>-s<N>, one box side) pooled, their loci labelled s<seed> <pre-...>
    when there are several; info gains "seeds" and the porosity of every locus."""
    groups = {}
    for folder in sorted(Path(shear).glob("jenike-*/cstar-*")):
        info, loci = load_material(folder)
        if loci:
            key = (base_tag(info["tag"]), folder.name, info["box_m"])
            groups.setdefault(key, []).append((info, loci))
    out = []
    for (tag, _, _), members in sorted(groups.items()):
        members.sort(key=lambda m: m[0]["seed"])
        # a seed whose loci are not all complete yet (a campaign under way) is left out of the pool
        n_loci = max(len(loci) for _, loci in members)
        in_progress = [i["seed"] for i, loci in members if len(loci) < n_loci]
        members = [(i, loci) for i, loci in members if len(loci) == n_loci]
        info = {**members[0][0], "tag": tag, "seeds": [i["seed"] for i, _ in members],
                "seeds_in_progress": in_progress,
                "porosity_per_locus": [x for i, _ in members for x in i["porosity_per_locus"]],
                "psi_peak_deg": [x for i, _ in members for x in i.get("psi_peak_deg", [])]}
        relabel = (lambda i, L: dataclasses.replace(L, label=f"s{i['seed']} {L.label}")) if len(members) > 1 \
            else (lambda i, L: L)
        out.append((info, [relabel(i, L) for i, loci in members for L in loci],
                    [i["seed"] for i, loci in members for _ in loci]))
    return out


def weighted_mean(values, ses, floor=0.1):
    """(mean weighted by 1/se^2 (se floored at `floor`), its se scaled by the Birge ratio when that is
    above 1 (scatter the errors do not hold), the Birge ratio)."""
    w = [1.0 / max(se, floor) ** 2 for se in ses]
    mean = sum(wi * v for wi, v in zip(w, values)) / sum(w)
    birge = math.sqrt(sum(wi * (v - mean) ** 2 for wi, v in zip(w, values)) / (len(w) - 1)) if len(w) > 1 else 1.0
    return mean, max(1.0, birge) / math.sqrt(sum(w)), birge


def consolidation_sigma_c(loci):
    """[(consolidation pre-<P>kg, n seeds, sigma_c, se)] (Pa) of a material's loci, one per consolidation
    load: one seed, its locus's own; several, the packing is the replicate as for delta and the flow
    function: their mean, se^2 = the larger of their variance and their mean se^2, over n."""
    by_pre = {}
    for lc in loci:
        if lc["ok"]:
            by_pre.setdefault(lc["label"].split()[-1], []).append((lc["values"]["sigma_c"],
                                                                   lc["se"].get("sigma_c", math.inf)))
    out = []
    for pre, vs in sorted(by_pre.items(), key=lambda kv: float(kv[0][4:-2])):
        v, e = np.array([x for x, _ in vs]), np.array([x for _, x in vs])
        if len(vs) == 1:
            out.append((pre, 1, float(v[0]), float(e[0])))
        else:
            var = max(float(np.var(v, ddof=1)), float(np.mean(e ** 2)))
            out.append((pre, len(vs), float(v.mean()), math.sqrt(var / len(vs))))
    return out


def cover_both(between, within):
    """The covariance that is at least both `between` and `within` in every direction of the parameters,
    and no larger: within^1/2 max(I, within^-1/2 between within^-1/2) within^1/2, the max taken on the
    eigenvalues. It does not depend on the parameters' units (sigma_c0 in Pa, a dimensionless), as picking
    one matrix by its trace would."""
    w, v = np.linalg.eigh(within)
    if w.min() <= 0.0:                        # a singular within: clip between - within at 0 instead
        d, u = np.linalg.eigh(between - within)
        return within + (u * np.clip(d, 0.0, None)) @ u.T
    half, inv_half = (v * np.sqrt(w)) @ v.T, (v / np.sqrt(w)) @ v.T
    d, u = np.linalg.eigh(inv_half @ between @ inv_half)
    return half @ ((u * np.maximum(d, 1.0)) @ u.T) @ half


def seeds_flow_function(results, locus_seed):
    """The flow function of a material run on several packing seeds: the mean of each seed's own
    (jenike.flow_function), so that the packing, not the locus, is the replicate; its covariance the
    smallest matrix at least as large as both the seeds' scatter / n and the mean of their covariances / n
    (cover_both). None when a seed has no flow function."""
    seeds = sorted(set(locus_seed))
    per = [jenike.flow_function([r for r, s_ in zip(results, locus_seed) if s_ == seed]) for seed in seeds]
    if any(f is None for f in per):
        return None
    n = len(per)
    coef = np.array([[f["sigma_c0"], f["a"]] for f in per])
    within = sum(np.array(f["cov"]) for f in per) / n / n
    between = np.cov(coef.T) / n
    cov = cover_both(between, within)
    return {"sigma_c0": float(coef[:, 0].mean()), "a": float(coef[:, 1].mean()), "cov": cov.tolist(),
            "n": sum(f["n"] for f in per), "ff_c": [x for f in per for x in f["ff_c"]],
            "per_seed": [{"seed": seed, "sigma_c0": f["sigma_c0"], "a": f["a"]} for seed, f in zip(seeds, per)]}


def box_reading(main, other):
    """What the known answer in another box says of the main box's failure, by the rule fixed before the
    larger box's tests ran (results/shear/README.md): met on both parts, the failure is the main box's;
    not met with sigma_c at the top consolidation at least half the main box's, or |delta - peak| still over
    the tolerance, it is the procedure's own bias; otherwise partly the box. None when the main box meets it;
    "pending" before KNOWN_BOX_SEEDS seeds."""
    if main["delta_ok"] and main["sigma_c_ok"]:
        return None
    if len(other["seeds"]) < KNOWN_BOX_SEEDS:
        return {"reading": "pending", "text": f"pending ({len(other['seeds'])} of {KNOWN_BOX_SEEDS} packing seeds)"}
    top = [k["sigma_c_per_consolidation"][-1]["sigma_c_Pa"] for k in (main, other)]
    mm = format(main["box_m"] * 1000, "g")
    if other["delta_ok"] and other["sigma_c_ok"]:
        return {"reading": "box", "text": f"met in this box: the {mm} mm box's failure is the box's"}
    if top[1] >= 0.5 * top[0] or not other["delta_ok"]:
        return {"reading": "procedure", "text": (
            f"not met here either (sigma_c at the top consolidation {top[1]:.0f} Pa, against half the {mm} mm "
            f"box's {0.5 * top[0]:.0f} Pa; delta {other['d_delta_deg']:+.1f} deg off): the procedure's own bias")}
    return {"reading": "partly the box", "text": (
        f"not met, but sigma_c at the top consolidation fell to {top[1]:.0f} Pa, below half the {mm} mm box's "
        f"{0.5 * top[0]:.0f} Pa: partly the box, shrinking with its size")}


def _se(values):
    """Standard error of the mean of `values` (their units); inf for fewer than two."""
    return float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.inf


def steady_state_angle(loci):
    """Beside the known answer (not its criterion): the pre-shear's own steady-state angle
    phi_ss = atan(tau_pre / sigma_pre) of a cohesionless material's loci (deg; the mean of the packing seeds'
    means, se over the seeds, or over the loci for one seed), and how far the failure points of the
    consolidated packing lie above that steady line: per shear point (in order of sigma), the mean
    sigma / sigma_pre and the mean excess atan(tau / sigma) - phi_ss (deg) with its se over the loci."""
    loci = [lc for lc in loci if lc["ok"]]
    if not loci:
        return None
    by_seed, excess = {}, []
    for lc in loci:
        phi_ss = math.degrees(math.atan2(lc["tau_pre_Pa"], lc["sigma_pre_Pa"]))
        seed = lc["label"].split()[0] if len(lc["label"].split()) > 1 else "s1"
        by_seed.setdefault(seed, []).append(phi_ss)
        excess.append(sorted((sg / lc["sigma_pre_Pa"], math.degrees(math.atan2(t, sg)) - phi_ss)
                             for sg, t in zip(lc["sigma_Pa"], lc["tau_Pa"])))
    means = np.array([np.mean(v) for v in by_seed.values()])
    spread = means if len(means) > 1 else np.array(by_seed[next(iter(by_seed))])
    se = _se(spread)
    points = []
    for k in range(min(len(e) for e in excess)):
        r, d = np.array([e[k][0] for e in excess]), np.array([e[k][1] for e in excess])
        points.append({"sigma_over_pre": float(r.mean()), "excess_deg": float(d.mean()),
                       "se_deg": _se(d)})
    return {"phi_ss_deg": float(means.mean()), "phi_ss_se_deg": se, "n_loci": len(loci),
            "n_below_locus": sum(not lc["values"]["on_locus"] for lc in loci), "points": points}


def with_dilation(steady, psi):
    """steady_state_angle's result with the tests' dilation angles at the peak (deg): mean, se, n."""
    if steady is None or not psi:
        return steady
    psi = np.asarray(psi, float)
    return {**steady, "psi_peak_deg": float(psi.mean()), "n_psi": len(psi), "psi_peak_se_deg": _se(psi)}


def known_answer(m, shear):
    """The known-answer check of a cohesionless material m against the peak series of its box: |delta - peak
    phi| <= KNOWN_DELTA_TOL_DEG and sigma_c within KNOWN_SIGMA_C_SE se of 0 at every consolidation; None
    without a peak series in that box."""
    peak, residual, peak_tags = peak_friction(shear, m["box_m"])
    if not peak:
        return None
    sc = consolidation_sigma_c(m["loci"])
    return {"material": f"{m['tag']}/c*={m['cstar']:g}", "peak_series": ", ".join(peak_tags),
            "seeds": m["seeds"], "box_m": m["box_m"],
            "peak_phi_deg": peak["phi_deg"], "peak_phi_se_deg": peak["phi_se_deg"],
            "delta_deg": m["delta_deg"], "delta_se_deg": m["delta_se_deg"],
            "d_delta_deg": m["delta_deg"] - peak["phi_deg"],
            "sigma_c_per_consolidation": [{"consolidation": pre, "n_seeds": n, "sigma_c_Pa": v, "se_Pa": e}
                                          for pre, n, v, e in sc],
            "sigma_c_over_se": [v / e if e > 0 else math.inf for _, _, v, e in sc],
            "delta_ok": abs(m["delta_deg"] - peak["phi_deg"]) <= KNOWN_DELTA_TOL_DEG,
            "sigma_c_ok": all(abs(v) <= KNOWN_SIGMA_C_SE * e for _, _, v, e in sc),
            # beside the criterion: Jenike's delta of a cohesionless material is its steady-state angle,
            # which the residual (critical-state) line of the direct shear measures
            "residual_phi_deg": (residual or {}).get("phi_deg"),
            "residual_phi_se_deg": (residual or {}).get("phi_se_deg"),
            # ... and what the box's own steady shear gives, to tell the box from delta's construction
            "steady_state": with_dilation(steady_state_angle(m["loci"]), m.get("psi_peak_deg"))}
