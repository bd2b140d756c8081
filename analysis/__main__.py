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
the fracosc sources and analysis/{fitting,records,paper}.py are byte-identical (sha256 key); --refit forces.
Writes <results>/fits.json, <results>/report.md, <figures>/{fig4_bcrit, fig5_wall_stress,
       fig6_dry_discharge, fig7_height_loss, fig8_alpha_lambda, early_warning, fig_bridge_force}.{png,pdf},
       <figures>/fig_snapshots.png and fig_velocity_profile.png from <snapshots>/<case>/snapshots.npz
       (analysis/snapshots.py; a chosen case whose file is missing or broken is a data problem)
When <results>/transition (--transition) exists, also the transition analysis over seeds
(analysis/transition.py; its refused or missing planned cases are data problems like the others):
<results>/transition_summary.json, report sections and <figures>/{fig_parch, fig_regime_map,
fig8a_alpha_seeds}.{png,pdf}.
"""
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .sweep import figures, report, snapshots
from .transition import compute as transition, render as transition_report
from .alpha import fitting
from .core import cli, output, paper, records, silo_theory
from .core.output import read_cache

REPO = Path(__file__).resolve().parents[1]
PROG = "analysis"     # the name every message of the run starts with


def sources_sha256(repo=REPO):
    """Short sha256 of the code of the analysis and fracosc sources (fitting.code_text: comments,
    docstrings and layout left out): names the code that made the report."""
    paths = sorted(list((repo / "analysis").rglob("*.py")) + list((repo / "fracosc").glob("*.py")))
    return fitting.code_key([str(p.relative_to(repo)) for p in paths], repo)[:16]


def stale_records(recs, history=None):
    """[(case, why)] of the records not made under today's scene-physics version
    (case_io.PHYSICS_VERSION; why: case_io.staleness's one line)."""
    history = records.case_io.physics_history() if history is None else history
    out = []
    for r in recs:
        why = None if r.meta.get("synthetic") else records.case_io.staleness(r.meta, history)
        if why:
            out.append((r.case, why))
    return out


def stale_section(stale, accepted):
    """Report section: the stale records, one line per reason with its count (empty when there are none)."""
    if not stale:
        return ""
    by_reason = {}
    for case, why in stale:
        by_reason.setdefault(why, []).append(case)
    lines = [f"## Stale records\n\n{len(stale)} record(s) were not made under today's scene-physics version "
             f"{records.case_io.PHYSICS_VERSION} (yade_scripts/case_io.py) and are used "
             + ("anyway (`--accept-stale`)" if accepted else "nevertheless") + ":\n"]
    lines += [f"- {len(cases)} record(s), e.g. `{cases[0]}`: {why}" for why, cases in sorted(by_reason.items())]
    return "\n".join(lines) + "\n"


def commands_section(recs, fits, dem):
    """Report section: the `fracosc fit` command that reproduces each Fig. 7 fit from the CLI."""
    rows = [(r.case, fitting.cli_command(r, dem)) for r in recs
            if (fits.get(r.case) or {}).get("fit", {}).get("success")]
    if not rows:
        return ""
    return ("## The fits from the command line\n\nEach record's eq. (8) fit above (sect4) is reproduced by "
            "`fracosc fit` given the same T, h_bed and final loss (its defaults fit T and take h_bed from "
            "the first sample, so a bare `fracosc fit record.csv` gives another fit):\n\n"
            + "\n".join(f"- `{case}`: `{cmd}`" for case, cmd in rows) + "\n")


def missing_cases(records_, sweep, refused=()):
    """Human-readable list of the Fig. 7 c* values and sweep cases with no accepted record."""
    have_c = {r.cstar for r in records_}
    have_case = {r.case for r in records_}
    out = [f"c* = {c:g} (Fig. 7{'abcd'[i]}): no record" for i, c in enumerate(paper.FIG7_CSTARS)
           if not any(abs(c - h) < 1e-9 for h in have_c)]
    out += [f"sweep case `{case}` (yade_scripts/sweep.table): "
            + ("record refused (see above)" if case in refused else "no record") for case in sweep
            if case not in have_case]
    return out


def data_problems(recs, refused, missing, dem):
    """Every data problem of a run as (case, reason): refused records, missing cases,
    broken wall-stress files, and a missing one where Fig. 5 needs it (the dry case)."""
    problems = [(case, why) for case, why in sorted(refused.items())]
    if not recs:
        problems.append((str(dem), "no DEM record found or accepted"))
    problems += [("missing", m) for m in missing]
    for r in recs:
        if r.wall_stress_problem:
            problems.append((r.case, f"broken wall stress: {r.wall_stress_problem}"))
    calibrations = {}
    for r in recs:
        if r.cstar > 0 and not r.meta.get("synthetic"):
            calibrations.setdefault(r.meta.get("calibration"), []).append(r.case)
    if len(calibrations) > 1:                 # one report, one calibration
        problems.append(("calibration", "records of different calibrations would be mixed: " + "; ".join(
            f"{name}: {', '.join(cases)}" for name, cases in sorted(calibrations.items(), key=str))))
    dry = figures.record_for(recs, 0.0)
    if dry is not None and dry.wall_stress is None and not dry.wall_stress_problem:
        problems.append((dry.case, f"{dry.path / 'wall_stress.csv'}: missing (Fig. 5 draws the wall "
                                   "stress of the dry c* = 0 case)"))
    return problems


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
    return bad


def main(argv=None):
    parser = cli.parser("python3 -m analysis", __doc__)
    parser.add_argument("--dem", default=None, help="DEM case directories (default <results>/dem)")
    parser.add_argument("--sweep-table", default=str(REPO / "yade_scripts" / "sweep.table"),
                        help="yade-batch table naming the expected cases")
    parser.add_argument("--lenient", action="store_true",
                        help="write the outputs even when records are refused or missing (strict, the "
                             "default: any data problem fails the run; the report lists what was left out)")
    parser.add_argument("--transition", default=None, help="transition campaign records, analysed when the "
                        "folder exists (default <results>/transition; analysis/transition.py)")
    parser.add_argument("--dry-sensitivity", default=None, help="dry-T_d sensitivity records "
                        "(default <results>/dry-sensitivity)")
    parser.add_argument("--transition-tables", default=str(transition.TABLES_DIR),
                        help="folder of the campaign tables that say which transition cases are planned")
    parser.add_argument("--accept-stale", action="store_true",
                        help="use records not made under today's scene-physics version (yade_scripts/case_io.py "
                             "PHYSICS_VERSION); the report lists them")
    parser.add_argument("--refit", action="store_true",
                        help="refit every case even when fits.json holds fits of identical inputs")
    parser.add_argument("--snapshots", default=None,
                        help="case folders whose snapshots.npz the snapshot figures draw (default "
                             "<results>/transition, then <results>/snapshot-cases for a regime it lacks; a "
                             "default that does not exist gives an empty section)")
    args = parser.parse_args(argv)
    results, figs = Path(args.results), Path(args.figures)
    dem = Path(args.dem) if args.dem else results / "dem"

    bad = check_arguments(args, results, dem)
    if args.snapshots and not Path(args.snapshots).is_dir():
        bad.append(f"--snapshots {args.snapshots}: no such directory (case folders with snapshots.npz)")
    bad += [f"--{name} {value}: no such directory" for name, value in
            (("transition", args.transition), ("dry-sensitivity", args.dry_sensitivity))
            if value is not None and not Path(value).is_dir()]
    trans_dir = Path(args.transition) if args.transition else results / "transition"
    dry_dir = Path(args.dry_sensitivity) if args.dry_sensitivity else results / "dry-sensitivity"
    if bad:
        return cli.fail(PROG, bad, tail="nothing written")

    recs, refused = records.read_all(dem)
    missing = missing_cases(recs, records.sweep_cases(args.sweep_table), refused)
    problems = data_problems(recs, refused, missing, dem)
    stale = stale_records(recs)
    snaps = snapshots.prepare(Path(args.snapshots) if args.snapshots else results / "transition",
                              fallback_dirs=() if args.snapshots else (results / "snapshot-cases",))
    problems += snaps.problems
    study = transition.load(trans_dir, dry_dir, args.transition_tables) if trans_dir.is_dir() else None
    if study is not None:                  # the transition's problems are data problems too
        print(f"analysis: transition: {len(study.cases)} record(s) accepted from {trans_dir}")
        problems += study.problems
        stale += stale_records([c.record for c in study.cases])
    if stale and not args.accept_stale:
        problems += [(case, why + "; --accept-stale uses it anyway") for case, why in stale]
    for case, why in stale if args.accept_stale else ():
        print(f"analysis: WARNING {case}: {why} (used: --accept-stale)", file=sys.stderr)
    print(f"analysis: {len(recs)} record(s) accepted from {dem}"
          + (f", {len(refused)} refused" if refused else ""))
    for r in recs:
        if r.meta.get("synthetic"):
            print(f"analysis: WARNING {r.case} is a SYNTHETIC record, not DEM", file=sys.stderr)
        if r.censored:
            print(f"analysis: {r.case}: still flowing at t_max, censored record (T_d {r.T_d_text})")

    def fail(problems_):
        return cli.fail(PROG, [f"{case}: {why}" for case, why in problems_], cli.EXIT_DATA,
                        tail=f"{len(problems_)} problem(s); nothing written, existing outputs untouched "
                             "(--lenient writes them without the cases above)")

    if problems and not args.lenient:
        return fail(problems)
    cli.complain(PROG, [f"{case}: {why}" for case, why in problems], "WARNING (lenient)")

    cache = None
    if not args.refit and (results / "fits.json").is_file():
        try:
            cache = json.loads((results / "fits.json").read_text()).get("cases")
        except (json.JSONDecodeError, AttributeError):
            cache = None
    fits, fit_problem = fitting.fit_all(recs, cache=cache, progress=lambda m: print(f"analysis: {m}"))
    if fit_problem:
        if not args.lenient:
            return fail([("fracosc", f"no eq. (8) fits: {fit_problem}")])
        problems.append(("fracosc", f"no eq. (8) fits: {fit_problem}"))
        cli.complain(PROG, [f"no eq. (8) fits: {fit_problem}"], "WARNING (lenient)")
    fracosc, _ = fitting.load_fracosc()
    trans = None if study is None else transition.analyse(
        study, fracosc, None if args.refit else read_cache(results / transition.SUMMARY_NAME),
        progress=lambda m: print(f"analysis: {m}"))

    dry = figures.record_for(recs, 0.0)
    table1_rows = silo_theory.table1_recomputed()
    geom = silo_theory.geometry_from_meta(dry.meta) if dry is not None else silo_theory.Geometry()
    dry_row = paper.table1_row("dry")
    profile = silo_theory.wall_stress_profile(geom, dry.h_bed if dry else paper.H_BED_DEM_DRY_M,
                                              dry_row.rho_b, dry_row.phi_deg, dry_row.delta_deg,
                                              dry_row.phi_w_deg)
    fig5_rows = silo_theory.fig5_numbers(profile)
    if dry is not None and dry.wall_stress is not None:
        fig5_rows.append(("DEM peak sigma_n (Pa) at z (m)", f"{dry.wall_stress.sigma_n.max():.0f} at "
                          f"{dry.wall_stress.z[dry.wall_stress.sigma_n.argmax()]:.3f}"))
        ratios = silo_theory.dem_over_theory(profile, dry.wall_stress.z, dry.wall_stress.sigma_n)
        for name, label in (("hopper", "hopper"), ("section", "vertical section")):
            fig5_rows.append((f"median DEM / theory, {label}", "n/a" if ratios[name] is None
                              else f"{ratios[name]:.2f}"))
    else:
        fig5_rows.append(("DEM wall stress", "no DEM wall-stress record"
                          + (f" ({dry.wall_stress_problem})" if dry is not None and dry.wall_stress_problem else "")))
    shear_path = results / "shear" / "summary.json"
    shear_summary = json.loads(shear_path.read_text()) if shear_path.is_file() else None
    fig5_summary = {"formulas": silo_theory.__doc__.split("\n\n", 1)[1].strip(), "rows": fig5_rows}

    # everything is made under temporary names first (figures in a staging directory beside
    # them, fits.json and report.md as hidden files beside theirs); only a whole run replaces
    # the outputs, each by os.replace, and a failed one removes what it made
    figs.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".analysis-staging-", dir=figs))
    fits_path, report_path = results / "fits.json", results / "report.md"
    fits_tmp, report_tmp = (p.with_name(f".{p.name}.analysis-tmp") for p in (fits_path, report_path))
    try:
        staged = []
        staged += figures.fig4_bcrit(table1_rows, staging)
        staged += figures.fig5_wall_stress(dry, staging)
        staged += figures.fig6_dry_discharge(dry, staging)
        staged += figures.fig7_fits(recs, fits, fracosc, staging)
        staged += figures.fig8_params(recs, fits, staging, fracosc)
        staged += figures.fig_early_warning(recs, fits, staging, fracosc)
        staged += figures.fig_bridge_force(staging)
        snap_staged = snapshots.draw(snaps, staging)
        staged += snap_staged
        staged += transition_report.make_figures(trans, staging, fracosc) if trans else []
        written = [figs / path.name for path in staged]

        code_sha = sources_sha256()
        fits_doc = {"generated_by": "python -m analysis", "fit_code_sha256": fitting.code_key()[:16],
                    "numeric_environment": fitting.numeric_environment(),
                    "conventions": fitting.__doc__.split("\n\n")[1].strip(),
                    "fit_problem": fit_problem, "cases": fits, "refused": refused, "missing": missing,
                    "lenient_problems": [f"{case}: {why}" for case, why in problems],
                    "provenance": {r.case: {k: r.meta.get(k) for k in
                                            ("seed", "yade_version", "git_commit", "n_particles", "hopper",
                                             "dt_s", "contact_law", "calibration", "wall_s", "synthetic")}
                                   for r in recs}}
        output.write_json(fits_tmp, fits_doc)
        report.write_report(report_tmp, dem_dir=dem, records=recs, refused=refused,
                            missing=missing, fits=fits, fit_problem=fit_problem,
                            table1_rows=table1_rows, fig5_summary=fig5_summary,
                            figures_written=written, code_sha=code_sha, problems=problems,
                            shear_summary=shear_summary,
                            snapshots_section=snapshots.section(snaps, [figs / p.name for p in snap_staged]),
                            extra_sections=[x for x in [commands_section(recs, fits, dem),
                                                        stale_section(stale, args.accept_stale)] if x]
                            + (transition_report.report_sections(trans) if trans else []))
        moves = list(zip(staged, written)) + [(fits_tmp, fits_path), (report_tmp, report_path)]
        if trans:
            trans_path = results / transition.SUMMARY_NAME
            moves.append((transition.write_summary(trans_path.with_name(f".{trans_path.name}.analysis-tmp"),
                                                   trans), trans_path))
            written.append(trans_path)
        for src, dest in moves:
            os.replace(src, dest)
    finally:
        fits_tmp.unlink(missing_ok=True)
        report_tmp.unlink(missing_ok=True)
        (results / f".{transition.SUMMARY_NAME}.analysis-tmp").unlink(missing_ok=True)
        shutil.rmtree(staging, ignore_errors=True)
    print(f"analysis: wrote {fits_path} (fits of {len(fits)} case(s))")
    print(f"analysis: wrote {report_path}")
    for path in written:
        print(f"analysis: wrote {path}")
    if problems:
        print(f"analysis: lenient run: {len(problems)} problem(s), listed in {report_path}", file=sys.stderr)
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
