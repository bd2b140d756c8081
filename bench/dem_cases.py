"""Case-cost and time-step tables from committed DEM records (what a case costs, which dt), plain Python.

    python3 -m bench.dem_cases [--before results/dem-archive/regime-F10]
                                        [--after results/dem] [--dt-study results/bench/dt-study]

Prints markdown tables (`make bench` runs it):
  1. cost per case, before (the first sweep: a fill per case, wall-stress sampling by O.run
     restarts) and after (one saved fill per seed and physics family, a PyRunner sampler):
     fill and discharge time, particle-steps per second per core. Before-records carry wall
     time on one idle core; after-records also carry process CPU time (`cpu_s`), which a
     loaded machine does not inflate, so the after columns use CPU time where it exists.
  2. the time-step study: h_bed and T_d per dt over seeds (mean and spread), and the cost.
Measures nothing itself: every number is read from a record's meta.json, named by case.
"""
import argparse
import glob
import json
import os
import statistics
import sys

from bench import REPO  # noqa: E402  (the repository root)
REPO = str(REPO)


def metas(folder):
    """{case: meta} of the complete records directly under folder."""
    out = {}
    for path in sorted(glob.glob(os.path.join(folder, "*", "meta.json"))):
        with open(path) as f:
            meta = json.load(f)
        if meta.get("status") == "complete":
            out[os.path.basename(os.path.dirname(path))] = meta
    return out


def cost_row(case, m):
    """(case, law, outcome, fill s, discharge s, total s, clock, Mps/core) of one record."""
    cpu = m.get("cpu_s")
    clock = "cpu" if cpu is not None else "wall"
    total = cpu if cpu is not None else m["wall_s"]
    fill = m.get("fill_cpu_s") if cpu is not None else m.get("fill_wall_s")
    discharge = total - fill if fill is not None else None
    steps_fill_saved = m.get("fill_made_here") is False
    rate = m.get("discharge_particle_steps_per_s")
    if cpu is not None and rate and discharge:          # rate per CPU second, not per wall second
        wall_discharge = m["wall_s"] - m["fill_wall_s"]
        rate = rate * wall_discharge / discharge
    return (case, m.get("contact_law"), m.get("outcome"),
            f"{fill:.0f}" + (" (loaded)" if steps_fill_saved else " (made)") if fill is not None else "-",
            f"{discharge:.0f}" if discharge is not None else "-", f"{total:.0f}", clock,
            f"{rate / 1e6:.2f}" if rate else "-")


def table(header, rows):
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows])


def cost_tables(before, after, summaries=()):
    """Per-case tables of `before` and `after`; per-group medians of each folder in summaries
    (a campaign of many cases: grouped by law, dt, outcome and fill made / loaded)."""
    header = ["case", "law", "outcome", "fill (s)", "discharge (s)", "total (s)", "clock",
              "M particle-steps/s/core (discharge)"]
    out = []
    for name, folder in (("before", before), ("after", after)):
        recs = metas(folder)
        if not recs:
            out.append(f"{name}: no complete record under {folder}\n")
            continue
        out.append(f"Cost per case, {name} ({os.path.relpath(folder, REPO)}):\n")
        out.append(table(header, [cost_row(c, m) for c, m in sorted(recs.items(), key=lambda x: x[1]["cstar"])]))
        totals = [r.get("cpu_s", r["wall_s"]) for r in recs.values()]
        out.append(f"\n{len(recs)} cases, {sum(totals) / 60:.1f} min in all, median {statistics.median(totals):.0f} s\n")
    for folder in summaries:
        recs = metas(folder)
        if not recs:
            out.append(f"no complete record under {folder}\n")
            continue
        groups = {}
        for case, m in recs.items():
            key = (m.get("contact_law"), m["dt_s"], m.get("outcome"), "made" if m.get("fill_made_here") else "loaded")
            groups.setdefault(key, []).append(cost_row(case, m))
        rows = []
        for (law, dt, outcome, fill), items in sorted(groups.items(), key=str):
            def med(i):
                v = [float(r[i].split()[0]) for r in items if r[i] != "-"]
                return f"{statistics.median(v):.{2 if i == 7 else 0}f}" if v else "-"
            rows.append((law, f"{dt:.0e}", outcome, fill, len(items), med(3), med(4), med(5), med(7)))
        totals = [m.get("cpu_s", m["wall_s"]) for m in recs.values()]
        out.append(f"Cost per case, medians by group ({os.path.relpath(folder, REPO)}, CPU s where recorded):\n")
        out.append(table(["law", "dt (s)", "outcome", "fill", "n", "fill (s)", "discharge (s)", "total (s)",
                          "M particle-steps/s/core"], rows))
        out.append(f"\n{len(recs)} cases, {sum(totals) / 3600:.2f} CPU h in all\n")
    return out


