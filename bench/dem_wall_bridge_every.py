"""Wall bridges every K = 5 steps against every step: the same physics, statistically? From records, plain Python.

    python3 -m bench.dem_wall_bridge_every [--k5 results/wall-bridge-every] [--bridge-model results/bridge-model]

Prints (`make bench` runs it) the two VW cells of yade_scripts/tables/wall-bridge-every-k5.table (c* K 1.5 and
10.5, 5 seeds, --wall-bridge-every 5) beside the committed cells they must reproduce (K = 1), read by the
analysis's own classifier (analysis.core.classify, the design's dry controls VD-dry-s1..s5), and the verdict
under the criteria fixed in that table's header before the runs: every outcome count within the exact 95 %
interval of the committed count, and the median T_d and t90 within the committed seeds' range. A cell with
records missing is "open". Measures nothing itself.
"""
import argparse
import collections
import os
import sys

from analysis.core import classify
from analysis.core.records import read_case
from analysis.core.stats import spread
from bench import REPO
from bench.dem_stiffness import SEEDS, cell_verdict, read_cases

#: the committed K = 1 cells the table names (results/bridge_model_summary.json judges these), per c* K
REFERENCE = {1.5: [f"VW-K2-c0.75-s{s}" for s in SEEDS],
             10.5: ["VW-K14-c0.75-s5"] + [f"VW-K14-c0.75-s{s}-x" for s in (1, 2, 3, 4)]}
K5 = {1.5: [f"VW-K2-c0.75-s{s}-e5" for s in SEEDS], 10.5: [f"VW-K14-c0.75-s{s}-e5" for s in SEEDS]}


def _row(what, recs, labels):
    cpu = spread([(r.meta["cpu_s"] - r.meta["fill_cpu_s"]) / r.meta["sim_end_s"] for r in recs])
    med = lambda name: spread([getattr(x, name) for x in labels])   # noqa: E731
    fmt = lambda s: "-" if s["median"] is None else f"{s['median']:.3g} [{s['min']:.3g}-{s['max']:.3g}]"  # noqa: E731
    return [what, str(len(recs)), "-" if cpu["median"] is None else f"{cpu['median']:.0f}",
            ", ".join(f"{o} {k}" for o, k in sorted(collections.Counter(x.outcome for x in labels).items())),
            fmt(med("T_d")), fmt(med("t90"))]


def rows(k5_folder, bm_folder):
    """The table's rows and one verdict line per cell."""
    dry = classify.dry_reference([read_case(os.path.join(bm_folder, f"VD-dry-s{s}")) for s in SEEDS])
    table, verdicts = [], []
    for x in (1.5, 10.5):
        ref, _ = read_cases(bm_folder, REFERENCE[x])
        new, missing = read_cases(k5_folder, K5[x])
        lr, ln = [classify.classify(r, dry) for r in ref], [classify.classify(r, dry) for r in new]
        table += [_row(f"VW c*K {x:g}, every step (committed)", ref, lr), _row(f"VW c*K {x:g}, every 5 steps", new, ln)]
        if missing:
            verdicts.append(f"- c*K {x:g}: open ({len(missing)} of 5 records missing)")
        else:
            ok, why = cell_verdict(lr, ln, fields=("T_d", "t90"))
            verdicts.append(f"- c*K {x:g}: " + ("the same physics (pass)" if ok else "fail: " + "; ".join(why)))
    return table, verdicts


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--k5", default=str(REPO / "results" / "wall-bridge-every"), help="the K = 5 records")
    p.add_argument("--bridge-model", default=str(REPO / "results" / "bridge-model"),
                   help="the committed K = 1 cells and the dry controls VD-dry-s1..s5")
    a = p.parse_args(argv)
    if not os.path.isdir(a.bridge_model):
        sys.exit(f"dem_wall_bridge_every: --bridge-model {a.bridge_model}: no such folder")
    table, verdicts = rows(a.k5, a.bridge_model)
    head = ["cell", "seeds", "CPU / sim s", "outcomes", "T_d (s)", "t90 (s)"]
    print("## Wall bridges every 5 steps against every step (silo.py --wall-bridge-every)\n")
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for r in table:
        print("| " + " | ".join(r) + " |")
    print("\nmedian [min-max] over the seeds. K = 5 may be used by the campaigns only if both cells pass "
          "(criteria fixed before the runs, yade_scripts/tables/wall-bridge-every-k5.table):")
    print("\n".join(verdicts))


if __name__ == "__main__":
    main()
