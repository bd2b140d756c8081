"""Eq. (8) fits of DEM records through `fracosc`, and the early-warning partial fits.

Conventions (also written into fits.json and the report):

* h*(t) of the Fig. 7 fits: the observable the paper's curves correspond to (analysis/alpha/observable.py,
  PAPER_OBSERVABLE: the mass-equivalent height loss h_bed (1 - m/m0), m the mass in the silo), in m,
  h_bed from meta.json; the early-warning "height" signal is the free-surface loss h_bed - h(t).
* Full-record fits are made on t* = t/T (Fig. 7), T = T_d for a record that emptied to
  the last sphere, T = the first sample with at most 1 % of the spheres left for one that
  left a residue stuck on the walls (Record.T: the free surface of a few stuck spheres is
  meaningless, so samples from T on are not fitted), T = sim_end_s (the simulated time)
  for a blocked one or a censored one (outcome "t_max reached while flowing"); so beta
  is the dimensionless beta* on [0, 1] (beta on [0, T] in seconds is beta*/T**(2 alpha)).
  An emptied record is fitted with h*(1) = h_bed (eq. 15); a blocked one with the
  final loss fitted (it never reaches h_bed). A censored record is a partial record
  (fracosc's partial=True): it is fitted with h*(T_d) = h_bed and the emptying time
  T_d >= sim_end_s fitted (its fit's T, in units of sim_end_s; T_d_fit_s in seconds),
  so its beta* is on t/T_d_fit.
* lambda from beta by the Sect. 4 convention beta = lam**(1 - alpha) (fracosc's
  default) and, beside it, the Sect. 3 one beta = lam**alpha.
* Early warning: the height loss h* and, as the paper's conclusion proposes for
  industry, the discharged mass m0 - m(t) are fitted over only the first 10/25/50/100 %
  of a record (by discharged mass against the initial mass m0, or by time against T), in
  seconds, with T and the final loss fitted (a partial record knows neither;
  fracosc's partial=True, i.e. T >= the last sample, except for a whole emptied record);
  its alpha goes through `fracosc.classify`; the regime counts as sure when
  alpha - 2 se and alpha + 2 se fall in the same regime and alpha is not at its bound 1 (a
  bound-pinned alpha is no evidence of mass flow: it is never sure).
"""
import ast
import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import scipy

from ..core import paper
from ..core.output import clean
from .observable import PAPER_OBSERVABLE, loss

FRACTIONS = (0.1, 0.25, 0.5, 1.0)
BASES = ("mass", "time")
SIGNALS = ("height", "mass")
MIN_POINTS = 6            # fracosc.fit needs at least 6 samples
FIT_FIELDS = ("alpha", "beta", "alpha_se", "beta_se", "lam", "lam_se", "convention",
              "T", "h_end", "rmse", "success", "message", "n_points")


def load_fracosc():
    """(fracosc module, None) or (None, reason) when it or its fit/classify is missing."""
    try:
        import fracosc
    except ImportError as err:
        return None, f"fracosc cannot be imported ({err})"
    missing = [name for name in ("fit", "classify") if not hasattr(fracosc, name)]
    if missing:
        return None, f"fracosc has no {' / '.join(missing)} yet"
    return fracosc, None


def result_dict(result):
    """The contract fields of a fracosc FitResult as a JSON-safe dict."""
    if dataclasses.is_dataclass(result):
        raw = dataclasses.asdict(result)
    else:
        raw = {name: getattr(result, name, None) for name in FIT_FIELDS}
    return {k: clean(v) for k, v in raw.items() if k in FIT_FIELDS or not k.startswith("_")}


def fit_or_error(fracosc, t, y, **kwargs):
    """result_dict of fracosc.fit(t, y, **kwargs); a refused fit (fracosc's bad-input errors) is
    reported as {'success': False, 'message': 'fit refused: ...'}, so it never stops the study."""
    try:
        return result_dict(fracosc.fit(t, y, **kwargs))
    except (ValueError, RuntimeError) as err:
        return {"success": False, "message": f"fit refused: {err}", "n_points": int(len(t))}


