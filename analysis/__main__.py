"""Command line: regenerate fits, figures and the report from the committed DEM records.

    python3 -m analysis --results results --figures figures [--dem results/dem]
                        [--sweep-table yade_scripts/sweep.table] [--lenient] [--refit]
                        [--snapshots results/transition] [--transition results/transition]
                        [--dry-sensitivity results/dry-sensitivity] [--transition-tables DIR]

Reads  <dem>/<case>/{record.csv, meta.json, wall_stress.csv}
Strict by default: a refused record, a Fig. 7 c* or a sweep-table case without an accepted
record, a broken wall_stress.csv, a missing one for the dry case Fig. 5 draws, or fits made
impossible (no fracosc.fit) is an error: one message per problem naming the case and the
reason, exit status 1 and NOTHING written. --lenient writes the outputs anyway; the report
and fits.json then list what was left out. Bad arguments (a --results, --dem or --sweep-table
that does not exist) exit with status 2. All outputs are computed first and then moved into
place (temporary names, os.replace), so a failed run leaves the existing ones untouched.
Fits of a case are reused from an existing <results>/fits.json when its record, meta,
the code of the fits (alpha/fitting.py's FIT_SOURCES) are unchanged (sha256 key); --refit forces.
Writes <results>/fits.json; <results>/report.md, an index (a generated summary, one line and a link per
       study report, the data problems, the stale records grouped by reason with <results>/stale_records.csv);
       the sweep study's report <results>/dem/report.md with its per-record CSVs (fits.csv,
       early_warning.csv, early_warning_summary.csv); <figures>/{fig4_bcrit, fig5_wall_stress,
       fig6_dry_discharge, fig7_height_loss, fig8_alpha_lambda, early_warning, fig_bridge_force}.{png,pdf},
       <figures>/fig_snapshots.png and fig_velocity_profile.png from <snapshots>/<case>/snapshots.npz
       (analysis/sweep/snapshots.py; a chosen case whose file is missing or broken is a data problem)
When <results>/transition (--transition) exists, also the transition analysis over seeds
(analysis/transition; its refused or missing planned cases are data problems like the others):
<results>/transition_summary.json, the study's report <transition>/report.md and <figures>/{fig_parch, fig_regime_map,
fig8a_alpha_seeds}.{png,pdf}.
"""
import collections
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

from .sweep import compute, figures, index, report, snapshots
from .transition import compute as transition, render as transition_report
from .alpha import fitting
from .core import cli, output, records, silo_theory
from .core.output import read_cache

REPO = Path(__file__).resolve().parents[1]
PROG = "analysis"     # the name every message of the run starts with


def sources_sha256(repo=REPO):
    """Short sha256 of the code of the analysis and fracosc sources (fitting.code_text: comments,
    docstrings and layout left out): names the code that made the report."""
    paths = sorted(list((repo / "analysis").rglob("*.py")) + list((repo / "fracosc").glob("*.py")))
    return fitting.code_key([str(p.relative_to(repo)) for p in paths], repo)[:16]


def parser():
    """The command line of `python3 -m analysis` (module doc)."""
    p = cli.parser("python3 -m analysis", __doc__)
    p.add_argument("--dem", default=None, help="DEM case directories (default <results>/dem)")
    p.add_argument("--sweep-table", default=str(REPO / "yade_scripts" / "sweep.table"),
                   help="yade-batch table naming the expected cases")
    p.add_argument("--lenient", action="store_true",
                   help="write the outputs even when records are refused or missing (strict, the "
                        "default: any data problem fails the run; the report lists what was left out)")
    p.add_argument("--transition", default=None, help="transition campaign records, analysed when the "
                   "folder exists (default <results>/transition; analysis/transition)")
    p.add_argument("--dry-sensitivity", default=None, help="dry-T_d sensitivity records "
                   "(default <results>/dry-sensitivity)")
    p.add_argument("--transition-tables", default=str(transition.TABLES_DIR),
                   help="folder of the campaign tables that say which transition cases are planned")
    p.add_argument("--accept-stale", action="store_true",
                   help="use records not made under today's scene-physics version (yade_scripts/case_io.py "
                        "PHYSICS_VERSION); the report lists them")
    p.add_argument("--refit", action="store_true",
                   help="refit every case even when fits.json holds fits of identical inputs")
    p.add_argument("--snapshots", default=None,
                   help="case folders whose snapshots.npz the snapshot figures draw (default "
                        "<results>/transition, then <results>/snapshot-cases for a regime it lacks; a "
                        "default that does not exist gives an empty section)")
    return p


