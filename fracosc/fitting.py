"""Fit eq. (8) to a silo discharge record: alpha, beta (and T, h_end of a partial record).

The model is the scheme eq. (16)-(18) on the non-dimensional time t* = t/T of Fig. 7
(T = total emptying time), so the fitted beta is the dimensionless beta* of [0, 1];
the coefficient of eq. (8) with t in seconds is beta_T = beta* / T**(2 alpha)
(unit s**(-2 alpha)), given as `FitResult.beta_T`. The model grid (N intervals on
[0, 1]) is independent of the data times; the model is interpolated at t/T by a C1
cubic Hermite (`model._hermite`), so the cost is smooth in T. After t = T the silo is empty and
the model stays at h_end. h_end (linear) and T (through the interpolation only) are
optimised inside every evaluation of (alpha, beta*) (`problem._Problem.local`, `problem._best_T`).

This module is the fit's orchestration: checks of the input, the multi-start and grid refinement
(`multistart`), the intervals (`profile`, `feldman_cousins`), the checks against the data
(`diagnostics`) and the `FitResult` (`result`). The names of those modules that callers use
are re-exported here.
"""
import math
import numbers

import numpy as np

# the names of the fit's modules that callers, tests and benches use, re-exported  # noqa: F401
from .diagnostics import (ARREST_FLAT, ARREST_MAX_FRACTION, MISFIT_FLOOR, MISFIT_RATIO, MISFIT_RUNS_Z, arrest_check,
                          data_noise, describes_data, runs_z)
from .feldman_cousins import FC_PROFILE_AGREE, FC_WITHIN_SE, _alpha_at_bound, fc_interval
from .model import _hermite, _predict, _unit_curve, _unit_model, _unit_solution
from .multistart import (GRID_ERROR_SE, MAX_GRID, START_TOL, _N_START, _best_local_fit, _grid_for, _other_modes,
                         _refine_grid, _starts)
from .problem import ALPHA_MIN, BETA_MAX, GTOL, _best_T, _Problem, _secant_min, _standard_errors
from .profile import (ENDPOINT_STABILITY, LEVEL_1, LEVEL_2, NOT_IDENTIFIED_ALPHA_SE, NOT_IDENTIFIED_REL_SE,
                      PROFILE_PARAMS, PROFILE_TOL, RESTART_Z2, Z_TOL, _profile_intervals, one_sided_note)
from .result import CONVENTIONS, STATUS_MESSAGES, FitResult, FitStatus, _check_convention, _lam_and_se, lam_from_beta
from .scheme import check_alpha, check_beta, check_memory, check_N, check_T

__all__ = ["fit", "FitResult", "FitStatus", "STATUS_MESSAGES", "lam_from_beta", "CONVENTIONS"]

#: standard error of alpha above which the message warns that alpha is poorly determined
POORLY_DETERMINED_ALPHA_SE = 0.1