def lam_identified(fit):
    """(True, "") when the fit's lambda is identified: a value, a finite standard error
    below the value itself, and beta (of which lambda is a power) not at a bound of the
    fit; else (False, the reason). alpha at its bound 1 (mass flow) leaves the Sect. 3
    lambda = beta defined; the Sect. 4 one is then undefined (no value)."""
    lam, se = fit.get("lam"), fit.get("lam_se")
    if not fit.get("success") or lam is None:
        return False, "undefined"
    if "beta at its bound" in (fit.get("message") or ""):     # lambda is a function of beta
        return False, "beta at a bound"
    if se is None or not math.isfinite(se):
        return False, "se infinite"
    if se >= abs(lam):
        return False, "se >= lambda"
    return True, ""


def discharge_window(record):
    """Samples of the discharge, t <= T: (t in s, h* in m), h* the observable the paper's Fig. 7
    curves correspond to (observable.PAPER_OBSERVABLE: the mass-equivalent loss h_bed (1 - m/m0))."""
    keep = record.window
    return record.t[keep], loss(record, PAPER_OBSERVABLE)[keep]


def fit_record(fracosc, record, convention="sect4"):
    """The Fig. 7 fit of one record on t* = t/T (module doc); a JSON-safe dict."""
    t, hstar = discharge_window(record)
    if record.censored:      # still flowing at t_max: T_d > sim_end unknown, the silo empties later
        return fit_or_error(fracosc, t / record.T, hstar, T=None, h_end=record.h_bed,
                             partial=True, convention=convention)
    h_end = None if record.blocked else record.h_bed
    return fit_or_error(fracosc, t / record.T, hstar, T=1.0, h_end=h_end, convention=convention)


def outcome_text(record):
    """How T of t* was chosen, for fits.json."""
    if record.blocked:
        return "sim_end_s"
    if record.censored:
        return "sim_end_s (censored: T_d > sim_end_s, fitted as a partial record)"
    return "first sample with <= 1 % of the spheres left (residue)" if record.residue else "T_d"


def regime_name(regime):
    """Plain string of a fracosc regime (an Enum member or a string)."""
    return str(getattr(regime, "value", regime))


def classify(fracosc, alpha):
    """fracosc's regime for alpha as a plain string, or None when there is no alpha."""
    return None if alpha is None else regime_name(fracosc.classify(alpha))


#: an alpha this close to 1 sits at the fit's bound alpha <= 1
ALPHA_BOUND_TOL = 1e-6


def regime_sure(fracosc, fit, k=2.0):
    """True when alpha - k se and alpha + k se (clipped to (0, 1]) fall in one regime, and alpha is
    not at its bound 1: there the data are straighter or more convex than eq. (8) can follow, the
    bound, not the data, sets alpha, and its interval is one-sided, so no regime is sure."""
    alpha, se = fit.get("alpha"), fit.get("alpha_se")
    if alpha is None or se is None:
        return False
    if alpha >= 1.0 - ALPHA_BOUND_TOL or "alpha" in (fit.get("at_bound") or ()):
        return False
    lo, hi = min(max(alpha - k * se, 1e-6), 1.0), min(max(alpha + k * se, 1e-6), 1.0)
    return classify(fracosc, lo) == classify(fracosc, hi)


#: how far an early-warning fit may move in a refit under another numeric environment (numpy,
#: scipy, BLAS): alpha by 0.02, its se by 60 % (measured: a 10 % mass fit's alpha se 0.041 -> 0.064;
#: the Fig. 7 fits agree to 1e-6). A verdict that changes within it is reported as fragile.
#: At the bound alpha = 1 the se is not held to it: there it moved 6x on another CPU (0.094 ->
#: 0.015) with alpha and the verdict unchanged.
EW_TOLERANCE = {"alpha": 0.02, "alpha_se_rel": 0.6}


