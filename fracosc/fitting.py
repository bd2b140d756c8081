"""Fit eq. (8) to a silo discharge record: alpha, beta (and T, h_end of a partial record).

The model is the scheme eq. (16)-(18) on the non-dimensional time t* = t/T of Fig. 7
(T = total emptying time), so the fitted beta is the dimensionless beta* of [0, 1];
the coefficient of eq. (8) with t in seconds is beta_T = beta* / T**(2 alpha)
(unit s**(-2 alpha)), given as `FitResult.beta_T`. The model grid (N intervals on
[0, 1]) is independent of the data times; the model is interpolated at t/T by a C1
cubic Hermite (`_hermite`), so the cost is smooth in T. After t = T the silo is empty and
the model stays at h_end. h_end (linear) and T (through the interpolation only) are
optimised inside every evaluation of (alpha, beta*) (`_Problem.local`, `_best_T`).

lambda comes from (alpha, beta*) under a named convention:
  "sect4" (default, text of Fig. 7): beta = lam**(1 - alpha)  ->  lam = beta**(1/(1-alpha));
  "sect3" (Sect. 3):                 beta = lam**alpha        ->  lam = beta**(1/alpha).
Under "sect4" lam is undefined at alpha = 1 and ill-determined near it (its standard
error says how much); it is then None, with the reason in `message`.

One module of about 1200 lines: the fit, its starts, grid refinement, its interval methods
(profile likelihood with bracketed roots, Feldman-Cousins at alpha = 1, widening along other
profiles) and the misfit check share the problem and its model cache; split, they would pass
that state between modules.
"""
from dataclasses import dataclass, field
import enum
import math
import numbers
import warnings

import numpy as np
import scipy.optimize
import scipy.special
import scipy.stats

from .scheme import (AUTO_DENSE_MAX_N, SolveWarning, _operator, _solve_fast, check_alpha, check_beta, check_memory,
                     check_N, check_T, residual_target, solve)

__all__ = ["fit", "FitResult", "FitStatus", "STATUS_MESSAGES", "lam_from_beta", "CONVENTIONS"]

CONVENTIONS = ("sect4", "sect3")
#: upper bound of the fitted beta* (dimensionless); far beyond the paper's values
BETA_MAX = 1e4
#: lower bound of the fitted alpha (the scheme allows any alpha > 0)
ALPHA_MIN = 1e-3
_ALPHA_GRID = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
_BETA_GRID = (0.0, 0.3, 1.0, 2.0, 3.0, 5.0, 10.0, 30.0)
_N_START = 128               # model grid of the starting-value search and the multi-start
#: ftol = xtol of the multi-start's local fits on the coarse grid (their minima are only starts
#: of the refined fit)
START_TOL = 1e-5
#: the model grid is refined until its estimated error is below this x each standard error
GRID_ERROR_SE = 0.2
#: largest base grid N of the Richardson model (the finest grid solved is 4 x this)
MAX_GRID = 8192
#: standard error of alpha above which the message warns that alpha is poorly determined
POORLY_DETERMINED_ALPHA_SE = 0.1
#: singular value of the column-scaled Jacobian below this x the largest: not identified
COLLINEAR_RTOL = 1e-6
#: a parameter whose se exceeds this fraction of its value (alpha: this absolute se) is not identified
NOT_IDENTIFIED_REL_SE = 0.5
NOT_IDENTIFIED_ALPHA_SE = 0.2
#: levels of the reported intervals: about +-1 se ("lo", "hi") and about +-2 se ("lo2", "hi2")
LEVEL_1, LEVEL_2 = 0.6827, 0.9545
#: parameters that get profile-likelihood intervals (when fitted)
PROFILE_PARAMS = ("alpha", "beta")
#: largest number of profile fits on each side of one parameter
PROFILE_MAX_STEPS = 8
#: the fit restarts from a point its profiles found when that lowers 2 cost / s**2 by more than
#: this (1 = one standard error of a parameter; less is a flat valley, not a better minimum)
RESTART_Z2 = 1.0


class FitStatus(enum.IntEnum):
    """`FitResult.status`, an integer as scipy's: 0 the estimate is usable (success), > 0 the fit
    converged but the estimate is not usable (the reason), < 0 the optimiser or the solver gave up.
    `STATUS_MESSAGES` gives each one in words."""
    OK = 0
    NOT_USABLE = 1                 # a parameter at a bound that makes the estimate unusable
    ALPHA_NOT_IDENTIFIED = 2
    DOES_NOT_DESCRIBE_DATA = 3     # eq. (8) does not describe the data (`describes_data`)
    ARRESTED = 4                   # the record stops short of h_bed (`arrest_check`)
    FAILED = -1


#: the meaning of each `FitStatus` in words
STATUS_MESSAGES = {FitStatus.OK: "ok", FitStatus.NOT_USABLE: "not usable",
                   FitStatus.ALPHA_NOT_IDENTIFIED: "alpha not identified",
                   FitStatus.DOES_NOT_DESCRIBE_DATA: "does not describe the data",
                   FitStatus.ARRESTED: "arrested", FitStatus.FAILED: "failed"}


@dataclass(frozen=True)
class FitResult:
    """The fit of eq. (8), shaped like scipy.optimize.OptimizeResult: `x` (the fitted vector, in
    the order of `param_names`), `success`, an integer `status` (`FitStatus`, in words
    `STATUS_MESSAGES[status]`) with its `message`, `nfev`; then the parameters by name with their
    standard errors (None: fixed or undefined) and their `intervals`.

    alpha: order; beta: dimensionless beta* on t* = t/T (see `beta_T` for seconds);
    lam: lambda from (alpha, beta*) under `convention`; T: total emptying time (s);
    h_end: final height loss h*(T) (unit of the data, m for heights);
    rmse: root-mean-square residual (unit of the data). The regime: `classify(result)`.
    """
    #: True when the estimate is usable (status 0)
    success: bool
    #: `FitStatus`: 0 usable, > 0 converged but not usable, < 0 failed
    status: int
    #: scipy's termination text and the fit's `notes`, joined by "; "
    message: str
    #: model evaluations of the whole fit (starts, local fits, profiles)
    nfev: int
    alpha: float
    beta: float
    alpha_se: float
    beta_se: float
    #: {name: {"lo", "hi", "lo2", "hi2", "level", "level2", "method", "kind", "widened_by"}}:
    #: about 68 % ("lo", "hi") and 95 % intervals; kind: "linearised", "profile",
    #: "feldman-cousins" or "not identified"; widened_by: the parameters along whose profile
    #: path (or not-identified valley) it was widened; method: the same in words
    intervals: dict
    lam: "float | None"
    lam_se: "float | None"
    convention: str
    T: float
    h_end: float
    T_se: "float | None"
    h_end_se: "float | None"
    rmse: float
    n_points: int
    N: int
    partial: bool
    #: names of the fitted parameters, in the order of `x`, `cov` and the columns of `jac`
    param_names: tuple = ()
    #: fitted parameters that sit at a bound of the fit (e.g. ("T",)); see `bounds`
    at_bound: tuple = ()
    #: parameters the data do not determine (near-collinear Jacobian): their se are inf
    not_identified: tuple = ()
    #: the record's loss stops well short of h_bed and stays (see `arrest_check`)
    arrested: bool = False
    #: model grid: "richardson N,2N,4N" (N -> inf, default) or "plain" (N given by the caller)
    grid: str = "plain"
    #: {name: estimated error of the estimate from the model grid} (same unit as the parameter)
    grid_error: dict = field(default_factory=dict)
    #: {name: (lower, upper)} bounds of the fitted parameters (None: unbounded)
    bounds: dict = field(default_factory=dict)
    #: the fit's notes (warnings, bounds, restarts), one string each (also in `message`)
    notes: tuple = ()
    #: False when the residuals are much larger and more structured than the noise they imply
    #: (`describes_data`): then success is False, status DOES_NOT_DESCRIBE_DATA and alpha is
    #: not a reading of the record
    describes_data: bool = True
    #: the misfit statistics behind `describes_data`: runs_z (Wald-Wolfowitz z of the residual
    #: signs), noise (the data's own noise, from neighbouring samples), rmse_over_noise
    misfit: dict = field(default_factory=dict)
    _cov: object = field(default=None, repr=False, compare=False)
    _jac: object = field(default=None, repr=False, compare=False)

    @property
    def x(self):
        """The fitted vector (ndarray, in the order of `param_names`), as scipy's `x`."""
        values = {"alpha": self.alpha, "beta": self.beta, "T": self.T, "h_end": self.h_end}
        return np.array([values[name] for name in self.param_names], dtype=float)

    @property
    def cov(self):
        """Linearised covariance of `param_names` (s**2 (J^T J)^-1), inf where not identified."""
        return self._cov

    @property
    def jac(self):
        """Jacobian d(model)/d(parameters) at the estimate, rows = data points."""
        return self._jac

    @property
    def beta_T(self):
        """Coefficient of eq. (8) on [0, T] in seconds: beta* / T**(2 alpha) (s**(-2 alpha))."""
        return self.beta / self.T ** (2.0 * self.alpha)

    def model(self, t):
        """Fitted height loss h*(t) at times t (s)."""
        return _predict(np.asarray(t, dtype=float), self.alpha, self.beta, self.T, self.h_end, self.N, {},
                        self.grid.startswith("richardson"))


