"""The DEM's speed/accuracy trade of softer contacts (silo.py --e-scale), from committed records, plain Python.

    python3 -m bench.dem_stiffness [--stiffness results/stiffness] [--bridge-model results/bridge-model]
                                   [--wall-bridge-every results/wall-bridge-every]

Prints one markdown table (`make bench` runs it): per scene (the dry Hertz silo; VW at c* K = 10.5) and
stiffness scale, the time step, the CPU per simulated second and the CPU saved against the paper's
stiffness, beside what it costs in accuracy (T_d, t90, h_bed, the outcome and shape classes of
analysis.core.classify, P(arch) with its exact 95 % interval, the mean contact overlap relative to d63),
then each scale's verdict under the criteria fixed in yade_scripts/tables/stiffness-dry.table and
stiffness-vw.table before the runs:
  * dry: the median T_d of the 5 seeds within 3 % of the reference's median;
  * VW: every outcome count within the exact 95 % interval of the reference's count, and the median
    t90 within the reference seeds' range.
A scale with records missing is "open". Measures nothing itself: every number comes from a record.
"""
import argparse
import collections
import os
import sys

from analysis.core import classify
from analysis.core.records import RecordError, read_case
from analysis.core.stats import clopper_pearson, spread
from bench import REPO

SCALES = (1.0, 0.25, 0.0625)
SEEDS = (1, 2, 3, 4, 5)
#: the dry criterion: |median T_d / reference median - 1| at most this
DRY_T_D_TOL = 0.03


def case_names(scene, e_scale, seed):
    """(folder key, case name) of a record of the trade: the dry ones and the softer VW ones under
    --stiffness, the VW reference (e_scale 1) the K = 5 check's case under --wall-bridge-every."""
    if scene == "dry":
        return "stiffness", f"DRY-e{e_scale:g}-s{seed}"
    if e_scale == 1.0:
        return "wall-bridge-every", f"VW-K14-c0.75-s{seed}-e5"
    return "stiffness", f"VW-K14-c0.75-e{e_scale:g}-s{seed}"


def read_cases(folder, names):
    """(the readable records of case `names` under `folder`, the names of the missing or unreadable ones)."""
    recs, missing = [], []
    for name in names:
        try:
            recs.append(read_case(os.path.join(folder, name)))
        except (RecordError, OSError):
            missing.append(name)
    return recs, missing


def load(folders, scene, e_scale):
    """The complete records of (scene, e_scale) and the names of the missing ones."""
    key = case_names(scene, e_scale, SEEDS[0])[0]
    return read_cases(folders[key], [case_names(scene, e_scale, seed)[1] for seed in SEEDS])


def cpu_per_sim_s(rec):
    """Discharge CPU per simulated second (s/s): (cpu_s - fill_cpu_s) / sim_end_s."""
    m = rec.meta
    return (m["cpu_s"] - m["fill_cpu_s"]) / m["sim_end_s"] if m.get("sim_end_s") else None


def counts_within(k_new, k_ref, n):
    """True when k_new of n lies within n x the Clopper-Pearson 95 % interval of k_ref of n."""
    _, lo, hi = clopper_pearson(k_ref, n)
    return lo * n - 1e-9 <= k_new <= hi * n + 1e-9


def dry_verdict(T_d_ref, T_d):
    """(pass, relative change of the median T_d) of a dry scale against the reference's seeds (s)."""
    m_ref, m = spread(T_d_ref)["median"], spread(T_d)["median"]
    change = m / m_ref - 1.0
    return abs(change) <= DRY_T_D_TOL, change


def cell_verdict(ref, new, fields=("t90",)):
    """(pass, reasons): is a cell of classifier Labels `new` the same physics as the reference cell `ref`?
    Every outcome's count within the exact 95 % interval of the reference's count, and the median of
    each field (Label attributes in s, None where not reached) within the reference seeds' range."""
    n = len(ref)
    k_ref, k_new = collections.Counter(x.outcome for x in ref), collections.Counter(x.outcome for x in new)
    why = [f"{o} {k_new[o]}/{len(new)} outside {k_ref[o]}/{n}'s interval" for o in sorted(set(k_ref) | set(k_new))
           if not counts_within(k_new[o], k_ref[o], n)]
    for name in fields:
        r, s = spread([getattr(x, name) for x in ref]), spread([getattr(x, name) for x in new])
        if s["median"] is None or r["min"] is None or not r["min"] <= s["median"] <= r["max"]:
            why.append(f"median {name} {s['median']} outside the reference's {r['min']}-{r['max']} s")
    return not why, why


def _fmt(s, digits=3):
    """'median [min-max]' of a spread."""
    if s["median"] is None:
        return "-"
    return f"{s['median']:.{digits}g} [{s['min']:.{digits}g}-{s['max']:.{digits}g}]"