def regime_fragile(fracosc, fit, tol=EW_TOLERANCE):
    """True when the (regime, sure) verdict of `fit` changes for some alpha within tol["alpha"]
    and se within the relative tol["alpha_se_rel"] (a refit elsewhere could give the other one)."""
    alpha, se = fit.get("alpha"), fit.get("alpha_se")
    if alpha is None or se is None:
        return False
    if alpha >= 1.0 - ALPHA_BOUND_TOL or "alpha" in (fit.get("at_bound") or ()):
        return False              # a refit pins it at the bound again: 'mass flow', not sure, either way
    verdicts = set()
    for a in (alpha - tol["alpha"], alpha, alpha + tol["alpha"]):
        a = min(max(a, 1e-6), 1.0)
        for s in (se * (1 - tol["alpha_se_rel"]), se, se * (1 + tol["alpha_se_rel"])):
            verdicts.add((classify(fracosc, a), regime_sure(fracosc, {"alpha": a, "alpha_se": s})))
    return len(verdicts) > 1


def partial_rows(record, basis, fraction):
    """Boolean mask of the first `fraction` of the record by `basis` ("mass"/"time"),
    None when the record never gets that far (e.g. a blocked silo by mass)."""
    if fraction >= 1.0:
        return record.window.copy()          # the whole record, whatever the basis
    if basis == "mass":
        m0 = record.mass[0]
        discharged = m0 - record.mass
        if m0 <= 0 or discharged.max() < fraction * m0 * (1 - 1e-9):
            return None
        reach = int(np.flatnonzero(discharged >= fraction * m0 * (1 - 1e-9))[0])
        mask = np.zeros(len(record.t), dtype=bool)
        mask[:reach + 1] = True
        return mask & record.window
    if basis == "time":
        return (record.t <= fraction * record.T * (1 + 1e-9)) & record.window
    raise ValueError(f"basis={basis!r}: allowed {BASES}")


def signal(record, name):
    """The loss curve an operator would fit: "height" h* = h_bed - h (m) or "mass" the
    discharged mass m0 - m (kg) (Sect. 5: 'observe ... increasing mass ... which flows')."""
    if name == "height":
        return record.h_bed - record.h
    if name == "mass":
        return record.mass[0] - record.mass
    raise ValueError(f"signal={name!r}: allowed {SIGNALS}")


def early_warning(fracosc, record, fractions=FRACTIONS, bases=BASES, signals=SIGNALS):
    """Partial-record fits of one record: a list of JSON-safe dicts (module doc)."""
    rows = []
    for name in signals:
        values = signal(record, name)
        for basis in bases:
            for fraction in fractions:
                row = {"signal": name, "basis": basis, "fraction": fraction}
                mask = partial_rows(record, basis, fraction)
                if mask is None:
                    row.update(success=False, n_points=0, regime=None,
                               message=f"the record never reaches {fraction:.0%} of the mass discharged")
                elif mask.sum() < MIN_POINTS:
                    row.update(success=False, n_points=int(mask.sum()), regime=None,
                               message=f"only {int(mask.sum())} samples (< {MIN_POINTS})")
                else:
                    t = record.t[mask]
                    row["t_window_s"] = float(t[-1])
                    # partial: the silo is not yet empty within the fitted window
                    partial = fraction < 1.0 or not record.emptied
                    # profile=False: a screening fit with linearised se (the Fig. 7 fits keep the
                    # profile-likelihood intervals); 156 profiled fits took most of the analysis
                    row.update(fit_or_error(fracosc, t, values[mask], T=None, h_end=None, partial=partial,
                                             profile=False))
                    ok = row.get("success") and row.get("alpha") is not None
                    row["regime"] = classify(fracosc, row["alpha"]) if ok else None
                    row["regime_sure"] = regime_sure(fracosc, row) if ok else False
                    row["regime_fragile"] = regime_fragile(fracosc, row) if ok else False
                rows.append(row)
    return rows