def lam_from_beta(alpha, beta, convention="sect4"):
    """lambda from beta: "sect4" beta = lam**(1-alpha), "sect3" beta = lam**alpha.

    None when undefined (alpha = 1 under "sect4", beta = 0) or not representable as a float.
    """
    _check_convention(convention)
    expo = 1.0 - alpha if convention == "sect4" else alpha
    if expo <= 0.0 or beta <= 0.0:
        return None
    log_lam = math.log(beta) / expo
    return math.exp(log_lam) if abs(log_lam) < 700.0 else None   # else not representable


def _check_convention(convention):
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {CONVENTIONS}; got convention={convention!r}")


def _unit_solution(alpha, beta, N, cache):
    """Unit solution h*_0..h*_N (T = 1, h_end = 1) on the grid of N intervals (cached).

    As `solve(alpha, beta, N)`, with what the fit's many nearby solves share: the operator
    of one alpha (`scheme._operator`, with its last preconditioner) and, as the start of
    the conjugate gradients, the last solution on the same grid (same tolerance)."""
    key = (alpha, beta, N)
    if key not in cache:
        if N <= AUTO_DENSE_MAX_N:
            r = solve(alpha, beta, N=N, T=1.0, h_end=1.0)
            if not r.success:
                raise RuntimeError(r.message)
            cache[key] = r.h
            return cache[key]
        ops = cache.setdefault(("operators", N), {})   # the last few alphas (FD steps alternate)
        if alpha not in ops:
            if len(ops) >= 3:
                del ops[next(iter(ops))]
            ops[alpha] = _operator(alpha, N)
        op = ops[alpha]
        wkey = ("warm", N)
        x, info, x_w = _solve_fast(alpha, beta, N, 1.0 / N, 1.0, np.zeros(N - 1), op, cache.get(wkey))
        if not info.success:
            raise RuntimeError(info.message)
        if info.residual > residual_target(N):
            warnings.warn(f"fracosc.solve(alpha={alpha}, beta={beta}, N={N}): {info.message}", SolveWarning,
                          stacklevel=2)
        cache[wkey] = x_w
        h = np.empty(N + 1)
        h[0], h[1:N], h[N] = 0.0, x, 1.0
        cache[key] = h
    return cache[key]


def _unit_model(alpha, beta, N, cache, extrapolate):
    """(grid of t*, model h*(t*)/h_end) of the scheme eq. (16)-(18).

    extrapolate=True: the limit N -> inf estimated by Richardson from the grids N, 2N, 4N
    (on the nodes of N) with the observed ratio r = |u_4N - u_2N| / |u_2N - u_N| of the
    grid errors, u = u_4N + (u_4N - u_2N) r / (1 - r), r in [0.05, 0.9]. The L1 scheme
    converges like N^-p with p between about 0.4 (alpha 0.2) and 1 (alpha >= 0.5).
    """
    key = ("model", alpha, beta, N, extrapolate)
    if key not in cache:
        if not extrapolate:
            cache[key] = _unit_solution(alpha, beta, N, cache)
        else:
            u1 = _unit_solution(alpha, beta, N, cache)
            u2 = _unit_solution(alpha, beta, 2 * N, cache)[::2]
            u4 = _unit_solution(alpha, beta, 4 * N, cache)[::4]
            d1, d2 = u2 - u1, u4 - u2
            n1 = math.sqrt(float(np.einsum("i,i->", d1, d1)))
            n2 = math.sqrt(float(np.einsum("i,i->", d2, d2)))
            r = min(max(n2 / n1, 0.05), 0.9) if n1 > 0 else 0.05
            cache[key] = u4 + d2 * (r / (1.0 - r))
    gkey = ("grid", N)
    if gkey not in cache:
        cache[gkey] = np.linspace(0.0, 1.0, N + 1)
    return cache[gkey], cache[key]


def _hermite(s, c, derivative=False):
    """The C1 cubic Hermite interpolant of a unit model on the uniform grid of [0, 1] at s in
    [0, 1] (c: its coefficients, `_unit_curve`); with derivative=True also du/ds. C1 (unlike
    linear interpolation), so the cost is smooth in T: no ripple from samples crossing grid nodes."""
    c0, c1, c2, c3 = c
    n = c0.size
    x = np.clip(s, 0.0, 1.0) * n
    k = np.minimum(x.astype(np.intp), n - 1)
    tau = x - k
    a0, a1, a2, a3 = c0[k], c1[k], c2[k], c3[k]
    val = ((a3 * tau + a2) * tau + a1) * tau + a0
    if not derivative:
        return val
    return val, n * ((3.0 * a3 * tau + 2.0 * a2) * tau + a1)


def _unit_curve(alpha, beta, N, cache, extrapolate):
    """Per-interval cubic coefficients (c0, c1, c2, c3) of the C1 Hermite interpolant of the unit
    model (nodal slopes by second-order differences), u = c0 + c1 tau + c2 tau**2 + c3 tau**3 on
    interval k (tau in [0, 1]); cached with the model."""
    key = ("curve", alpha, beta, N, extrapolate)
    if key not in cache:
        _, u = _unit_model(alpha, beta, N, cache, extrapolate)
        n = u.size - 1
        d = np.gradient(u, 1.0 / n) / n                 # slopes per interval length
        u0, u1, d0, d1 = u[:-1], u[1:], d[:-1], d[1:]
        cache[key] = (u0.copy(), d0.copy(), 3.0 * (u1 - u0) - 2.0 * d0 - d1, 2.0 * (u0 - u1) + d0 + d1)
    return cache[key]


def _predict(t, alpha, beta, T, h_end, N, cache, extrapolate=False):
    """h_end u(t/T): the unit model (`_unit_model`) by C1 cubic Hermite interpolation, h_end after T."""
    return h_end * _hermite(np.clip(t / T, 0.0, 1.0), _unit_curve(alpha, beta, N, cache, extrapolate))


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


def _standard_errors(jac, cost, m):
    """Linearised standard errors sqrt(diag(s**2 (J^T J)^-1)) and covariance.

    A direction in which the column-scaled Jacobian has a singular value below
    `COLLINEAR_RTOL` x the largest is not determined by the data: every parameter with
    a component > 0.2 along it is returned in `weak` and gets se = inf.
    """
    p = jac.shape[1]
    s2 = 2.0 * cost / max(m - p, 1)
    scale = np.linalg.norm(jac, axis=0)
    scale[scale == 0] = 1.0
    _, sv, vt = np.linalg.svd(jac / scale, full_matrices=False)
    keep = sv > COLLINEAR_RTOL * sv[0] if sv.size and sv[0] > 0 else np.zeros(p, bool)
    cov = ((vt[keep].T / sv[keep] ** 2) @ vt[keep] * s2) / np.outer(scale, scale)
    weak = np.zeros(p, bool)
    for k in np.flatnonzero(~keep):
        weak |= np.abs(vt[k]) > 0.2
    cov[weak, :] = math.inf
    cov[:, weak] = math.inf
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return se, cov, weak, float(sv[-1] / sv[0]) if sv.size and sv[0] > 0 else 0.0


#: the record counts as arrested when its final loss is below this fraction of h_bed ...
ARREST_MAX_FRACTION = 0.9
#: ... and the loss over the last quarter of the record time changes by less than this x h_bed
ARREST_FLAT = 0.02


