"""The c* sweep of results/dem: which records are missing or unusable, the Fig. 5 numbers (the
hopper and Janssen wall stress of silo_theory against the dry record's) and the fits document
(results/fits.json); what analysis/__main__.py computes before anything is drawn."""
from ..alpha import fitting
from ..core import paper, silo_theory


def record_for(records, cstar):
    """The record with this c* (the first by case name), or None."""
    for record in records:
        if abs(record.cstar - cstar) < 1e-9:
            return record
    return None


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
    dry = record_for(recs, 0.0)
    if dry is not None and dry.wall_stress is None and not dry.wall_stress_problem:
        problems.append((dry.case, f"{dry.path / 'wall_stress.csv'}: missing (Fig. 5 draws the wall "
                                   "stress of the dry c* = 0 case)"))
    return problems


def fig5_summary(dry):
    """{'formulas', 'rows'} of the report's Fig. 5 section: the wall stress of the hopper-slice and
    Janssen theory (Pa) for the dry record's geometry and bed, beside its measured wall stress."""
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
    return {"formulas": silo_theory.__doc__.split("\n\n", 1)[1].strip(), "rows": fig5_rows}


def fits_document(recs, fits, fit_problem, refused, missing, problems):
    """results/fits.json: every record's fits, the code and numeric environment that made them,
    what was left out and each record's provenance."""
    return {"generated_by": "python -m analysis", "fit_code_sha256": fitting.code_key()[:16],
                "numeric_environment": fitting.numeric_environment(),
                "conventions": fitting.__doc__.split("\n\n")[1].strip(),
                "fit_problem": fit_problem, "cases": fits, "refused": refused, "missing": missing,
                "lenient_problems": [f"{case}: {why}" for case, why in problems],
                "provenance": {r.case: {k: r.meta.get(k) for k in
                                        ("seed", "yade_version", "git_commit", "n_particles", "hopper",
                                         "dt_s", "contact_law", "calibration", "wall_s", "synthetic")}
                               for r in recs}}