def check_arguments(args, results, dem):
    """Messages for arguments that name nothing usable (exit status 2)."""
    bad = []
    if not results.is_dir():
        bad.append(f"--results {results}: no such directory")
    if not dem.is_dir():
        bad.append(f"--dem {dem}: no such directory (DEM case records)")
    table = Path(args.sweep_table)
    if not table.is_file():
        bad.append(f"--sweep-table {table}: no such file")
    elif not records.sweep_cases(table):
        bad.append(f"--sweep-table {table}: no cases in it (needs a `description` column)")
    if args.snapshots and not Path(args.snapshots).is_dir():
        bad.append(f"--snapshots {args.snapshots}: no such directory (case folders with snapshots.npz)")
    bad += [f"--{name} {value}: no such directory" for name, value in
            (("transition", args.transition), ("dry-sensitivity", args.dry_sensitivity))
            if value is not None and not Path(value).is_dir()]
    return bad


def load(args, results, dem):
    """The run's records and every data problem: the sweep's records (refused, missing, stale),
    the snapshot plan and the transition study when its folder exists."""
    trans_dir = Path(args.transition) if args.transition else results / "transition"
    dry_dir = Path(args.dry_sensitivity) if args.dry_sensitivity else results / "dry-sensitivity"
    recs, refused = records.read_all(dem)
    missing = compute.missing_cases(recs, records.sweep_cases(args.sweep_table), refused)
    problems = compute.data_problems(recs, refused, missing, dem)
    stale = records.stale_records(recs)
    snaps = snapshots.prepare(Path(args.snapshots) if args.snapshots else results / "transition",
                              fallback_dirs=() if args.snapshots else (results / "snapshot-cases",))
    problems += snaps.problems
    study = transition.load(trans_dir, dry_dir, args.transition_tables) if trans_dir.is_dir() else None
    if study is not None:                  # the transition's problems are data problems too
        print(f"analysis: transition: {len(study.cases)} record(s) accepted from {trans_dir}")
        problems += study.problems
        stale += records.stale_records([c.record for c in study.cases])
    # a record stale for a stated reason (its physics version is known) is used and listed; one whose
    # physics was never dated is a data problem unless --accept-stale
    unknown = [(case, why) for case, why, known in stale if not known]
    if unknown and not args.accept_stale:
        problems += [(case, why + "; --accept-stale uses it anyway") for case, why in unknown]
    by_reason = collections.Counter(why for _, why, known in stale if known or args.accept_stale)
    for why, n in sorted(by_reason.items()):
        print(f"analysis: {n} stale record(s) used (listed in the report): {why}")
    print(f"analysis: {len(recs)} record(s) accepted from {dem}"
          + (f", {len(refused)} refused" if refused else ""))
    for r in recs:
        if r.meta.get("synthetic"):
            print(f"analysis: WARNING {r.case} is a SYNTHETIC record, not DEM", file=sys.stderr)
        if r.censored:
            print(f"analysis: {r.case}: still flowing at t_max, censored record (T_d {r.T_d_text})")
    return SimpleNamespace(recs=recs, refused=refused, missing=missing, problems=problems, stale=stale,
                           snaps=snaps, study=study, trans_dir=trans_dir)


def fits_cache(results, refit):
    """The "cases" of an existing <results>/fits.json (None with --refit or when unreadable)."""
    if refit or not (results / "fits.json").is_file():
        return None
    try:
        return json.loads((results / "fits.json").read_text()).get("cases")
    except (json.JSONDecodeError, AttributeError):
        return None


SWEEP_DIR = "dem"          # <results>/dem: the sweep study's report and CSVs, beside its records


def _read_summary(path):
    """A study's summary JSON (results/bridge_model_summary.json, jenike_summary.json), or None."""
    try:
        return json.loads(Path(path).read_text()) if Path(path).is_file() else None
    except (json.JSONDecodeError, OSError):
        return None


