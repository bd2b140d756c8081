"""python -m analysis.bridge_model: the bridge-model study (compute.py's doc) from its records to
results/bridge_model_summary.json, results/bridge_model.md, its two figures and its CSV tables
(results/bridge-model/records.csv, cells.csv, stoprule.csv, labels_old_new.csv); with --plan, the band seeds
the criteria still need as a sweep table."""
import json
import subprocess
import sys
from pathlib import Path

from ..alpha import fitting
from ..core import cli
from ..core.output import clean, read_cache, write_atomic, write_json
from .compute import analyse
from .plan import band_plan, plan_table, planned_cases
from .render import CSV_DIR, alpha_fit_figure, csv_tables, figure, report

PROG = "python -m analysis.bridge_model"
#: the summary the classifier's labels replace: results/bridge_model_summary.json as committed before them
#: (old criteria: T_d >= 3x dry or a 20 % slow fraction), read from git for labels_old_new.csv
OLD_SUMMARY_COMMIT = "cabccc5fa52c42313c31b7e5406b9b27b8f8f924"
OLD_SUMMARY_PATH = "results/bridge_model_summary.json"


def old_cells(repo=Path(__file__).resolve().parents[2]):
    """The cells of the old summary (OLD_SUMMARY_COMMIT), or None where git or that commit is not at hand."""
    try:
        text = subprocess.run(["git", "-C", str(repo), "show", f"{OLD_SUMMARY_COMMIT}:{OLD_SUMMARY_PATH}"],
                              capture_output=True, text=True, check=True, timeout=60).stdout
        return json.loads(text).get("cells")
    except (OSError, subprocess.SubprocessError, ValueError):
        return None


def main(argv=None):
    p = cli.parser(PROG, __doc__)
    p.add_argument("--bridge-model", default="results/bridge-model")
    p.add_argument("--transition", default="results/transition")
    p.add_argument("--plan", metavar="TABLE", help="write the band seeds the criteria still need as a sweep table "
                   "(yade_scripts/tables/bridge-model-2-band-*.table) and stop; the report is not written")
    p.add_argument("--force", action="store_true", help="with --plan: replace an existing table")
    a = p.parse_args(argv)
    bad = cli.missing(a, folders=("bridge_model", "transition"))
    if a.plan and Path(a.plan).exists() and not a.force:
        bad.append(f"--plan {a.plan}: exists (--force replaces it)")
    if bad:
        return cli.fail(PROG, bad)
    fracosc, cache = None, None
    if not a.plan:
        fracosc, why = fitting.load_fracosc()
        if fracosc is None:
            return cli.fail(PROG, [f"no alpha fits: {why}"])
        cache = read_cache(Path(a.results) / "bridge_model_summary.json")     # the transition study's reader
    summary = clean(analyse(a.bridge_model, a.transition, fracosc, cache, progress=lambda m: print(m, flush=True),
                            old_cells=None if a.plan else old_cells()))
    if a.plan:
        plan = band_plan(summary["records"], summary["cells"], planned_cases(Path(a.plan).parent, skip=a.plan))
        text, cpu = plan_table(plan, summary["cost"])
        write_atomic(a.plan, text)
        print(f"{PROG}: {a.plan}: {len(plan)} band case(s), about {cpu / 3600:.1f} CPU-h; bands: " +
              "; ".join(f"{d} c*K {', '.join(f'{x:g}' for x in b) or '-'}" for d, b in summary["bands"].items()))
        return cli.EXIT_OK
    write_json(Path(a.results) / "bridge_model_summary.json", summary)
    write_atomic(Path(a.results) / "bridge_model.md", report(summary))
    for name, text in csv_tables(summary).items():
        write_atomic(Path(a.results) / CSV_DIR / name, text)
    figure(summary, Path(a.figures) / "fig_bridge_model_map.png")
    alpha_fit_figure(summary, {"bridge-model": a.bridge_model, "transition": a.transition}, fracosc,
                     Path(a.figures) / "fig_bridge_model_alpha.png")
    print(f"{PROG}: {len(summary['records'])} records, {len(summary['cells'])} cells, "
          f"{len(summary['stop_rule'])} stop-rule reruns; " +
          "; ".join(f"{x['id']} {x['answer']}" for x in summary["answers"]))
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