def arrest_check(t, hstar, h_bed):
    """(arrested, note): the loss stops well short of h_bed and stays.

    Arrested when the final loss (median of the last 10 % of the samples) is below
    ARREST_MAX_FRACTION h_bed and the loss in the last quarter of the record time moves by
    less than ARREST_FLAT h_bed (max - min). A loss still rising is a partial record, not
    an arrest. h_bed: the loss of an empty silo (initial height above the outlet).
    """
    t, hstar = np.asarray(t, float), np.asarray(hstar, float)
    if h_bed is None or not h_bed > 0 or t.size < 6:
        return False, ""
    final = float(np.median(hstar[-max(3, t.size // 10):]))
    tail = hstar[t >= t[0] + 0.75 * (t[-1] - t[0])]
    moves = float(np.ptp(tail)) if tail.size else math.inf
    if final < ARREST_MAX_FRACTION * h_bed and moves < ARREST_FLAT * h_bed:
        peak = float(np.max(hstar))
        note = (f"arrested: the loss stops at {final:.4g} ({100 * final / h_bed:.1f} % of h_bed = {h_bed:.4g}) "
                f"and stays from t = {tail.size and float(t[t >= t[0] + 0.75 * (t[-1] - t[0])][0]):.3g} on; "
                f"eq. (8) (which ends at h_bed) does not describe it")
        if peak > final + 0.1 * h_bed:
            note += (f"; the loss fell back from {peak:.4g}: the height may follow material left on the "
                     f"walls (try the mass column)")
        return True, note
    return False, ""



#: the fit does not describe its data when both: the residual signs have too few runs (Wald-
#: Wolfowitz z below -MISFIT_RUNS_Z; one-sided false-alarm rate 5e-4 for independent residuals) ...
MISFIT_RUNS_Z = 3.29
#: ... and the rmse exceeds this x the noise of the data themselves (from neighbouring samples),
#: or this x MISFIT_FLOOR x the range of the loss when the data are nearly noise-free
MISFIT_RATIO = 1.5
MISFIT_FLOOR = 1e-3


def runs_z(resid):
    """Wald-Wolfowitz runs test on the signs of the residuals: z = (runs - mean) / sd under
    independent signs (zeros dropped); strongly negative: residuals in long same-sign runs."""
    sgn = np.sign(np.asarray(resid, float))
    sgn = sgn[sgn != 0]
    n1, n2 = int(np.sum(sgn > 0)), int(np.sum(sgn < 0))
    n = n1 + n2
    if n1 == 0 or n2 == 0 or n < 3:
        return -math.inf if n >= 3 else 0.0
    runs = 1 + int(np.count_nonzero(sgn[1:] != sgn[:-1]))
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    return (runs - mu) / math.sqrt(var) if var > 0 else 0.0


def data_noise(t, y):
    """Noise sd of the data themselves (unit of y): each sample against the straight line through
    its neighbours, e_i = y_i - (w y_{i-1} + (1 - w) y_{i+1}), sd = 1.4826 median |e_i| /
    sqrt(1 + w**2 + (1 - w)**2) (robust to the few samples at a kink)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    w = (t[2:] - t[1:-1]) / (t[2:] - t[:-2])
    e = (y[1:-1] - (w * y[:-2] + (1.0 - w) * y[2:])) / np.sqrt(1.0 + w * w + (1.0 - w) ** 2)
    return 1.4826 * float(np.median(np.abs(e)))


def describes_data(t, hstar, resid, p=4):
    """(describes, note, stats): False when the residuals of the fit are much larger than the
    noise of the data (rmse > MISFIT_RATIO x `data_noise`, floor MISFIT_FLOOR x the loss range)
    and structured (runs test z < -MISFIT_RUNS_Z); both, so that a correct model with
    noise is flagged at a rate of at most 5e-4 (the runs test alone), a noise-free one not at all."""
    resid = np.asarray(resid, float)
    rmse = math.sqrt(float(np.einsum("i,i->", resid, resid)) / max(resid.size - p, 1))
    noise = data_noise(t, hstar)
    ref = max(noise, MISFIT_FLOOR * float(np.ptp(hstar)))
    z = runs_z(resid)
    ratio = rmse / ref if ref > 0 else math.inf
    stats = {"runs_z": float(z), "noise": float(noise), "rmse_over_noise": float(rmse / noise) if noise > 0 else None}
    if ratio > MISFIT_RATIO and z < -MISFIT_RUNS_Z:
        return False, (f"eq. (8) does not describe these data: the residuals are {ratio:.1f} x the noise of the "
                       f"data ({noise:.3g}) and structured (runs test z = {z:.1f}); alpha is not a reading"), stats
    return True, "", stats


def _f_threshold(level, dof):
    """Profile threshold on (RSS(v) - RSS_min) / s**2 at `level`: the F(1, dof) quantile
    (exact for a linear model with unknown sigma; -> chi2_1 as dof -> inf)."""
    return float(scipy.stats.f.ppf(level, 1, max(dof, 1)))


def _half_width_limit(name, value):
    """Largest 68 % half-width of an identified parameter: NOT_IDENTIFIED_ALPHA_SE for alpha,
    NOT_IDENTIFIED_REL_SE x |value| for the others."""
    return NOT_IDENTIFIED_ALPHA_SE if name == "alpha" else NOT_IDENTIFIED_REL_SE * max(abs(float(value)), 1e-12)


class _Profile:
    """The profile of one parameter i: z(v) = sqrt(2 (cost(v) - cost_min) / s**2), the signed
    root of the likelihood ratio, where cost(v) is the cost minimised over the other parameters
    with parameter i fixed at v (h_end by projection). Every evaluation is kept (v, z, x)."""

    def __init__(self, prob, res, i, cov, s2, n_grid, extrapolate, centre=None):
        self.prob, self.res, self.i, self.s2 = prob, res, i, s2
        self.n_grid, self.extrapolate = n_grid, extrapolate
        c = cov[:, i] / cov[i, i] if math.isfinite(cov[i, i]) and cov[i, i] > 0 else np.zeros(len(res.x))
        self.slope = np.where(np.isfinite(c), c, 0.0)       # linearised conditional mean of the others
        self.points = [(float(res.x[i]), 0.0, np.array(res.x, float), float(res.cost))]
        if centre is not None:              # walk from another local minimum (x, cost); z stays relative to res
            x_c, c_c = centre
            self.points = [(float(x_c[i]), math.sqrt(max(2.0 * (c_c - res.cost) / s2, 0.0)), np.array(x_c, float),
                            float(c_c))]
        self.nfev = 0
        self.z_recheck = math.sqrt(_f_threshold(LEVEL_1, max(prob.t.size - len(res.x), 1)))

    def start(self, v, x_from):
        """Warm start at v: x_from moved along the linearised conditional mean."""
        x0 = np.array(x_from, float) + self.slope * (v - x_from[self.i])
        x0 = np.where(np.isfinite(x0), x0, x_from)
        x0[self.i] = v
        return x0

    def evaluate(self, v, x_from=None, tol=None, keep=True, other=False):
        """(z, cost, x) at v, warm-started from the kept point nearest to v (or from x_from)
        moved along the linearised conditional mean; a point that comes out beyond the first
        threshold (z >= z_recheck) is refitted from the nearest point itself (no extrapolation),
        and the lower cost is kept: the linearised move can start the inner fit in another basin
        (e.g. beta* = 0, T at a bound) and so put a point outside the interval that is inside."""
        pool = [q for q in self.points if q[0] != v] if other else self.points
        near = min(pool or self.points, key=lambda q: abs(q[0] - v))
        tol = PROFILE_TOL if tol is None else tol
        starts = [self.start(v, near[2] if x_from is None else x_from)]
        best = None
        for k in range(2):
            r = self.prob.local(starts[-1], self.n_grid, self.extrapolate, max_nfev=200, fixed=(self.i,), tol=tol,
                                with_jac=False)
            self.nfev += r.nfev
            if best is None or r.cost < best.cost:
                best = r
            z = math.sqrt(max(2.0 * (best.cost - self.res.cost) / self.s2, 0.0))
            if k == 1 or z < self.z_recheck or x_from is not None:
                break
            x0 = np.array(near[2], float)
            x0[self.i] = v
            starts.append(x0)
        if keep:
            self.points.append((float(v), z, best.x, float(best.cost)))
        return z, float(best.cost), best.x

    def recheck(self, v):
        """z at v once more, as a refit would see it: the data x (1 + 1e-12 (-1)**k), the inner
        tolerance 10x looser, warm-started from the kept point nearest to v other than v's own."""
        y0 = self.prob.hstar
        self.prob.hstar = y0 * (1.0 + 1e-12 * (1.0 - 2.0 * (np.arange(y0.size) % 2)))
        try:
            return self.evaluate(v, tol=10.0 * PROFILE_TOL, keep=False, other=True)[0]
        finally:
            self.prob.hstar = y0

    def root(self, zt, a, za, b, zb, xtol):
        """v in the bracket [a, b] (z(a) < zt <= z(b)) where z(v) = zt: regula falsi with the
        Illinois modification (z is nearly linear in v), to |dv| <= xtol or |z - zt| <= Z_TOL.
        Returns (v, dz/dv of the last bracket)."""
        fa, fb, side = za - zt, zb - zt, 0
        v = b
        for _ in range(ROOT_MAX_EVALS):
            v = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
            fv = self.evaluate(v)[0] - zt
            if abs(fv) <= Z_TOL or abs(b - a) <= xtol:
                break
            if fv * fb > 0:                  # v replaces b; a stays (Illinois: halve its value)
                b, fb = v, fv
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                a, fa = v, fv
                if side == +1:
                    fb *= 0.5
                side = +1
        return v, (fb - fa) / (b - a) if b != a else math.inf


#: scipy least_squares ftol = xtol of the profile's inner fits
PROFILE_TOL = 1e-6
#: scipy least_squares gtol of every local fit: far below the default 1e-8, which stops trf at the
#: start in a flat valley (x_scale="jac" scales the gradient there to nothing) before the cost is
#: converged; ftol and xtol end the fits instead
GTOL = 1e-15
#: scipy least_squares gtol of every local fit: far below the default 1e-8, which stops trf at the
#: start in a flat valley (x_scale="jac" scales the gradient there to nothing) before the cost is
#: converged; ftol and xtol end the fits instead
#: a root of the profile is accepted when |z(v) - target| is below this (z in units of a se)
Z_TOL = 2e-3
#: a profile side is near-linear when its probes at z_1 and z_2 linearised se give z within this
#: fraction of z_1 and z_2; its ends then come from the quadratic through the probes
NEAR_LINEAR = 0.05
#: largest number of evaluations of one root (regula falsi / Illinois)
ROOT_MAX_EVALS = 8
#: an interval endpoint whose estimated move under a 10x looser inner tolerance, a cold start or a
#: 1e-12 relative change of the data exceeds this fraction of the interval's width is not reported:
#: that side of the interval is open (one-sided) and the method says why
ENDPOINT_STABILITY = 0.01


def _profile_intervals(prob, res, se, cov, weak, n_grid, extrapolate, intervals, notes, partial, modes=()):
    """Profile-likelihood intervals of PROFILE_PARAMS (in place in `intervals`).

    For parameter i fixed at v the others are re-optimised (h_end by projection); the interval
    at level L is the set of v with z(v)**2 = (RSS(v) - RSS_min) / s**2 <= F(1, m - p; L),
    s**2 = RSS_min / (m - p). Each end is a root of z(v) = z_L, bracketed by probes at
    z_L linearised se (then doubling outwards) and found by regula falsi (`_Profile.root`).
    A side where z stays below z_1 for twice the not-identified limit (`_half_width_limit`) is
    open; such a parameter is not identified. Conditioning of each end (ENDPOINT_STABILITY):
    on partial records, or where the profile is not near-linear, z is re-evaluated at the end
    with the data x (1 + 1e-12 (-1)**k), a 10x looser inner tolerance and another warm start
    (`_Profile.recheck`); the change of z over the profile's slope there is the end's move; an end that
    moves more than ENDPOINT_STABILITY x the width is dropped (the side is open, "one-sided").
    Every parameter's interval is then checked against the profile points: a point at z <= z_L
    lies inside each parameter's interval at level L, so intervals are widened to their range.
    Returns ({name: not identified?}, evaluations, better): better = the parameters of a point
    with a cost lower than the fit's by more than RESTART_Z2 / 2 s**2, else None.
    """
    names, lo, hi = prob.names, prob.lo, prob.hi
    m, p = prob.t.size, len(names)
    s2 = 2.0 * res.cost / max(m - p, 1)
    z1 = math.sqrt(_f_threshold(LEVEL_1, m - p))
    z2 = math.sqrt(_f_threshold(LEVEL_2, m - p))
    weak_profile, profiles, nfev = {}, {}, 0
    for name in PROFILE_PARAMS:
        if name not in names:
            continue
        i = names.index(name)
        x_hat = float(res.x[i])
        limit = _half_width_limit(name, x_hat)
        if name == "beta" and x_hat <= 0:
            limit = NOT_IDENTIFIED_REL_SE * max(float(se[i]) if math.isfinite(se[i]) else 0.0, 0.1)
        step = float(se[i]) if math.isfinite(se[i]) and se[i] > 0 and not weak[i] else 0.5 * limit
        pr = _Profile(prob, res, i, cov, s2, n_grid, extrapolate)
        profiles[name] = pr

        def side(pr, x_hat, z0, direction, bound):
            """({z_L: (end, dz/dv, near-linear) | bound | None}, why) of one side of the profile
            from (x_hat, z0) outwards; None: not reached (why "hit" the bound or "far")."""
            got, why_ = {z1: None, z2: None}, None
            if direction * (x_hat - bound) >= -1e-12 * max(1.0, abs(bound)):     # the estimate sits at this bound
                return {z1: bound, z2: bound}, "at"
            # probes outwards: z_1 se, z_2 se, then doubling, to the bound or 4 x the limit
            probes, d = [], z1 * step
            while True:
                v = x_hat + direction * d
                hit = direction * (v - bound) >= 0
                v = bound if hit else v
                z = pr.evaluate(v)[0]
                probes.append((v, z))
                if z >= z2 or hit or abs(v - x_hat) >= 4.0 * limit or (z < z1 and abs(v - x_hat) >= 2.0 * limit):
                    break
                if d < z2 * step:
                    d = z2 * step
                else:                          # towards z_2 x 1.1 along the last two probes' secant
                    (v_a, z_a), (v_b, z_b) = ([(x_hat, z0)] + probes)[-2:]
                    grow = (1.1 * z2 - z_b) / (z_b - z_a) if z_b > z_a else 1.0
                    d = abs(v_b - x_hat) + min(max(grow, 0.2), 3.0) * abs(v_b - v_a)
            chain = [(x_hat, z0)] + probes
            # near-linear: the probes sit within NEAR_LINEAR of their targets; the ends are then read off
            # the quadratic through (0, v_hat), (z(p1), p1), (z(p2), p2) (inverse interpolation,
            # error of third order in the distances, well below the 1 % of the width here)
            linear = (z0 == 0.0 and len(probes) >= 2 and abs(probes[0][1] / z1 - 1.0) <= NEAR_LINEAR
                      and abs(probes[1][1] / z2 - 1.0) <= NEAR_LINEAR)
            for zt in (z1, z2):
                if zt <= z0:
                    continue
                k = next((j for j in range(1, len(chain)) if chain[j][1] >= zt), None)
                if k is None:
                    why_ = "hit" if abs(chain[-1][0] - bound) <= 1e-12 * max(1.0, abs(bound)) else "far"
                    continue
                if linear:
                    (za, va), (zb, vb), (zc, vc) = [(q[1], q[0]) for q in chain[:3]]
                    v = (va * (zt - zb) * (zt - zc) / ((za - zb) * (za - zc))
                         + vb * (zt - za) * (zt - zc) / ((zb - za) * (zb - zc))
                         + vc * (zt - za) * (zt - zb) / ((zc - za) * (zc - zb)))
                    got[zt] = (float(v), (zc - za) / (vc - va), True)
                    continue
                (va, za), (vb, zb) = chain[k - 1], chain[k]
                v, slope = pr.root(zt, va, za, vb, zb, xtol=1e-4 * step)
                got[zt] = (v, slope, False)
            return got, why_
        ends, why = {}, {}
        for direction, bound in ((-1, float(lo[i])), (+1, float(hi[i]))):
            ends[direction], w = side(pr, x_hat, 0.0, direction, bound)
            if w is not None:
                why[direction] = w
        # other local minima within the 95 % threshold (the multi-start's other modes): the set
        # {v: z(v) <= z_L} then has a part around each; the interval is their hull
        hull = {}
        for x_m, cost_m, n_m in modes:
            z0 = math.sqrt(max(2.0 * (cost_m - res.cost) / s2, 0.0))
            if z0 >= z2:
                continue
            pm = _Profile(prob, res, i, cov, s2, n_m, extrapolate, centre=(x_m, cost_m))
            for direction, bound in ((-1, float(lo[i])), (+1, float(hi[i]))):
                got, w = side(pm, float(x_m[i]), z0, direction, bound)
                for zt in (z1, z2):
                    if zt <= z0:
                        continue
                    g = got[zt]
                    v = bound if g is None else (g[0] if isinstance(g, tuple) else g)
                    hull.setdefault((direction, zt), []).append(float(v))
            pr.points += pm.points[1:]
            pr.nfev += pm.nfev
        # conditioning of every end found (see the docstring); width of the interval at its level
        flagged = {}
        for zt in (z1, z2):
            got = [ends[d][zt] for d in (-1, +1)]
            vals = [g if not isinstance(g, tuple) else g[0] for g in got]
            width = ((vals[1] if vals[1] is not None else hi[i]) - (vals[0] if vals[0] is not None else lo[i]))
            for d, g in zip((-1, +1), got):
                if not isinstance(g, tuple):
                    continue
                v, slope, linear = g
                move = 0.0
                if partial or not linear or weak.any():
                    move = abs(pr.recheck(v) - zt) / max(abs(slope), 1e-300)
                if not (math.isfinite(width) and move <= ENDPOINT_STABILITY * width):
                    flagged[(d, zt)] = move / width if width > 0 and math.isfinite(width) else math.inf
                    ends[d][zt] = None
                else:
                    ends[d][zt] = v
        nfev += pr.nfev
        bound_of = {-1: float(lo[i]), +1: float(hi[i])}
        val = {(d, zt): (bound_of[d] if ends[d][zt] is None else float(ends[d][zt])) for d in (-1, 1) for zt in (z1, z2)}
        open_ = {d: ends[d][z1] is None or why.get(d) == "at" for d in (-1, 1)}
        for (d, zt), vs in hull.items():          # the hull with the other modes' parts
            if vs:
                val[(d, zt)] = min([val[(d, zt)]] + vs) if d < 0 else max([val[(d, zt)]] + vs)
        lo1, hi1, lo2, hi2 = val[(-1, z1)], val[(+1, z1)], val[(-1, z2)], val[(+1, z2)]
        wide = (0.5 * (hi1 - lo1) > limit) or any(why.get(d) == "far" and ends[d][z1] is None for d in (-1, 1))
        weak_profile[name] = bool(wide)
        method = "profile-likelihood"
        reached = [f"{bound_of[d]:g}" for d in (-1, 1) if ends[d][z1] is None and why.get(d) in ("at", "hit")]
        if reached:
            method += " (reaches the bound " + ", ".join(reached) + ")"
        far = [("below" if d < 0 else "above") for d in (-1, 1) if why.get(d) == "far" and ends[d][z1] is None]
        if far:
            method += f" (flat {' and '.join(far)}: z < {z1:.2f} beyond twice the identification limit)"
        if flagged:
            method += " (one-sided: " + "; ".join(
                f"the {'lower' if d < 0 else 'upper'} {100 * (LEVEL_1 if zt == z1 else LEVEL_2):.0f} % end is "
                f"ill-conditioned, it moves {mv:.2g} of the width under a 1e-12 change of the data and a 10x looser tolerance"
                for (d, zt), mv in flagged.items()) + ")"
        if hull:
            method += f" (hull with {len(modes)} other local minim{'um' if len(modes) == 1 else 'a'} within the threshold)"
        if wide:
            method = "not identified (" + method + ")"
        intervals[name] = {"lo": lo1, "hi": hi1, "lo2": min(lo2, lo1), "hi2": max(hi2, hi1), "level": LEVEL_1,
                           "level2": LEVEL_2, "method": method, "kind": "not identified" if wide else "profile",
                           "widened_by": (), "linearised_se": float(se[i]),
                           "one_sided": tuple(sorted({"lower" if d < 0 else "upper" for (d, _) in flagged}))}
    # every interval: the range of the profile points at z <= z_L (they lie inside it)
    for j, name in enumerate(names):
        iv = intervals.get(name)
        if weak[j] or iv is None or iv.get("lo") is None or weak_profile.get(name):
            continue
        widened_by = []
        for level_lo, level_hi, z in (("lo", "hi", z1), ("lo2", "hi2", z2)):
            for by, pr in profiles.items():
                if by == name:
                    continue
                vals = [float(x[j]) for _, zp, x, _ in pr.points if zp <= z]
                if vals and (min(vals) < iv[level_lo] or max(vals) > iv[level_hi]):
                    iv[level_lo], iv[level_hi] = min(iv[level_lo], min(vals)), max(iv[level_hi], max(vals))
                    widened_by.append(by)
        if widened_by:
            iv["widened_by"] = tuple(dict.fromkeys(widened_by))
            iv["method"] = f"{iv['method']}, widened to the profile path of {', '.join(iv['widened_by'])}"
            if not 0.5 * (iv["hi"] - iv["lo"]) <= _half_width_limit(name, res.x[j]):
                weak_profile[name] = True
                iv["method"] = f"not identified ({iv['method']})"
                iv["kind"] = "not identified"
    lowest = min(((c, x) for pr in profiles.values() for _, _, x, c in pr.points), key=lambda q: q[0],
                 default=(res.cost, None))
    better = lowest[1] if 2.0 * (res.cost - lowest[0]) / s2 > RESTART_Z2 else None
    return weak_profile, nfev, better

# --------------------------------------------------------------------------- alpha near its bound 1
#: the Feldman-Cousins interval replaces the profile / linearised one for alpha when the
#: estimate is within this many standard errors of the bound alpha = 1
FC_WITHIN_SE = 3.0
#: ... and (with profile=True) the profile's lower 68 % half-width is within this fraction of the se
FC_PROFILE_AGREE = 0.3


def _fc_acceptance(mu, level):
    """[x1, x2]: acceptance interval of x ~ N(mu, 1) for a mean mu <= 0 under the
    likelihood-ratio ordering of Feldman & Cousins (1998), R(x) = L(x | mu) / L(x | min(x, 0)):
    log R = -(x - mu)^2 / 2 for x <= 0 and mu x - mu^2 / 2 for x > 0."""
    def x12(k):
        r = math.sqrt(-2.0 * k)
        x1, x2 = mu - r, mu + r
        if x2 > 0.0:
            x2 = math.inf if mu == 0.0 else (k + 0.5 * mu * mu) / mu
        return x1, x2

    def excess(k):
        x1, x2 = x12(k)
        return scipy.special.ndtr(x2 - mu) - scipy.special.ndtr(x1 - mu) - level
    return x12(scipy.optimize.brentq(excess, -50.0, -1e-12, xtol=1e-14))


def fc_interval(u, level):
    """(mu_lo, mu_hi), mu_hi <= 0: the Feldman-Cousins interval at `level` for a Gaussian mean
    mu <= 0 of unit variance, observed (unconstrained) x = u. Its coverage is `level` for
    every mu <= 0 (Neyman construction), it turns from two-sided to one-sided at the bound
    without the flip-flop of "clip at the bound"."""
    if not (math.isfinite(u) and 0.0 < level < 1.0):
        raise ValueError(f"fc_interval needs a finite u and level in (0, 1); got u={u!r}, level={level!r}")
    x1_0 = _fc_acceptance(0.0, level)[0]
    hi = 0.0 if u >= x1_0 else scipy.optimize.brentq(lambda m: _fc_acceptance(m, level)[0] - u, u - 1e-9, 0.0,
                                                     xtol=1e-12)
    f = lambda m: _fc_acceptance(m, level)[1] - u   # noqa: E731 (x2 increases with mu)
    lo = scipy.optimize.brentq(f, min(u, 0.0) - 12.0, 0.0, xtol=1e-12) if f(0.0) > 0.0 else 0.0
    return lo, hi


def _alpha_boundary_interval(res, se_alpha, s2):
    """The interval of alpha near the bound alpha <= 1 (Feldman-Cousins, Gaussian with the
    linearised se), or None when alpha is more than FC_WITHIN_SE se below 1.

    u = (alpha_hat - 1) / se for an estimate inside; at the bound, the unconstrained estimate
    is extrapolated from the profiled slope of the cost there: u = -g_alpha se / s**2 >= 0,
    g = J^T r (the other parameters sit at their optimum, so g is the profiled slope)."""
    a_hat = float(res.x[0])
    if not (math.isfinite(se_alpha) and se_alpha > 0):
        return None
    if a_hat >= 1.0 - 1e-9:
        g = float(res.jac[:, 0] @ res.fun)
        u = max(-g * se_alpha / s2, 0.0)
    else:
        u = (a_hat - 1.0) / se_alpha
    if u < -FC_WITHIN_SE:
        return None
    (lo1, hi1), (lo2, hi2) = fc_interval(u, LEVEL_1), fc_interval(u, LEVEL_2)
    return {"lo": max(1.0 + lo1 * se_alpha, ALPHA_MIN), "hi": 1.0 + hi1 * se_alpha,
            "lo2": max(1.0 + lo2 * se_alpha, ALPHA_MIN), "hi2": 1.0 + hi2 * se_alpha,
            "level": LEVEL_1, "level2": LEVEL_2, "u": u, "linearised_se": float(se_alpha),
            "kind": "feldman-cousins", "widened_by": (),
            "method": f"Feldman-Cousins at the bound alpha <= 1 (Gaussian, linearised se; "
                      f"unconstrained estimate {u:+.2f} se from the bound)"}


def _grid_for(alpha):
    """Base grid N of the Richardson model (N, 2N, 4N) for an alpha (the scheme converges
    like N^-0.4 at alpha 0.2 and like N^-1 above 0.5); `_refine_grid` doubles it until the
    grid error is below GRID_ERROR_SE se, so a small base costs nothing in accuracy."""
    return 128 if alpha >= 0.6 else (256 if alpha >= 0.35 else 512)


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
    arrested, arrest_note = arrest_check(t, hstar, h_bed if h_bed is not None else h_end_fixed)
    prob = _Problem(t, hstar, T_fixed, h_end_fixed, T_lo, T_hi)
    names, lo, hi = prob.names, prob.lo, prob.hi

    starts, chosen = _starts(prob, partial, alpha0, beta0)
    notes, nfev = [], 0
    try:
        best, nfev = _best_local_fit(prob, chosen)
        res, n_grid, grid, grid_error, nfev_grid = _refine_grid(prob, best, auto_N, N, notes)
        nfev += nfev_grid
    except RuntimeError as err:               # the solver refused (should not happen inside the bounds)
        alpha, beta, T_, h_ = prob.unpack(prob.pack(*starts[0][1:]))
        rmse = float(np.sqrt(np.mean((_predict(t, alpha, beta, T_, h_, _N_START, prob.cache) - hstar) ** 2)))
        return FitResult(success=False, status=FitStatus.FAILED, message=f"fit failed: {err}", nfev=nfev,
                         alpha=alpha, beta=beta, alpha_se=math.inf, beta_se=math.inf, intervals={}, lam=None,
                         lam_se=None, convention=convention, T=T_, h_end=h_, T_se=None, h_end_se=None, rmse=rmse,
                         n_points=t.size, N=N or _N_START, partial=partial, param_names=tuple(names),
                         arrested=arrested, notes=(f"fit failed: {err}",))

    modes = []
    if profile and auto_N:
        res, n_grid, grid, grid_error, modes, nfev_m = _other_modes(prob, res, n_grid, grid, grid_error)
        nfev += nfev_m
        if modes:
            notes.append(f"{len(modes)} other local minim{'um' if len(modes) == 1 else 'a'} within the 95 % "
                         f"threshold (alpha = {', '.join(f'{q.x[0]:.4g}' for q, _ in modes)}): the profile "
                         f"intervals are the hull of the parts around each")
    notes_before = list(notes)
    for restart in range(2):                   # a second pass only after a restart from the profile
        se, cov, weak, at_bound = _identification(prob, res, notes, partial)
        intervals = _linearised_intervals(prob, res, se, weak, at_bound)
        better = None
        if profile:
            weak_profile, n_prof, better = _profile_intervals(prob, res, se, cov, weak, n_grid, auto_N, intervals,
                                                              notes, partial, [(q.x, q.cost, n_q) for q, n_q in modes])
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
    # T at the upper end of a partial record's search range (20 t[-1]): the data bound T from
    # below only; T and h_end are then not identified (one-sided), alpha may still be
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
    not_identified = tuple(nm for i, nm in enumerate(names) if weak[i])
    alpha, beta, T_, h_ = prob.unpack(res.x)

    # Feldman-Cousins is the interval of a Gaussian estimate with the linearised se; with another
    # parameter not identified alpha_hat sits somewhere in a flat valley (a 1e-12 change of the model
    # moved it from 0.9990 to 0.9984 and its FC end by 0.7 of the width), so the profile stays
    if names[0] == "alpha" and not weak[0] and feldman_cousins and not (profile and weak.any()):
        _alpha_at_bound(res, se, intervals, profile, t.size, len(names))
    if not_identified:
        notes.append(f"not identified from these data (near-collinear Jacobian, se or profile interval "
                     f"too wide): {', '.join(not_identified)}")
    if "alpha" not in not_identified and se[0] > POORLY_DETERMINED_ALPHA_SE:
        notes.append(f"alpha poorly determined (standard error {se[0]:.3g} > {POORLY_DETERMINED_ALPHA_SE})")
    lam, lam_se = _lam_and_se(alpha, beta, cov, convention, notes)
    if arrested:
        notes.insert(0, arrest_note)
    describes, misfit_note, misfit = describes_data(t, hstar, res.fun, len(names))
    if not describes:
        notes.insert(0, misfit_note)
    # usable at a bound: alpha = 1 (mass flow), beta = 0, T = t[-1] of a complete record (the
    # record ends as the silo empties, like the DEM records) and T = 20 t[-1] of a partial one
    # (T not identified, see above); T at t_half of a complete record is not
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
        status = FitStatus.OK
    elif arrested:
        status = FitStatus.ARRESTED
    elif not converged:
        status = FitStatus.FAILED
    elif not describes:
        status = FitStatus.DOES_NOT_DESCRIBE_DATA
    elif "alpha" in not_identified:
        status = FitStatus.ALPHA_NOT_IDENTIFIED
    else:
        status = FitStatus.NOT_USABLE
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


class _Problem:
    """The least-squares problem of one fit: data (t in s, hstar), the fitted parameter
    names in the order alpha, beta[, T][, h_end], their bounds, and the model cache."""

    def __init__(self, t, hstar, T_fixed, h_end_fixed, T_lo, T_hi):
        self.t, self.hstar, self.T_fixed, self.h_end_fixed = t, hstar, T_fixed, h_end_fixed
        self.names = ["alpha", "beta"] + (["T"] if T_fixed is None else []) + (["h_end"] if h_end_fixed is None else [])
        self.lo = [ALPHA_MIN, 0.0] + ([T_lo] if T_fixed is None else []) + ([-np.inf] if h_end_fixed is None else [])
        self.hi = [1.0, BETA_MAX] + ([T_hi] if T_fixed is None else []) + ([np.inf] if h_end_fixed is None else [])
        self.cache = {}
        self.others = []                       # the multi-start's other local fits (`_other_modes`)
        #: a partial record: its multi-start uses the extrapolated model (the coarse plain grid is
        #: biased at small alpha and can lack the truth's basin, e.g. T = 25 s beside one at t[-1])
        self.partial = T_fixed is None and T_lo >= float(t[-1]) * (1.0 - 1e-12)

    def unpack(self, theta):
        """(alpha, beta, T, h_end) from the fitted vector theta (fixed ones filled in)."""
        k, T_ = 2, self.T_fixed
        if T_ is None:
            T_, k = theta[k], k + 1
        h_ = self.h_end_fixed if self.h_end_fixed is not None else theta[k]
        return theta[0], theta[1], T_, h_

    def pack(self, a, b, T_, h_):
        """The fitted vector of (alpha, beta, T, h_end), clipped to the bounds."""
        x = [a, b] + ([T_] if self.T_fixed is None else []) + ([h_] if self.h_end_fixed is None else [])
        return np.clip(np.array(x, dtype=float), self.lo, self.hi)

    def model_unit(self, theta, n_grid, extrapolate):
        """Unit model u(t) = h*(t) / h_end at the data times for the fitted vector theta."""
        a, b, T_, _ = self.unpack(theta)
        return _predict(self.t, a, b, T_, 1.0, n_grid, self.cache, extrapolate)

    def local(self, x0, n_grid, extrapolate, max_nfev=400, fixed=(), tol=1e-8, with_jac=True):
        """Bounded least squares (scipy trf) from x0 with the model on grid n_grid.

        Separable parameters: h_end enters linearly (h* = h_end u(t/T), eq. 15) and T only through
        the interpolation at t/T, so for every (alpha, beta) of trf the solution u is computed once
        and h_end (by projection, h_end = u.y / u.u) and T (Gauss-Newton on the interpolated model,
        `_best_T`, from x0's T) are optimised inside: trf works on (alpha, beta) only. The minimum
        is the same; the valley beta*-T-h_end of a partial record is no longer trf's to walk.
        fixed: indices held at their value in x0 (a profile). tol: scipy's ftol = xtol (gtol = GTOL).
        with_jac: the full Jacobian (all parameters, forward differences as scipy's "2-point";
        the h_end column is u exactly) at the solution, for the standard errors."""
        y, lo, hi = self.hstar, np.asarray(self.lo, float), np.asarray(self.hi, float)
        full = np.clip(np.array(x0, dtype=float), lo, hi)
        k_T = 2 if self.T_fixed is None else None
        k_h = len(self.names) - 1 if self.h_end_fixed is None else None
        idx = [j for j in (0, 1) if j not in fixed]
        T_start = full[k_T] if k_T is not None else None   # every Gauss-Newton in T from x0's T
        out = _LSQ()

        def residual(theta):
            full[idx] = theta
            curve = _unit_curve(full[0], full[1], n_grid, self.cache, extrapolate)
            if k_T is not None:
                full[k_T] = _best_T(curve, self.t, y, self.h_end_fixed, lo[k_T], hi[k_T], T_start)
            T_ = full[k_T] if k_T is not None else self.T_fixed
            u = _hermite(self.t / T_, curve)
            if k_h is not None:
                uu = float(np.einsum("i,i->", u, u))
                full[k_h] = float(np.einsum("i,i->", u, y)) / uu if uu > 0 else 0.0
                return full[k_h] * u - y
            return self.h_end_fixed * u - y
        mask = np.zeros(len(self.names), int)
        if len(idx) == 1 and fixed:
            theta, out.status, out.message, out.nfev, mask[idx[0]] = _secant_min(
                residual, float(full[idx[0]]), float(lo[idx[0]]), float(hi[idx[0]]), tol, max_nfev)
            theta = np.array([theta])
        elif idx:
            r = scipy.optimize.least_squares(residual, full[idx], bounds=(lo[idx], hi[idx]), method="trf",
                                             x_scale="jac", max_nfev=max_nfev, ftol=tol, xtol=tol, gtol=GTOL)
            out.status, out.message, out.nfev = r.status, r.message, r.nfev
            mask[idx] = r.active_mask
            theta = r.x
        else:
            out.status, out.message, out.nfev = 1, "nothing to optimise", 1
            theta = full[idx]
        out.fun = residual(theta)
        if k_T is not None:
            mask[k_T] = -1 if full[k_T] <= lo[k_T] else (1 if full[k_T] >= hi[k_T] else 0)
        out.active_mask = mask
        out.x = full.copy()
        out.cost = 0.5 * float(np.einsum("i,i->", out.fun, out.fun))
        out.jac = self.jacobian(out.x, n_grid, extrapolate) if with_jac else None
        return out

    def jacobian(self, x, n_grid, extrapolate):
        """d(model)/d(parameters) at x, rows = data points: forward differences with scipy's
        "2-point" steps (sqrt(eps) max(1, |x|), backwards at an upper bound); h_end: u exactly."""
        x = np.asarray(x, float)
        a, b, T_, h_ = self.unpack(x)
        u0 = self.model_unit(x, n_grid, extrapolate)
        J = np.empty((self.t.size, len(self.names)))
        for j, name in enumerate(self.names):
            if name == "h_end":
                J[:, j] = u0
                continue
            step = math.sqrt(np.finfo(float).eps) * max(1.0, abs(x[j]))
            if x[j] + step > self.hi[j]:
                step = -step
            xj = x.copy()
            xj[j] += step
            J[:, j] = h_ * (self.model_unit(xj, n_grid, extrapolate) - u0) / (xj[j] - x[j])
        return J


def _best_T(curve, t, y, h_fixed, T_lo, T_hi, T0, max_iter=40):
    """T (s) minimising |h u(t/T) - y|**2 for the unit model (`curve` of `_unit_curve`, `_hermite`;
    h = h_fixed, or projected when None): damped
    Gauss-Newton in (T, h) from T0 with du/dT = -(t/T**2) u'(t/T) for t < T, within [T_lo, T_hi]."""
    def parts(T_):
        s_ = t / T_
        u, du = _hermite(s_, curve, derivative=True)
        du = np.where(s_ < 1.0, -(s_ / T_) * du, 0.0)
        if h_fixed is None:
            uu = float(u @ u)
            h = float(u @ y) / uu if uu > 0 else 0.0
        else:
            h = h_fixed
        r = h * u - y
        return float(r @ r), r, u, du, h
    T_ = float(min(max(T0, T_lo), T_hi))
    S, r, u, du, h = parts(T_)
    for _ in range(max_iter):
        a_ = h * du
        if h_fixed is None:                    # Gauss-Newton in (T, h), h eliminated: the T step
            uu = float(u @ u)
            g = float(a_ @ r) - float(a_ @ u) * float(u @ r) / uu if uu > 0 else float(a_ @ r)
            H = float(a_ @ a_) - (float(a_ @ u) ** 2 / uu if uu > 0 else 0.0)
        else:
            g, H = float(a_ @ r), float(a_ @ a_)
        if not H > 0:
            break
        step = -g / H
        if abs(step) <= 1e-12 * T_:
            break
        accepted = False
        for _ in range(8):
            T_new = min(max(T_ + step, T_lo), T_hi)
            if T_new == T_:
                break
            S_new, r_new, u_new, du_new, h_new = parts(T_new)
            if S_new <= S:
                accepted = True
                break
            step *= 0.25
        if not accepted:
            break
        T_, S, r, u, du, h = T_new, S_new, r_new, u_new, du_new, h_new
    return T_


def _secant_min(residual, x0, lo, hi, tol, max_nfev):
    """(x, status, message, evaluations, active) minimising |residual(x)|**2 over a scalar x in
    [lo, hi] (a profile's inner fit: one free parameter, T and h_end inside `residual`).

    Gauss-Newton on the scalar with the derivative of the residual from the last two iterates
    (secant; the first from a forward difference with scipy's "2-point" step): one evaluation
    per iteration instead of trf's two (value and difference). A step that raises the cost is
    halved (up to 8 times); the fit stops when the cost changes by less than tol x the cost and
    the step by less than tol x (tol + |x|) (scipy's ftol = xtol), or at a bound the
    Gauss-Newton step points beyond."""
    def clip(v):
        return min(max(v, lo), hi)
    x = clip(x0)
    r = residual(np.array([x]))
    S = float(r @ r)
    nfev = 1
    h = math.sqrt(np.finfo(float).eps) * max(1.0, abs(x))
    xh = x + h if x + h <= hi else x - h
    rh = residual(np.array([xh]))
    nfev += 1
    J = (rh - r) / (xh - x)
    active = 0
    while nfev < max_nfev:
        JJ = float(J @ J)
        if not JJ > 0:
            return x, 2, "secant: zero derivative", nfev, active
        step = -float(J @ r) / JJ
        x_new = clip(x + step)
        if x_new == x:                        # no step: at a bound it points out of, or converged
            active = -1 if x <= lo else (1 if x >= hi else 0)
            return x, 2, "secant: at a bound", nfev, active
        for _ in range(8):
            r_new = residual(np.array([x_new]))
            nfev += 1
            S_new = float(r_new @ r_new)
            if S_new <= S or nfev >= max_nfev:
                break
            x_new = x + 0.5 * (x_new - x)
        if S_new > S:
            return x, 0, "secant: no decrease", nfev, active
        if x_new == x:                        # the step vanished in the halvings: converged
            active = -1 if x <= lo else (1 if x >= hi else 0)
            return x, 2, "secant: converged", nfev, active
        J_new = (r_new - r) / (x_new - x)
        small_f = S - S_new <= tol * S_new
        small_x = abs(x_new - x) <= tol * (tol + abs(x_new))
        x, r, S, J = x_new, r_new, S_new, J_new
        if small_f or small_x:
            active = -1 if x <= lo else (1 if x >= hi else 0)
            return x, (2 if small_f else 3), "secant: converged", nfev, active
    return x, 0, "secant: the maximum number of evaluations", nfev, active


class _LSQ:
    """A local fit's outcome, as scipy's OptimizeResult: x (all fitted parameters), fun, cost,
    jac, status, message, active_mask, nfev."""


def _starts(prob, partial, alpha0, beta0):
    """Starting values: every (alpha, beta, T) of a grid on the coarse plain model (h_end by
    linear projection when free), sorted by cost; returns (all starts, the chosen ones: the best
    and the best in each quarter of the T range). A start is (sse, alpha, beta, T, h_end)."""
    t, hstar, T_fixed, h_end_fixed = prob.t, prob.hstar, prob.T_fixed, prob.h_end_fixed
    if T_fixed is not None:
        T_grid = np.array([T_fixed])
    elif partial:
        T_grid = np.geomspace(prob.lo[2], prob.hi[2], 40)
    else:
        T_grid = np.linspace(prob.lo[2], prob.hi[2], 40)
    starts = []
    t_star = np.clip(t[None, :] / T_grid[:, None], 0.0, 1.0)      # one row per T of the grid
    for a in (_ALPHA_GRID if alpha0 is None else (alpha0,)):
        for b in (_BETA_GRID if beta0 is None else (beta0,)):
            grid, u = _unit_model(a, b, _N_START, prob.cache, partial)
            shapes = np.interp(t_star, grid, u)
            if h_end_fixed is not None:
                h_s = np.full(T_grid.size, h_end_fixed)
            else:                                  # h_end by linear projection, per T
                h_s = (shapes @ hstar) / np.maximum(np.einsum("ij,ij->i", shapes, shapes), 1e-300)
            sse = np.einsum("ij,ij->i", h_s[:, None] * shapes - hstar, h_s[:, None] * shapes - hstar)
            starts += [(float(sse[k]), a, b, float(T_grid[k]), float(h_s[k])) for k in range(T_grid.size)]
    by_T = [min((q for q in starts if q[3] == float(T_k)), key=lambda q: q[0]) for T_k in T_grid]
    starts.sort(key=lambda q: q[0])
    chosen = [starts[0]]
    if partial and T_fixed is None:           # the best start of every basin of the cost over T
        sse_T = np.array([q[0] for q in by_T])
        k_min = [k for k in range(T_grid.size) if (k == 0 or sse_T[k] <= sse_T[k - 1])
                 and (k == T_grid.size - 1 or sse_T[k] <= sse_T[k + 1])]
        for k in sorted(k_min, key=lambda k: sse_T[k])[:3]:
            if all(by_T[k] is not q for q in chosen):
                chosen.append(by_T[k])
    if T_fixed is None:                       # the best start in each quarter of the T range
        edges = np.linspace(T_grid[0], T_grid[-1], 5) if not partial else np.geomspace(T_grid[0], T_grid[-1], 5)
        for q in range(4):
            inside = [st for st in starts if edges[q] <= st[3] <= edges[q + 1]]
            if inside and inside[0] is not chosen[0]:
                chosen.append(inside[0])
    return starts, chosen


def _best_local_fit(prob, chosen):
    """(lowest-cost local fit from the chosen starts on the coarse plain grid, evaluations); the
    other local fits are kept in prob.others (candidate second minima, `_other_modes`)."""
    best, nfev, fits = None, 0, []
    for st in chosen:
        n_start = _grid_for(st[1]) if prob.partial else _N_START     # partial: the final model's base grid
        r = prob.local(prob.pack(*st[1:]), n_start, prob.partial, with_jac=False, tol=START_TOL)
        nfev += r.nfev
        fits.append(r)
        if best is None or r.cost < best.cost:
            best = r
    # the others, less those in the best one's basin (alpha and T within 1 %): candidate second minima
    same = [0, 2] if "T" in prob.names else [0]
    prob.others = [r for r in fits if r is not best and
                   any(abs(r.x[j] - best.x[j]) > 0.01 * max(abs(best.x[j]), 1e-12) for j in same)]
    return best, nfev


def _other_modes(prob, res, n_grid, grid, grid_error):
    """(res, n_grid, grid, grid_error, modes, evaluations): the multi-start's other local minima
    whose coarse cost is within MODE_Z2 (in units of 2 cost / s**2) of the best, each refined on
    its own model grid (`_refine_grid`: the grid error of a mode at small alpha can be larger than
    the best's) and kept when distinct (alpha or T apart by more than 1e-3 relative) and within
    the 95 % threshold; one that comes out lower than res replaces it (res then joins the modes).
    modes: [(local fit, its grid N)]."""
    m, p = prob.t.size, len(prob.names)
    best_coarse = min([res] + prob.others, key=lambda r: r.cost).cost
    s2c = 2.0 * best_coarse / max(m - p, 1)
    z2sq = _f_threshold(LEVEL_2, m - p)
    cand = [r for r in prob.others if 2.0 * (r.cost - best_coarse) / s2c <= MODE_Z2]
    modes, nfev = [], 0
    for r in cand:
        rr, n_m, grid_m, gerr_m, nf = _refine_grid(prob, r, True, None, [])
        nfev += nf
        s2 = 2.0 * min(res.cost, rr.cost) / max(m - p, 1)
        distinct = all(abs(rr.x[j] - q.x[j]) > 1e-3 * max(abs(q.x[j]), 1e-12)
                       for q in [res] + [mm for mm, _ in modes] for j in ([0, 2] if "T" in prob.names else [0]))
        if not distinct or 2.0 * (rr.cost - min(res.cost, rr.cost)) / s2 > z2sq:
            continue
        if rr.cost < res.cost:
            (res, n_grid, grid, grid_error), (rr, n_m) = (rr, n_m, grid_m, gerr_m), (res, n_grid)
        modes.append((rr, n_m))
    return res, n_grid, grid, grid_error, modes, nfev


#: a local fit of the multi-start within this many units of 2 cost / s**2 of the best (coarse
#: grid) is refitted as a candidate second minimum (the 95 % threshold is about 4; the coarse
#: plain grid is biased at small alpha, so the margin is wide)
MODE_Z2 = 30.0


def _refine_grid(prob, best, auto_N, N, notes):
    """The final model from `best`: Richardson N, 2N, 4N doubled until the linearised shift of
    the estimate on doubling is below GRID_ERROR_SE x each se (auto_N), or the plain grid N.
    Returns (least-squares result, N, grid label, {name: grid error}, evaluations)."""
    t, nfev = prob.t, 0
    if not auto_N:
        res = prob.local(best.x, N, False)
        return res, N, "plain", {}, res.nfev
    n_grid = _grid_for(best.x[0])
    while True:
        res = prob.local(best.x, n_grid, True)
        nfev += res.nfev
        se, cov, weak, _ = _standard_errors(res.jac, res.cost, t.size)
        # the shift of the estimate when the grid is doubled, by linearisation
        a_, b_, T_, h_ = prob.unpack(res.x)
        d_model = (_predict(t, a_, b_, T_, h_, 2 * n_grid, prob.cache, True)
                   - _predict(t, a_, b_, T_, h_, n_grid, prob.cache, True))
        shift = np.linalg.lstsq(res.jac, -d_model, rcond=None)[0]
        ratio = np.where(np.isfinite(se) & (se > 0), np.abs(shift) / np.where(se > 0, se, 1.0), 0.0)
        if np.all(ratio[~weak] <= GRID_ERROR_SE) or 2 * n_grid > MAX_GRID:
            break
        n_grid, best = 2 * n_grid, res
    grid_error = {nm: float(abs(shift[i])) for i, nm in enumerate(prob.names)}
    if not np.all(ratio[~weak] <= GRID_ERROR_SE):
        notes.append(f"model grid error up to {ratio[~weak].max():.2g} se at the largest grid "
                     f"N = {n_grid} (MAX_GRID)")
    return res, n_grid, f"richardson {n_grid},{2 * n_grid},{4 * n_grid}", grid_error, nfev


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


def _alpha_at_bound(res, se, intervals, profile, m, p):
    """alpha near its bound 1: the Feldman-Cousins interval replaces the linearised one, and
    the profile one where the profile's lower 68 % half-width confirms the se's scale (within
    FC_PROFILE_AGREE); else the profile interval stays and its method says why (in place)."""
    fc_iv = _alpha_boundary_interval(res, float(se[0]), 2.0 * res.cost / max(m - p, 1))
    prof_iv = intervals["alpha"]
    gaussian = True
    if fc_iv is not None and profile and prof_iv.get("kind") == "profile":
        half = (float(res.x[0]) - prof_iv["lo"]) / float(se[0])
        gaussian = abs(half - 1.0) <= FC_PROFILE_AGREE
        if not gaussian:
            prof_iv["method"] += (f"; Feldman-Cousins not used: the profile's lower half-width is "
                                  f"{half:.2f} se, not Gaussian")
    if fc_iv is not None and gaussian:
        if prof_iv.get("lo") is not None:     # the interval it replaces, kept for comparison
            fc_iv["replaced"] = {k: prof_iv[k] for k in ("lo", "hi", "lo2", "hi2", "method", "kind")}
        intervals["alpha"] = fc_iv


def _lam_and_se(alpha, beta, cov, convention, notes):
    """(lam, lam_se) under `convention` by the delta method on log lam = log(beta) / expo;
    (None, None) with a note when lam is undefined."""
    lam = lam_from_beta(alpha, beta, convention)
    if lam is None:
        notes.append(f"lam undefined (or beyond 1e+-304) under convention {convention!r} "
                     f"at alpha={alpha:.9g}, beta={beta:.6g}")
        return None, None
    expo = 1.0 - alpha if convention == "sect4" else alpha
    dexpo = -1.0 if convention == "sect4" else 1.0
    grad = np.array([-math.log(beta) * dexpo / expo ** 2, 1.0 / (beta * expo)])
    with np.errstate(invalid="ignore"):
        var = float(grad @ cov[:2, :2] @ grad)
    lam_se = lam * math.sqrt(var) if math.isfinite(var) and var >= 0 else math.inf
    return lam, (lam_se if math.isfinite(lam_se) else math.inf)