def reports(run, args, results, dem, written):
    """{path: text} of every report file: the index <results>/report.md, the sweep study's report and
    CSVs under <results>/dem, the transition study's report in its folder, the stale-record CSV."""
    recs, fits, trans = run.recs, run.fits, run.trans
    dry = compute.record_for(recs, 0.0)
    table1_rows = silo_theory.table1_recomputed()
    shear_path = results / "shear" / "summary.json"
    stale = [(c, w) for c, w, known in run.stale if known or args.accept_stale]
    index_path, sweep_dir = results / "report.md", results / SWEEP_DIR
    sweep_path = sweep_dir / "report.md"
    snap_written = [p for p in written if p.name in snapshots.FIGURE_NAMES]
    sweep_text, sweep_csvs = report.sweep_report(
        dem_dir=dem, records=recs, refused=run.refused, missing=run.missing, fits=fits,
        fit_problem=run.fit_problem, table1_rows=table1_rows, fig5_summary=compute.fig5_summary(dry),
        code_sha=run.code_sha, problems=run.problems, shear_summary=_read_summary(shear_path),
        snapshots_section=snapshots.section(run.snaps, snap_written),
        extra_sections=[report.commands_section(recs, fits, dem)], index_path=index_path, here=sweep_dir)
    out = {sweep_path: sweep_text}
    out.update({sweep_dir / name: report.csv_text(*table_) for name, table_ in sweep_csvs.items()})
    studies = [("The c* sweep (K = 1, one seed per c*)", sweep_path,
                "records, h_bed and T_d, the eq. (8) fits, Table 1 and Fig. 4, Fig. 5, the early warning, the "
                "liquid bridge, snapshots; per record: "
                + ", ".join(report._link(sweep_dir / n, results) for n in sweep_csvs))]
    if trans:
        trans_path = Path(run.trans_dir) / "report.md"
        out[trans_path] = "\n".join(
            ["# Transition over seeds: P(arch), the irregular regime, alpha, the forecast, the dry T_d\n",
             f"Generated by `python3 -m analysis` (sha256 of the analysis/ and fracosc/ sources: {run.code_sha}); "
             f"summary `{results / transition.SUMMARY_NAME}`. Index of every study: "
             f"{report._link(index_path, trans_path.parent)}.\n"]
            + transition_report.report_sections(trans))
        studies.append(("Transition over seeds (c* x K, several seeds per cell)", trans_path,
                        "P(arch), T_d and stalls per (K, c*) cell, the regime map, alpha over seeds, which "
                        "observable, the arch forecast, the dry T_d sensitivity, the stop rule"))
    bridge = _read_summary(results / "bridge_model_summary.json")
    jenike = _read_summary(results / "jenike_summary.json")
    if (results / "bridge_model.md").is_file():
        studies.append(("Bridge-model campaign (wall bridges, constant-volume bridges, vibration)",
                        results / "bridge_model.md", "verdicts per hypothesis, the cells per design, the stop "
                        "rule, alpha per design (`python3 -m analysis.bridge_model`)"))
    if (results / "jenike.md").is_file():
        studies.append(("Jenike's flow properties of the DEM material and his b_crit", results / "jenike.md",
                        "the known answers, the flow functions, b_crit against the DEM's critical outlet, the "
                        "designs (`python3 -m analysis.jenike`)"))
    stale_csv = results / "stale_records.csv" if stale else None
    if stale_csv:
        out[stale_csv] = report.csv_text(*index.stale_rows(stale))
    out[index_path] = index.index_report(
        results_dir=results, records=recs, fits=fits, table1_rows=table1_rows, code_sha=run.code_sha,
        dem_dir=dem, studies=studies, problems=run.problems, stale=stale, stale_csv=stale_csv, transition=trans,
        bridge_summary=bridge, jenike_summary=jenike, figures_written=written)
    return out


