"""python3 -m analysis.transition: the transition outputs alone (load -> compute -> summary ->
render): results/transition_summary.json, the transition figures and optionally the report sections."""
import os
import shutil
import sys
import tempfile
from pathlib import Path

from ..alpha import fitting
from ..core import cli
from ..core.output import read_cache, write_atomic
from .compute import SUMMARY_NAME, TABLES_DIR, analyse, load, write_summary
from .render import make_figures, report_sections


PROG = "python3 -m analysis.transition"


def run(transition_dir, dry_dir=None, tables_dir=TABLES_DIR, results_dir="results", figures_dir="figures",
        lenient=False, refit=False, report_path=None, progress=print):
    """Load, analyse and write the transition outputs alone: <results>/transition_summary.json,
    the figures, and (report_path) the report sections as markdown. Strict (default): any data
    problem raises SystemExit-like `TransitionDataError` before anything is written.
    Returns (summary, written paths)."""
    study = load(transition_dir, dry_dir, tables_dir)
    if study.problems and not lenient:
        raise TransitionDataError(study.problems)
    fracosc, reason = fitting.load_fracosc()
    if fracosc is None and not lenient:
        raise TransitionDataError([("fracosc", f"no eq. (8) fits: {reason}")])
    results_dir, figures_dir = Path(results_dir), Path(figures_dir)
    cache = None if refit else read_cache(results_dir / SUMMARY_NAME)
    summary = analyse(study, fracosc, cache, progress)
    figures_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".transition-staging-", dir=figures_dir))
    try:
        staged = make_figures(summary, staging, fracosc)
        written = [figures_dir / p.name for p in staged]
        for src, dest in zip(staged, written):
            os.replace(src, dest)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    written.append(write_summary(results_dir / SUMMARY_NAME, summary))
    if report_path:
        report_path = Path(report_path)
        write_atomic(report_path, "# Transition over seeds\n\n" + "\n".join(report_sections(summary, written)))
        written.append(report_path)
    return summary, written


class TransitionDataError(ValueError):
    """Data problems of a strict transition run: `.problems` = [(case, reason)]."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__(f"{len(self.problems)} transition data problem(s): "
                         + "; ".join(f"{c}: {w}" for c, w in self.problems[:5])
                         + (" ..." if len(self.problems) > 5 else ""))


def main(argv=None):
    """python3 -m analysis.transition: the transition outputs alone (no Figs. 4-8, no report.md)."""
    p = cli.parser(PROG, main.__doc__)
    p.add_argument("--transition", default="results/transition")
    p.add_argument("--dry-sensitivity", default="results/dry-sensitivity")
    p.add_argument("--tables", default=str(TABLES_DIR), help="campaign tables (what is planned)")
    p.add_argument("--report", default=None, help="also write the report sections to this markdown file")
    p.add_argument("--lenient", action="store_true")
    p.add_argument("--refit", action="store_true")
    a = p.parse_args(argv)
    bad = cli.missing(a, folders=("transition",))
    if bad:
        return cli.fail(PROG, bad)
    try:
        summary, written = run(a.transition, a.dry_sensitivity, a.tables, a.results, a.figures, a.lenient,
                               a.refit, a.report, progress=lambda m: print(f"analysis: {m}"))
    except TransitionDataError as err:
        return cli.fail(PROG, [f"{case}: {why}" for case, why in err.problems], cli.EXIT_DATA,
                        tail=f"{len(err.problems)} problem(s); nothing written (--lenient writes anyway)")
    cli.complain(PROG, summary["problems"], "WARNING (lenient)")
    print(f"{PROG}: {summary['n_records']} record(s), {summary['cpu_s']:.1f} s CPU")
    print(f"{PROG}: {summary['irregular']['sentence']}")
    for path in written:
        print(f"{PROG}: wrote {path}")
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