def dt_table(folder):
    recs = metas(folder)
    if not recs:
        return [f"time-step study: no complete record under {folder}\n"]
    groups = {}
    for case, m in recs.items():
        groups.setdefault((m["cstar"], m["dt_s"]), []).append((case, m))
    rows = []
    for (cstar, dt), items in sorted(groups.items()):
        h = [m["h_bed_m"] for _, m in items]
        td = [m["T_d_s"] for _, m in items if m["T_d_s"] is not None]
        cost = [m.get("cpu_s") or (m["wall_s"] - m.get("fill_wall_s", 0)) for _, m in items]

        def spread(v, fmt):
            if not v:
                return "-"
            return (fmt.format(statistics.mean(v)) + (" +- " + fmt.format(statistics.stdev(v)) if len(v) > 1 else ""))
        rows.append((f"{cstar:g}", f"{dt:.0e}", len(items), ", ".join(str(m["seed"]) for _, m in items),
                     spread(h, "{:.4f}"), spread(td, "{:.3f}"),
                     ", ".join(sorted({m["outcome"] for _, m in items})), f"{statistics.median(cost):.0f}"))
    pairs = []                                   # the same (c*, seed) at two dt: paired differences
    dts = sorted({dt for _, dt in groups})
    for cstar in sorted({c for c, _ in groups}):
        by_seed = {}
        for dt in dts:
            for _, m in groups.get((cstar, dt), []):
                by_seed.setdefault(m["seed"], {})[dt] = m
        for seed, d in sorted(by_seed.items()):
            if len(d) >= 2:
                lo, hi = d[dts[0]], d[dts[-1]]
                dT = (hi["T_d_s"] - lo["T_d_s"]) if None not in (hi["T_d_s"], lo["T_d_s"]) else None
                pairs.append((f"{cstar:g}", seed, f"{1e3 * (hi['h_bed_m'] - lo['h_bed_m']):+.2f}",
                              f"{dT:+.2f}" if dT is not None else "-", f"{lo['outcome']} / {hi['outcome']}"))
    out = ["Time-step study (3,000 spheres; mean +- sd over seeds; cost: median CPU s if recorded, else "
           "discharge wall s on a shared machine):\n",
           table(["c*", "dt (s)", "n", "seeds", "h_bed (m)", "T_d (s)", "outcomes", "cost (s)"], rows), ""]
    if pairs:
        out += [f"Paired by seed, dt {dts[-1]:.0e} minus {dts[0]:.0e}:\n",
                table(["c*", "seed", "h_bed (mm)", "T_d (s)", "outcomes"], pairs), ""]
    return out


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--before", default=os.path.join(REPO, "results", "dem-archive", "regime-F10"))
    p.add_argument("--after", default=os.path.join(REPO, "results", "dem"))
    p.add_argument("--dt-study", default=os.path.join(REPO, "results", "bench", "dt-study"))
    p.add_argument("--summary", nargs="*", default=[os.path.join(REPO, "results", "transition")],
                   help="campaign folders tabulated as per-group medians (default results/transition)")
    a = p.parse_args(argv)
    for name in ("before", "after", "dt_study"):
        if not os.path.isdir(getattr(a, name)):
            p.error(f"--{name.replace('_', '-')} {getattr(a, name)!r} is not a folder")
    summaries = [f for f in a.summary if os.path.isdir(f)]
    print("\n".join(cost_tables(a.before, a.after, summaries) + dt_table(a.dt_study)))


if __name__ == "__main__":
    main(sys.argv[1:])