def _check_data(t, hstar, h_bed=None):
    """Checked float arrays (t, hstar). A loss that falls overall is an error (h passed for
    h*), except for a record that never moved: with h_bed known and the whole loss within
    ARREST_FLAT h_bed (an arch at the opening, settling only), which `arrest_check` judges."""
    t = np.asarray(t, dtype=float)
    hstar = np.asarray(hstar, dtype=float)
    if t.ndim != 1 or hstar.ndim != 1 or t.shape != hstar.shape:
        raise ValueError(f"t and hstar must be 1-D arrays of equal length; got shapes {t.shape} and {hstar.shape}")
    if t.size < 6:
        raise ValueError(f"need at least 6 data points; got n_points={t.size}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(hstar))):
        raise ValueError("t and hstar must be finite (no NaN or inf)")
    if not np.all(np.diff(t) > 0):
        i = int(np.argmin(np.diff(t)))
        raise ValueError(f"t must be strictly increasing; got t[{i}]={t[i]!r} >= t[{i + 1}]={t[i + 1]!r}")
    if t[0] < 0:
        raise ValueError(f"t must be >= 0 (seconds from opening the outlet); got t[0]={t[0]!r}")
    if not np.ptp(hstar) > 0:
        raise ValueError("hstar is constant: nothing to fit")
    never_moved = (h_bed is not None and isinstance(h_bed, numbers.Real) and h_bed > 0
                   and np.ptp(hstar) < ARREST_FLAT * h_bed)
    if hstar[-1] < hstar[0] and not never_moved:
        raise ValueError(f"hstar must be the height LOSS h_bed - h(t) (rising overall); got hstar[0]="
                         f"{hstar[0]:.6g} > hstar[-1]={hstar[-1]:.6g} - pass h[0] - h, not h")
    return t, hstar


def fit(t, hstar, *, alpha0=None, beta0=None, T=None, h_end=None, partial=False,
        convention="sect4", N=None, h_bed=None, profile=True, feldman_cousins=True):
    """Fit h*(t) (height loss h_bed - h(t), eq. 8 and 15) by bounded least squares.

    t : sample times (s), strictly increasing, >= 0. hstar : height loss at t (any unit).
    alpha0, beta0 : starting values (default: a grid, see below).
    T : total emptying time (s); None -> fitted. h_end : final loss h*(T) = h_bed; None -> fitted.
    partial : True when the record stops before the silo is empty (then T >= t[-1]);
        False: the silo empties within the record (T <= t[-1], a flat tail after T is fine).
    convention : "sect4" (beta = lam**(1-alpha), default) or "sect3" (beta = lam**alpha).
    N : None (default): the model is the scheme extrapolated to N -> inf by Richardson from
        grids N, 2N, 4N, base N = 128 (alpha >= 0.6), 256 (>= 0.35), 512 (below), doubled
        (up to MAX_GRID) until the estimated grid error of every parameter is below
        GRID_ERROR_SE x its standard error. An integer N: the plain scheme on N intervals
        (biased low in alpha; no refinement).
    h_bed : loss of an empty silo (default: h_end when fixed); with it an arrested record
        (`arrest_check`) is recognised: arrested=True, success=False.
    profile : profile-likelihood intervals of alpha and beta* (default); False: linearised only.
    feldman_cousins : alpha within FC_WITHIN_SE se of its bound 1 gets the Feldman-Cousins
        interval (default); False: the profile (or linearised) interval, clipped at 1.

    The global minimum over T is sought by a multi-start: every (alpha, beta) of a grid
    at every one of 40 T over the plausible range (h_end by linear projection), then local
    fits from the best start in each quarter of that range; the lowest wins.
    Returns a `FitResult`; success=True only when the estimate is usable: converged, no
    parameter at a bound other than alpha = 1 or beta = 0, alpha identified, not arrested.
    """
    t, hstar, N, auto_N, partial, T_fixed, h_end_fixed, alpha0, beta0 = _check_inputs(
        t, hstar, alpha0, beta0, T, h_end, partial, convention, N, h_bed)
    T_lo, T_hi = _T_range(t, hstar, partial, T_fixed, auto_N, N)
    arrested, arrest_note = arrest_check(t, hstar, h_bed if h_bed is not None else h_end_fixed)
    prob = _Problem(t, hstar, T_fixed, h_end_fixed, T_lo, T_hi)

    starts, chosen = _starts(prob, partial, alpha0, beta0)
    notes, nfev = [], 0
    try:
        best, nfev = _best_local_fit(prob, chosen)
        res, n_grid, grid, grid_error, nfev_grid = _refine_grid(prob, best, auto_N, N, notes)
        nfev += nfev_grid
    except RuntimeError as err:               # the solver refused (should not happen inside the bounds)
        return _failed_result(prob, starts[0], err, nfev, convention, N, partial, arrested)

    modes = []
    if profile and auto_N:
        res, n_grid, grid, grid_error, modes, nfev_m = _other_modes(prob, res, n_grid, grid, grid_error)
        nfev += nfev_m
        if modes:
            notes.append(f"{len(modes)} other local minim{'um' if len(modes) == 1 else 'a'} within the 95 % "
                         f"threshold (alpha = {', '.join(f'{q.x[0]:.4g}' for q, _ in modes)}): the profile "
                         f"intervals are the hull of the parts around each")
    res, notes, se, cov, weak, at_bound, intervals, nfev_i = _intervals(prob, res, n_grid, auto_N, notes, partial,
                                                                        profile, modes)
    nfev += nfev_i
    _open_T(prob, res, weak, intervals, notes, partial)
    not_identified = tuple(nm for i, nm in enumerate(prob.names) if weak[i])
    alpha, beta, T_, h_ = prob.unpack(res.x)

    # Feldman-Cousins is the interval of a Gaussian estimate with the linearised se; with another
    # parameter not identified alpha_hat sits somewhere in a flat valley (a 1e-12 change of the model
    # moved it from 0.9990 to 0.9984 and its FC end by 0.7 of the width), so the profile stays
    if prob.names[0] == "alpha" and not weak[0] and feldman_cousins and not (profile and weak.any()):
        _alpha_at_bound(res, se, intervals, profile, t.size, len(prob.names))
    if profile:                               # the ends not reported, with their reason
        notes += [n for n in (one_sided_note(nm, intervals[nm]) for nm in PROFILE_PARAMS if nm in intervals) if n]
    if not_identified:
        notes.append(f"not identified from these data (near-collinear Jacobian, se or profile interval "
                     f"too wide): {', '.join(not_identified)}")
    if "alpha" not in not_identified and se[0] > POORLY_DETERMINED_ALPHA_SE:
        notes.append(f"alpha poorly determined (standard error {se[0]:.3g} > {POORLY_DETERMINED_ALPHA_SE})")
    lam, lam_se = _lam_and_se(alpha, beta, cov, convention, notes)
    if arrested:
        notes.insert(0, arrest_note)
    describes, misfit_note, misfit = describes_data(t, hstar, res.fun, len(prob.names))
    if not describes:
        notes.insert(0, misfit_note)
    success, status = _status(prob, res, at_bound, not_identified, arrested, describes, partial, notes)
    names, lo, hi = prob.names, prob.lo, prob.hi
    T_se = float(se[names.index("T")]) if "T" in names else None
    h_se = float(se[names.index("h_end")]) if "h_end" in names else None
    message = "; ".join([res.message] + notes)
    bounds = {nm: tuple(float(v) if math.isfinite(v) else None for v in (lo[i], hi[i])) for i, nm in enumerate(names)}
    return FitResult(success=success, status=status, message=message, nfev=int(nfev),
                     alpha=float(alpha), beta=float(beta), alpha_se=float(se[0]), beta_se=float(se[1]),
                     intervals=intervals, lam=lam, lam_se=lam_se, convention=convention, T=float(T_),
                     h_end=float(h_), T_se=T_se, h_end_se=h_se, rmse=float(np.sqrt(np.mean(res.fun ** 2))),
                     n_points=int(t.size), N=int(n_grid), partial=partial, param_names=tuple(names),
                     at_bound=tuple(at_bound), not_identified=not_identified, arrested=arrested, grid=grid,
                     grid_error=grid_error, bounds=bounds, notes=tuple(notes), describes_data=bool(describes),
                     misfit=misfit, _cov=cov, _jac=res.jac)


def _check_inputs(t, hstar, alpha0, beta0, T, h_end, partial, convention, N, h_bed):
    """The checked arguments of `fit`: (t, hstar, N, auto_N, partial, T_fixed, h_end_fixed, alpha0,
    beta0); a bad one raises ValueError in one line naming it."""
    t, hstar = _check_data(t, hstar, h_bed if h_bed is not None else h_end)
    _check_convention(convention)
    auto_N = N is None
    N = None if auto_N else check_N(N, minimum=8)
    partial = bool(partial)
    T_fixed = None if T is None else check_T(T)
    if h_end is not None and not (isinstance(h_end, numbers.Real) and math.isfinite(h_end)):
        raise ValueError(f"h_end must be None (fitted) or a finite number; got h_end={h_end!r}")
    h_end_fixed = None if h_end is None else float(h_end)
    if h_bed is not None and not (isinstance(h_bed, numbers.Real) and math.isfinite(h_bed) and h_bed > 0):
        raise ValueError(f"h_bed must be None or a finite number > 0; got h_bed={h_bed!r}")
    if alpha0 is not None:
        alpha0 = check_alpha(alpha0)
    if beta0 is not None:
        beta0 = check_beta(beta0)
        if beta0 > BETA_MAX:
            raise ValueError(f"beta0 must be in [0, {BETA_MAX:g}]; got beta0={beta0!r}")
    return t, hstar, N, auto_N, partial, T_fixed, h_end_fixed, alpha0, beta0


def _T_range(t, hstar, partial, T_fixed, auto_N, N):
    """(T_lo, T_hi) in s, the search range of T: [t_last, 20 t_last] for a partial record, else
    [t at half the loss, t_last]; ValueError when T cannot be fitted or a fixed T is out of range."""
    t_last = float(t[-1])
    if partial:
        T_lo, T_hi = t_last, 20.0 * t_last
    else:
        T_lo, T_hi = max(float(t[np.argmax(hstar > hstar[0] + 0.5 * np.ptp(hstar))]), 1e-12), t_last
    if T_fixed is None and not T_lo < T_hi:
        raise ValueError(f"T cannot be fitted: on a complete record T must lie in [t at half the loss, t[-1]] = "
                         f"[{T_lo:.6g}, {T_hi:.6g}] s, which is empty (the loss passes half its range only at "
                         f"the last sample); pass partial=True (--partial) or fix T")
    if not auto_N:
        check_memory(N)
    if T_fixed is not None and partial and T_fixed < t_last:
        raise ValueError(f"T must be >= t[-1] = {t_last:.6g} s for a partial record; got T={T_fixed!r}")
    return T_lo, T_hi


def _failed_result(prob, start, err, nfev, convention, N, partial, arrested):
    """The `FitResult` (status FAILED) of a fit whose solver refused: the best start's values."""
    t, hstar, names = prob.t, prob.hstar, prob.names
    alpha, beta, T_, h_ = prob.unpack(prob.pack(*start[1:]))
    rmse = float(np.sqrt(np.mean((_predict(t, alpha, beta, T_, h_, _N_START, prob.cache) - hstar) ** 2)))
    return FitResult(success=False, status=FitStatus.FAILED, message=f"fit failed: {err}", nfev=nfev,
                     alpha=alpha, beta=beta, alpha_se=math.inf, beta_se=math.inf, intervals={}, lam=None,
                     lam_se=None, convention=convention, T=T_, h_end=h_, T_se=None, h_end_se=None, rmse=rmse,
                     n_points=t.size, N=N or _N_START, partial=partial, param_names=tuple(names),
                     arrested=arrested, notes=(f"fit failed: {err}",))


def _intervals(prob, res, n_grid, auto_N, notes, partial, profile, modes):
    """(res, notes, se, cov, weak, at_bound, intervals, evaluations): the linearised intervals and,
    with `profile`, the profile ones; when a profile finds a lower minimum the fit restarts from
    it once (and the intervals are redone there)."""
    names, nfev = prob.names, 0
    notes_before = list(notes)
    for restart in range(2):                   # a second pass only after a restart from the profile
        se, cov, weak, at_bound = _identification(prob, res, notes, partial)
        intervals = _linearised_intervals(prob, res, se, weak, at_bound)
        better = None
        if profile:
            weak_profile, n_prof, better = _profile_intervals(prob, res, se, cov, weak, n_grid, auto_N, intervals,
                                                              partial, [(q.x, q.cost, n_q) for q, n_q in modes])
            nfev += n_prof
            for i, name in enumerate(names):
                if name in weak_profile:
                    weak[i] = weak_profile[name]
        if better is not None and restart == 0:     # the profile found a lower minimum: refit from it
            r2 = prob.local(better, n_grid, auto_N)
            nfev += r2.nfev
            if r2.cost < res.cost:
                res, notes = r2, notes_before + [f"restarted from a lower minimum the profile found "
                                                 f"(cost {r2.cost:.3g} instead of {res.cost:.3g})"]
                continue
        if better is not None:
            notes.append("the profile found a lower cost than the reported minimum (the fit may not sit at "
                         "the global minimum)")
        break
    return res, notes, se, cov, weak, at_bound, intervals, nfev


def _open_T(prob, res, weak, intervals, notes, partial):
    """T at the upper end of a partial record's search range (20 t[-1]): the data bound T from
    below only; T and h_end are then not identified (one-sided), alpha may still be. A T or h_end
    not identified has no interval to offer. In place in `weak`, `intervals`, `notes`."""
    names, T_hi, t_last = prob.names, prob.hi[2] if "T" in prob.names else None, float(prob.t[-1])
    T_open = partial and "T" in names and res.x[names.index("T")] >= T_hi * (1.0 - 1e-9)
    if T_open:
        for nm in ("T", "h_end"):
            if nm in names:
                weak[names.index(nm)] = True
        notes.append(f"T at the upper end of the search range 20 t[-1] = {T_hi:.6g} s: the record bounds T "
                     f"from below only (T >= {t_last:.6g} s), not from above")
        intervals["T"] = dict(intervals.get("T", {}), lo=float(t_last), hi=None, lo2=float(t_last), hi2=None,
                              level=LEVEL_1, level2=LEVEL_2, kind="not identified",
                              method="not identified (one-sided: T >= t[-1], unbounded above by the data)",
                              widened_by=())
    for nm in ("T", "h_end"):                 # a parameter not identified has no interval to offer
        if nm in names and weak[names.index(nm)] and intervals[nm].get("kind") != "not identified":
            intervals[nm] = dict(intervals[nm], kind="not identified",
                                 method=f"not identified ({intervals[nm]['method']})")


def _status(prob, res, at_bound, not_identified, arrested, describes, partial, notes):
    """(success, FitStatus) of the fit, with the note "estimate not usable" (in place) when it
    converged but is not usable. Usable at a bound: alpha = 1 (mass flow), beta = 0, T = t[-1] of a
    complete record (the record ends as the silo empties, like the DEM records) and T = 20 t[-1] of
    a partial one (T not identified); T at t_half of a complete record is not."""
    names, T_hi = prob.names, prob.hi[2] if "T" in prob.names else None
    usable_bound = {"alpha", "beta"}
    if "T" in at_bound and not partial and res.x[names.index("T")] >= T_hi - 1e-9 * T_hi:
        usable_bound.add("T")
    if partial:                              # T >= t[-1] active (the record ends as it empties) or T open
        usable_bound.add("T")
    converged = bool(res.status > 0) and bool(np.all(np.isfinite(res.x)))
    success = (converged and not arrested and describes and not (set(at_bound) - usable_bound)
               and "alpha" not in not_identified)
    if not success and not arrested and converged:
        notes.insert(0, "estimate not usable" + ("" if describes else ": eq. (8) does not describe the data, "
                                                 "alpha is not a reading"))
    if success:
        return success, FitStatus.OK
    if arrested:
        return success, FitStatus.ARRESTED
    if not converged:
        return success, FitStatus.FAILED
    if not describes:
        return success, FitStatus.DOES_NOT_DESCRIBE_DATA
    if "alpha" in not_identified:
        return success, FitStatus.ALPHA_NOT_IDENTIFIED
    return success, FitStatus.NOT_USABLE


def _identification(prob, res, notes, partial=False):
    """(se, cov, weak, at_bound) at the estimate: linearised standard errors, the parameters
    not identified (near-collinear Jacobian, or se beyond `_half_width_limit`) and those at a
    bound (each noted in `notes`)."""
    names, lo, hi = prob.names, prob.lo, prob.hi
    se, cov, weak, _ = _standard_errors(res.jac, res.cost, prob.t.size)
    for i, name in enumerate(names):           # determined by neither the data nor the noise level
        limit = NOT_IDENTIFIED_ALPHA_SE if name == "alpha" else NOT_IDENTIFIED_REL_SE * abs(res.x[i])
        if name != "beta" or res.x[i] > 0:
            weak[i] |= not se[i] <= limit
    at_bound = []
    for i, name in enumerate(names):
        if res.active_mask[i] != 0 or (np.isfinite(lo[i]) and res.x[i] <= lo[i] + 1e-9 * max(1.0, abs(lo[i])))\
                or (np.isfinite(hi[i]) and res.x[i] >= hi[i] - 1e-9 * max(1.0, abs(hi[i]))):
            at_bound.append(name)
            notes.append(f"{name} at its bound {res.x[i]:.6g}")
    return se, cov, weak, at_bound


def _linearised_intervals(prob, res, se, weak, at_bound):
    """{name: interval}: estimate +-1 se and +-2 se clipped at the bounds (kind "linearised"),
    or no interval (kind "not identified")."""
    lo, hi, intervals = prob.lo, prob.hi, {}
    for i, name in enumerate(prob.names):
        if weak[i] or not math.isfinite(se[i]):
            intervals[name] = {"lo": None, "hi": None, "lo2": None, "hi2": None, "level": LEVEL_1,
                               "level2": LEVEL_2, "method": "not identified", "kind": "not identified",
                               "widened_by": ()}
            continue
        lo_i, hi_i = max(res.x[i] - se[i], lo[i]), min(res.x[i] + se[i], hi[i])
        method = "linearised (+-1 se)" + (", clipped at a bound" if name in at_bound or lo_i == lo[i]
                                          or hi_i == hi[i] else "")
        intervals[name] = {"lo": float(lo_i), "hi": float(hi_i), "lo2": float(max(res.x[i] - 2 * se[i], lo[i])),
                           "hi2": float(min(res.x[i] + 2 * se[i], hi[i])), "level": LEVEL_1, "level2": LEVEL_2,
                           "method": method, "kind": "linearised", "widened_by": ()}
    return intervals