REPO = Path(__file__).resolve().parents[2]
#: fracosc's modules that are not part of a fit: its command line and the CLI's input guards
FRACOSC_NOT_FIT = ("__main__.py", "cli_guards.py")
#: the modules whose code computes a fit (repository paths): every fracosc module but its command line,
#: and the analysis modules the fits read; not benches, prose or figures
FIT_SOURCES = tuple(f"fracosc/{p.name}" for p in sorted((REPO / "fracosc").glob("*.py"))
                    if p.name not in FRACOSC_NOT_FIT) + (
    "analysis/alpha/fitting.py", "analysis/alpha/observable.py", "analysis/core/records.py",
    "analysis/core/paper.py", "analysis/core/output.py")
#: the options of the fits this module makes (beside the code, part of every cache key)
FIT_OPTIONS = {"conventions": ("sect4", "sect3"), "fractions": FRACTIONS, "bases": BASES, "signals": SIGNALS,
               "min_points": MIN_POINTS, "early_warning_profile": False}


def code_text(path, only=None):
    """The code of a Python module without its comments, docstrings or layout: ast.dump of its
    tree with every docstring removed. `only`: top-level function / class names to keep (with
    every other top-level statement: imports, constants), for a module that also renders.
    Memoised on the file's bytes: a file read again unchanged is not parsed again."""
    source = Path(path).read_bytes()
    key = (hashlib.sha256(source).digest(), None if only is None else tuple(only))
    if key not in _CODE_TEXT:
        _CODE_TEXT[key] = _code_text(source, only)
    return _CODE_TEXT[key]


_CODE_TEXT = {}     # (sha256 of the file's bytes, only) -> code_text


def _code_text(source, only):
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    if only is not None:
        tree.body = [n for n in tree.body if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
                     or n.name in only]
    return ast.dump(tree, annotate_fields=False)


def numeric_environment():
    """Versions of what the fits' floating point depends on: numpy, scipy and numpy's BLAS."""
    blas = "unknown"
    try:                                             # numpy >= 1.26
        info = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = f"{info.get('name')} {info.get('version')}"
    except (TypeError, KeyError, AttributeError):
        try:                                         # numpy 1.24 / 1.25
            config = np.__config__
            info = config.get_info("blas_opt_info") or config.get_info("blas_ilp64_opt_info")
            blas = " ".join(info.get("libraries", [])) or "unknown"
        except AttributeError:
            pass
    return {"numpy": np.__version__, "scipy": scipy.__version__, "blas": blas}


def code_key(sources=FIT_SOURCES, repo=REPO):
    """sha256 of the code (code_text) of `sources`: repository paths, or (path, only) pairs."""
    digest = hashlib.sha256()
    for source in sources:
        path, only = (source, None) if isinstance(source, str) else source
        digest.update(path.encode())
        digest.update(code_text(repo / path, only).encode())
    return digest.hexdigest()


def input_key(record, fracosc=None, sources=FIT_SOURCES, options=None):
    """sha256 of everything a case's fits depend on: the bytes of record.csv and meta.json, the
    fit options, the code of the modules that compute fits (code_text: a comment, docstring or
    layout edit leaves it) and the numeric environment. Equal keys mean the cached fits are the
    fits of these inputs."""
    digest = hashlib.sha256()
    for path in (record.path / "record.csv", record.path / "meta.json"):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    digest.update(json.dumps({"options": FIT_OPTIONS if options is None else options,
                              "code": code_key(sources), "environment": numeric_environment()},
                             sort_keys=True, default=list).encode())
    return digest.hexdigest()