def rows(folders):
    """The table's rows and the verdict lines."""
    vd_dry = [read_case(os.path.join(folders["bridge-model"], f"VD-dry-s{s}")) for s in SEEDS]
    dry_ref = classify.dry_reference(vd_dry)
    out, by = [], {}
    for scene in ("dry", "VW"):
        for e in SCALES:
            recs, missing = load(folders, scene, e)
            ref = dry_ref if scene == "VW" else classify.dry_reference(recs) if recs else None
            labels = [classify.classify(r, ref) for r in recs] if ref else []
            by[scene, e] = (recs, labels, missing)
            cpu = spread([cpu_per_sim_s(r) for r in recs])
            base = spread([cpu_per_sim_s(r) for r in by[scene, 1.0][0]])["median"]
            arched = sum(lab.outcome == "arched" for lab in labels)
            p, lo, hi = clopper_pearson(arched, len(labels))
            overlap = spread([(r.meta.get("overlap_rel_d63") or {}).get("opening_mean") for r in recs])
            out.append([scene, f"{e:g}", f"{recs[0].meta['dt_s']:.3g}" if recs else "-",
                        f"{len(recs)}" + (f" ({len(missing)} missing)" if missing else ""),
                        "-" if cpu["median"] is None else f"{cpu['median']:.0f}",
                        f"{base / cpu['median']:.2f}x" if cpu["median"] and base else "-",
                        _fmt(spread([lab.T_d for lab in labels])), _fmt(spread([lab.t90 for lab in labels])),
                        _fmt(spread([r.meta["h_bed_m"] for r in recs])),
                        ", ".join(f"{o} {k}" for o, k in sorted(collections.Counter(lab.outcome for lab in labels).items())),
                        ", ".join(f"{o} {k}" for o, k in sorted(collections.Counter(str(lab.shape) for lab in labels).items())),
                        "-" if p is None else f"{arched}/{len(labels)} [{lo:.2f}, {hi:.2f}]",
                        "-" if overlap["median"] is None else f"{100 * overlap['median']:.2f} %"])
    verdicts = []
    for e in SCALES[1:]:
        parts, decided = [], True
        for scene in ("dry", "VW"):
            (rr, lr, mr), (rn, ln, mn) = by[scene, 1.0], by[scene, e]
            if mr or mn:
                decided = False
                parts.append(f"{scene} open ({len(mr) + len(mn)} records missing)")
                continue
            if scene == "dry":
                ok, change = dry_verdict([lab.T_d for lab in lr], [lab.T_d for lab in ln])
                parts.append(f"dry T_d {100 * change:+.1f} % ({'pass' if ok else 'fail'}: at most 3 %)")
            else:
                ok, why = cell_verdict(lr, ln)
                parts.append("VW pass" if ok else "VW fail: " + "; ".join(why))
            decided = decided and ok
        usable = "open" if any("open" in p for p in parts) else ("usable by the campaigns" if decided else
                                                                   "an option only (error documented above)")
        verdicts.append(f"- e_scale {e:g}: {usable}; " + "; ".join(parts))
    return out, verdicts


HEADER = ["scene", "e_scale", "dt (s)", "seeds", "CPU / sim s", "CPU saved", "T_d (s)", "t90 (s)", "h_bed (m)",
          "outcomes", "shapes", "P(arch) [95 %]", "overlap / d63"]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stiffness", default=str(REPO / "results" / "stiffness"), help="the trade's records")
    p.add_argument("--bridge-model", default=str(REPO / "results" / "bridge-model"),
                   help="the VW design's dry controls VD-dry-s1..s5")
    p.add_argument("--wall-bridge-every", default=str(REPO / "results" / "wall-bridge-every"),
                   help="the VW reference: the K = 5 check's VW-K14-c0.75-s1..s5-e5")
    a = p.parse_args(argv)
    folders = {"stiffness": a.stiffness, "bridge-model": a.bridge_model, "wall-bridge-every": a.wall_bridge_every}
    if not os.path.isdir(a.bridge_model):          # --stiffness may not exist yet: then every scale is open
        sys.exit(f"dem_stiffness: --bridge-model {a.bridge_model}: no such folder")
    table, verdicts = rows(folders)
    print("## The DEM's stiffness trade: softer contacts, longer steps (silo.py --e-scale)\n")
    print("| " + " | ".join(HEADER) + " |\n|" + "---|" * len(HEADER))
    for r in table:
        print("| " + " | ".join(r) + " |")
    print("\nmedian [min-max] over the seeds; CPU per simulated second of discharge (cpu_s - fill_cpu_s over "
          "sim_end_s), CPU saved = the reference's median / this one's; overlap: the mean overlap of the touching "
          "contacts at the opening (static bed), median over the seeds, % of d63. Verdicts (criteria fixed before "
          "the runs, in the tables' headers):")
    print("\n".join(verdicts))


if __name__ == "__main__":
    main()
