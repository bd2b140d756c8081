"""python -m analysis.jenike: Jenike's flow properties of the DEM material and b_crit against the
DEM's critical outlet (compute.py's doc) into results/jenike_summary.json, results/jenike.md and
figures/fig_jenike.png; with --followups, the outlet table's rows for widths with mixed outcomes."""
import sys
from pathlib import Path

from ..core import cli
from ..core.output import clean, write_atomic, write_json
from ..core.records import case_io
from . import render as jenike_report
from .compute import BRIDGE_SUMMARY, analyse
from .outlets import DRY_SILO_RECORD, OUTLET_FOLDERS, OUTLET_TABLE, mixed_followups, outlet_outcomes, planned_widths


PROG = "python -m analysis.jenike"


def main(argv=None):
    p = cli.parser(PROG, __doc__)
    p.add_argument("--shear", default="results/shear")
    p.add_argument("--silo-record", default=DRY_SILO_RECORD)
    p.add_argument("--outlet-folders", nargs="*", default=list(OUTLET_FOLDERS),
                   help="folders of silo records for the DEM's critical outlet (missing ones are skipped)")
    p.add_argument("--bridge-summary", default=BRIDGE_SUMMARY,
                   help="the bridge-model summary whose design cells are read against Jenike (skipped when missing)")
    p.add_argument("--outlet-table", default=OUTLET_TABLE,
                   help="the outlet campaign's table: a verdict waits for every width it plans (skipped when missing)")
    p.add_argument("--followups", metavar="TABLE",
                   help="print the rows the outlet table TABLE gains where a width's first seeds have mixed outcomes "
                        "(seeds up to OUTLET_MIXED_SEEDS), as a table, and write nothing")
    a = p.parse_args(argv)
    if a.followups:
        try:
            text = mixed_followups(outlet_outcomes([f for f in a.outlet_folders if Path(f).is_dir()]), a.followups)
        except case_io.TableError as err:
            return cli.fail(PROG, [f"--followups {err}"])
        print(text, end="")
        return cli.EXIT_OK
    summary_json = Path(a.shear) / "summary.json"
    bad = ([] if summary_json.is_file() else [f"{summary_json}: no such file"]) \
        + cli.missing(a, folders=("results", "figures"), files=("silo_record",))
    if bad:
        return cli.fail(PROG, bad[:1])
    try:
        planned = planned_widths(a.outlet_table)      # a bad table is named before the analysis starts
    except case_io.TableError as err:
        return cli.fail(PROG, [f"--outlet-table {err}"])
    summary = clean(analyse(a.shear, a.silo_record, a.outlet_folders, a.bridge_summary, planned))
    summary["sentence"] = jenike_report.sentence(summary)
    write_json(Path(a.results) / "jenike_summary.json", summary)
    write_atomic(Path(a.results) / "jenike.md", jenike_report.report(summary))
    jenike_report.figure(summary, Path(a.figures) / "fig_jenike.png")
    print(f"{PROG}: {len(summary['materials'])} materials; known answer: "
          + ("none" if not summary["known_answer"] else
             f"delta {'ok' if summary['known_answer']['delta_ok'] else 'NOT ok'}, "
             f"sigma_c {'ok' if summary['known_answer']['sigma_c_ok'] else 'NOT ok'}"))
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