def cli_command(record, dem_dir):
    """The `python -m fracosc fit` command line that reproduces the Fig. 7 fit (sect4) of `record`:
    the same T (s), the same h_bed and, for an emptied record, the same fixed final loss."""
    path = Path(dem_dir) / record.case / "record.csv"
    cmd = f".venv/bin/python -m fracosc fit {path} --observable {PAPER_OBSERVABLE} --h-bed {record.h_bed!r}"
    if record.censored:
        return cmd + " --partial"
    cmd += f" --T {record.T!r}"
    return cmd if record.blocked else cmd + f" --h-end {record.h_bed!r}"


def paper_beta(convention, alpha=paper.ALPHA_DRY, lam=paper.LAM_DRY):
    """beta* of the paper's c* = 0 parameters (alpha = 0.99, lambda = 5) under a convention."""
    exponents = {"sect4": 1 - alpha, "sect3": alpha}
    if convention not in exponents:
        raise ValueError(f"convention={convention!r}: allowed {sorted(exponents)}")
    return lam ** exponents[convention]


def paper_curve_check(fracosc, record, N=400):
    """The paper's c* = 0 curve (alpha 0.99, lambda 5, on t*) against an emptied record:
    {convention: {"beta": beta*, "rmse": m}}."""
    t, hstar = discharge_window(record)
    out = {}
    for convention in ("sect4", "sect3"):
        beta = paper_beta(convention)
        tm, hm = fracosc.solve(paper.ALPHA_DRY, beta, N=N, T=1.0, h_end=record.h_bed)
        rmse = float(np.sqrt(np.mean((np.interp(t / record.T, tm, hm) - hstar) ** 2)))
        out[convention] = {"beta": beta, "rmse": rmse}
    return out


def fit_all(records, cache=None, progress=None):
    """Every fit of every record: {case: {...}} and a message when fits were impossible.

    `cache`: a previous fits.json "cases" dict; an entry whose `input_sha256` equals this
    record's `input_key` is reused as it is. `progress`: a callable taking a message.
    """
    fracosc, reason = load_fracosc()
    cases = {}
    cache = cache or {}
    for record in records:
        key = input_key(record, fracosc) if fracosc is not None else None
        cached = cache.get(record.case)
        if key is not None and isinstance(cached, dict) and cached.get("input_sha256") == key:
            cases[record.case] = cached
            if progress:
                progress(f"fits of {record.case}: inputs unchanged, reused from fits.json")
            continue
        if progress and fracosc is not None:
            progress(f"fitting {record.case} (c* = {record.cstar:g}, {len(record.t)} samples)")
        entry = {"cstar": record.cstar, "blocked": record.blocked, "outcome": record.outcome,
                 "censored": record.censored, "T_s": record.T, "T_d_s": record.T_d,
                 "T_is": outcome_text(record),
                 "h_bed_m": record.h_bed, "n_samples": int(len(record.t))}
        if fracosc is not None:
            entry["fit"] = fit_record(fracosc, record, "sect4")
            entry["fit_sect3"] = fit_record(fracosc, record, "sect3")
            ok = entry["fit"].get("success") and entry["fit"].get("alpha") is not None
            entry["regime"] = classify(fracosc, entry["fit"]["alpha"]) if ok else None
            entry["regime_sure"] = regime_sure(fracosc, entry["fit"]) if ok else False
            alpha, beta = entry["fit"].get("alpha"), entry["fit"].get("beta")
            T_fit = entry["fit"].get("T") or 1.0          # 1 unless censored (T_d fitted, in units of T)
            entry["beta_per_s"] = (beta / (T_fit * record.T) ** (2 * alpha)
                                   if alpha is not None and beta is not None else None)
            if record.censored:
                entry["T_d_fit_s"] = (T_fit * record.T if ok else None)
            entry["early_warning"] = early_warning(fracosc, record)
            if record.emptied and record.cstar == 0:
                entry["paper_curve"] = paper_curve_check(fracosc, record)
            entry["input_sha256"] = key
        cases[record.case] = entry
    return cases, reason