def publish(run, args, results, figs, dem):
    """Render every figure, fits.json, the reports and the transition summary under temporary names
    (figures in a staging directory beside them, the files as hidden ones beside theirs); only a
    whole run replaces the outputs, each by os.replace, and a failed one removes what it made.
    Returns the paths written."""
    recs, fits, fracosc, trans = run.recs, run.fits, run.fracosc, run.trans
    dry = compute.record_for(recs, 0.0)
    table1_rows = silo_theory.table1_recomputed()
    run.code_sha = sources_sha256()
    figs.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".analysis-staging-", dir=figs))
    fits_path = results / "fits.json"
    tmp = lambda p: p.with_name(f".{p.name}.analysis-tmp")      # noqa: E731 - a hidden name beside p
    temps = [tmp(fits_path), tmp(results / transition.SUMMARY_NAME)]
    try:
        staged = []
        staged += figures.fig4_bcrit(table1_rows, staging)
        staged += figures.fig5_wall_stress(dry, staging)
        staged += figures.fig6_dry_discharge(dry, staging)
        staged += figures.fig7_fits(recs, fits, fracosc, staging)
        staged += figures.fig8_params(recs, fits, staging, fracosc)
        staged += figures.fig_early_warning(recs, fits, staging, fracosc)
        staged += figures.fig_bridge_force(staging)
        staged += snapshots.draw(run.snaps, staging)
        staged += transition_report.make_figures(trans, staging, fracosc) if trans else []
        written = [figs / path.name for path in staged]
        output.write_json(tmp(fits_path), compute.fits_document(recs, fits, run.fit_problem, run.refused,
                                                                run.missing, run.problems))
        moves = list(zip(staged, written)) + [(tmp(fits_path), fits_path)]
        texts = reports(run, args, results, dem, written)
        for path, text in texts.items():
            path.parent.mkdir(parents=True, exist_ok=True)
            temps.append(tmp(path))
            case_io_write(tmp(path), text)
            moves.append((tmp(path), path))
        if trans:
            trans_path = results / transition.SUMMARY_NAME
            moves.append((transition.write_summary(tmp(trans_path), trans), trans_path))
        for src, dest in moves:
            os.replace(src, dest)
    finally:
        for t in temps:
            t.unlink(missing_ok=True)
        shutil.rmtree(staging, ignore_errors=True)
    index = results / "report.md"
    return [fits_path, index] + [p for p in texts if p != index] + written + (
        [results / transition.SUMMARY_NAME] if trans else [])


def case_io_write(path, text):
    """Write `text` to `path` (fsynced; the caller renames it into place)."""
    records.case_io.write_atomic(path, text, publish=False)


def main(argv=None):
    args = parser().parse_args(argv)
    results, figs = Path(args.results), Path(args.figures)
    dem = Path(args.dem) if args.dem else results / "dem"
    bad = check_arguments(args, results, dem)
    if bad:
        return cli.fail(PROG, bad, tail="nothing written")

    def fail(problems_):
        return cli.fail(PROG, [f"{case}: {why}" for case, why in problems_], cli.EXIT_DATA,
                        tail=f"{len(problems_)} problem(s); nothing written, existing outputs untouched "
                             "(--lenient writes them without the cases above)")

    run = load(args, results, dem)
    if run.problems and not args.lenient:
        return fail(run.problems)
    cli.complain(PROG, [f"{case}: {why}" for case, why in run.problems], "WARNING (lenient)")
    run.fits, run.fit_problem = fitting.fit_all(run.recs, cache=fits_cache(results, args.refit),
                                                progress=lambda m: print(f"analysis: {m}"))
    if run.fit_problem:
        if not args.lenient:
            return fail([("fracosc", f"no eq. (8) fits: {run.fit_problem}")])
        run.problems.append(("fracosc", f"no eq. (8) fits: {run.fit_problem}"))
        cli.complain(PROG, [f"no eq. (8) fits: {run.fit_problem}"], "WARNING (lenient)")
    run.fracosc, _ = fitting.load_fracosc()
    run.trans = None if run.study is None else transition.analyse(
        run.study, run.fracosc, None if args.refit else read_cache(results / transition.SUMMARY_NAME),
        progress=lambda m: print(f"analysis: {m}"))
    written = publish(run, args, results, figs, dem)
    print(f"analysis: wrote {written[0]} (fits of {len(run.fits)} case(s))")
    for path in written[1:]:
        print(f"analysis: wrote {path}")
    if run.problems:
        print(f"analysis: lenient run: {len(run.problems)} problem(s), listed in {written[1]}", file=sys.stderr)
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
