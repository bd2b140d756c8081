"""Fit eq. (8) to a silo discharge record: alpha, beta (and T, h_end of a partial record).

The model is the scheme eq. (16)-(18) on the non-dimensional time t* = t/T of Fig. 7
(T = total emptying time), so the fitted beta is the dimensionless beta* of [0, 1];
the coefficient of eq. (8) with t in seconds is beta_T = beta* / T**(2 alpha)
(unit s**(-2 alpha)), given as `FitResult.beta_T`. The model grid (N intervals on
[0, 1]) is independent of the data times; the model is interpolated linearly at
t/T. After t = T the silo is empty and the model stays at h_end.

lambda comes from (alpha, beta*) under a named convention:
  "sect4" (default, text of Fig. 7): beta = lam**(1 - alpha)  ->  lam = beta**(1/(1-alpha));
  "sect3" (Sect. 3):                 beta = lam**alpha        ->  lam = beta**(1/alpha).
Under "sect4" lam is undefined at alpha = 1 and ill-determined near it (its standard
error says how much); it is then None, with the reason in `message`.

One module of about 900 lines: the fit, its starts, grid refinement and its interval methods
(profile likelihood, Feldman-Cousins at alpha = 1, widening along other profiles) share the
problem and its model cache; split, they would pass that state between modules.
"""
from dataclasses import dataclass, field
import math
import numbers
import warnings

import numpy as np
import scipy.optimize
import scipy.special
import scipy.stats

from .regime import classify
from .scheme import (AUTO_DENSE_MAX_N, SolveWarning, _operator, _solve_fast, check_alpha, check_beta, check_memory,
                     check_N, check_T, residual_target, solve)

__all__ = ["fit", "FitResult", "lam_from_beta", "CONVENTIONS"]

CONVENTIONS = ("sect4", "sect3")
#: upper bound of the fitted beta* (dimensionless); far beyond the paper's values
BETA_MAX = 1e4
#: lower bound of the fitted alpha (the scheme allows any alpha > 0)
ALPHA_MIN = 1e-3
_ALPHA_GRID = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
_BETA_GRID = (0.0, 0.3, 1.0, 2.0, 3.0, 5.0, 10.0, 30.0)
_N_START = 128               # model grid of the starting-value search and the multi-start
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


@dataclass(frozen=True)
class FitResult:
    """Fitted parameters of eq. (8) and their standard errors (None: fixed or undefined).

    alpha: order; beta: dimensionless beta* on t* = t/T (see `beta_T` for seconds);
    lam: lambda from (alpha, beta*) under `convention`; T: total emptying time (s);
    h_end: final height loss h*(T) (unit of the data, m for heights);
    rmse: root-mean-square residual (unit of the data); success/message: outcome.
    """
    alpha: float
    beta: float
    alpha_se: float
    beta_se: float
    lam: "float | None"
    lam_se: "float | None"
    convention: str
    T: float
    h_end: float
    T_se: "float | None"
    h_end_se: "float | None"
    rmse: float
    success: bool
    message: str
    n_points: int
    N: int
    nfev: int
    partial: bool
    #: names of the fitted parameters, in the order of `cov` and the columns of `jac`
    param_names: tuple = ()
    #: fitted parameters that sit at a bound of the fit (e.g. ("T",)); see `bounds`
    at_bound: tuple = ()
    #: parameters the data do not determine (near-collinear Jacobian): their se are inf
    not_identified: tuple = ()
    #: {name: {"lo", "hi", "lo2", "hi2", "level", "level2", "method", "kind", "widened_by"}}:
    #: about 68 % ("lo", "hi") and 95 % intervals; kind: "linearised", "profile",
    #: "feldman-cousins" or "not identified"; widened_by: the parameters along whose profile
    #: path (or not-identified valley) it was widened; method: the same in words
    intervals: dict = field(default_factory=dict)
    #: the record's loss stops well short of h_bed and stays (see `arrest_check`)
    arrested: bool = False
    #: model grid: "richardson N,2N,4N" (N -> inf, default) or "plain" (N given by the caller)
    grid: str = "plain"
    #: {name: estimated error of the estimate from the model grid} (same unit as the parameter)
    grid_error: dict = field(default_factory=dict)
    #: {name: (lower, upper)} bounds of the fitted parameters (None: unbounded)
    bounds: dict = field(default_factory=dict)
    #: "ok" (success), "not usable" (converged, but see notes), "arrested" or "failed"
    status: str = "ok"
    #: the fit's notes (warnings, bounds, restarts), one string each; `message` is scipy's
    #: termination text and these, joined by "; "
    notes: tuple = ()
    _cov: object = field(default=None, repr=False, compare=False)
    _jac: object = field(default=None, repr=False, compare=False)

    @property
    def cov(self):
        """Linearised covariance of `param_names` (s**2 (J^T J)^-1), inf where not identified."""
        return self._cov

    @property
    def jac(self):
        """Jacobian d(model)/d(parameters) at the estimate, rows = data points."""
        return self._jac

    @property
    def verdict(self):
        """"arrested" for an arrested record, else the regime of `classify(alpha)`."""
        return classify(self)

    @property
    def beta_T(self):
        """Coefficient of eq. (8) on [0, T] in seconds: beta* / T**(2 alpha) (s**(-2 alpha))."""
        return self.beta / self.T ** (2.0 * self.alpha)

    @property
    def regime(self):
        """The same as `verdict` (kept for existing callers)."""
        return self.verdict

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


def _predict(t, alpha, beta, T, h_end, N, cache, extrapolate=False):
    grid, u = _unit_model(alpha, beta, N, cache, extrapolate)
    return h_end * np.interp(np.clip(t / T, 0.0, 1.0), grid, u)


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



def _f_threshold(level, dof):
    """Profile threshold on (RSS(v) - RSS_min) / s**2 at `level`: the F(1, dof) quantile
    (exact for a linear model with unknown sigma; -> chi2_1 as dof -> inf)."""
    return float(scipy.stats.f.ppf(level, 1, max(dof, 1)))


def _profile_side(prof, i, x_hat, cost_min, s2, step, bound, direction, z_targets, path=None, low_x=None):
    """Walk the profile of parameter i from the estimate towards `bound` (direction +-1).

    prof(i, v, x_start) -> (cost, x) minimises the cost with parameter i fixed at v.
    Signed root z(v) = sqrt(2 (cost(v) - cost_min) / s2); returns ({target: v at which z
    reaches the target, or None when the bound is reached first}, number of profile fits,
    lowest cost seen). Points at k = 1, 2, 3, 5, 8, ... steps; v(z) interpolated linearly.
    path: a list to which every (z, x) of the walk is appended (x: all parameters there).
    low_x: a one-element list that receives the parameters of a point below cost_min.
    """
    zs, vs, x_prev, fits, low = [0.0], [x_hat[i]], x_hat, 0, cost_min
    low_x = [None] if low_x is None else low_x
    k_seq = [1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 21.0, 34.0][:PROFILE_MAX_STEPS]
    hit_bound = False
    for k in k_seq:
        v = x_hat[i] + direction * k * step
        if direction * (v - bound) >= 0:
            v, hit_bound = bound, True
        cost, x_prev = prof(i, v, x_prev)
        fits += 1
        if cost < low:
            low, low_x[0] = cost, x_prev
        zs.append(math.sqrt(max(2.0 * (cost - cost_min) / s2, 0.0)))
        vs.append(v)
        if path is not None:
            path.append((zs[-1], x_prev))
        if zs[-1] >= max(z_targets) or hit_bound:
            break
    # brackets wider than 2 steps (the walk jumped, or reached the bound): bisect them
    for zt in sorted(z_targets):
        for _ in range(6):
            za = np.maximum.accumulate(np.array(zs))
            if za[-1] < zt:
                break
            j = int(np.argmax(za >= zt))
            if abs(vs[j] - vs[j - 1]) <= 2.0 * step:
                break
            v = 0.5 * (vs[j - 1] + vs[j])
            cost, x_mid = prof(i, v, x_hat if j == 1 else x_prev)
            fits += 1
            if path is not None:
                path.append((math.sqrt(max(2.0 * (cost - cost_min) / s2, 0.0)), x_mid))
            low = min(low, cost)
            zs.insert(j, math.sqrt(max(2.0 * (cost - cost_min) / s2, 0.0)))
            vs.insert(j, v)
    zs, vs = np.maximum.accumulate(np.array(zs)), np.array(vs)   # z is non-decreasing outwards
    out = {}
    for zt in z_targets:
        if zs[-1] < zt:
            out[zt] = None                                     # not reached: open to the bound
        else:
            j = int(np.argmax(zs >= zt))
            z0, z1, v0, v1 = zs[j - 1], zs[j], vs[j - 1], vs[j]
            out[zt] = float(v1 if z1 == z0 else v0 + (v1 - v0) * (zt - z0) / (z1 - z0))
    return out, fits, low


def _half_width_limit(name, value):
    """Largest 68 % half-width of an identified parameter: NOT_IDENTIFIED_ALPHA_SE for alpha,
    NOT_IDENTIFIED_REL_SE x |value| for the others."""
    return NOT_IDENTIFIED_ALPHA_SE if name == "alpha" else NOT_IDENTIFIED_REL_SE * max(abs(float(value)), 1e-12)


def _profile_intervals(res, names, lo, hi, se, cov, weak, unpack, t, hstar, n_grid, cache, extrapolate,
                       intervals, notes):
    """Profile-likelihood intervals of PROFILE_PARAMS (in place in `intervals`).

    For parameter i fixed at v the others are re-optimised (scipy least_squares, warm
    started along the linearised conditional mean); the interval at level L is the set of
    v with (RSS(v) - RSS_min) / s**2 <= F(1, m - p; L), s**2 = RSS_min / (m - p).
    Every parameter's interval (T and h_end: the linearised one) is then checked against the
    paths of the other profiles: every point of a path at z <= z_L lies inside the profile
    interval of each parameter at level L, so an interval is widened to the range the paths
    reach (method "... widened to the profile path of beta") and a parameter whose widened
    half-width exceeds its not-identified limit is not identified (honest intervals: near alpha = 1
    a partial record fixes only two combinations of beta*, T and h_end).
    Returns ({name: not identified?}, profile function evaluations, better): better = the
    parameters of a point the profiles found with a cost lower than the fit's by more than
    RESTART_Z2 / 2 s**2, else None (then `fit` restarts from it, once).
    """
    m, p = t.size, len(names)
    s2 = 2.0 * res.cost / max(m - p, 1)
    z1 = math.sqrt(_f_threshold(LEVEL_1, m - p))
    z2 = math.sqrt(_f_threshold(LEVEL_2, m - p))
    nfev = [0]
    lo_a, hi_a = np.array(lo, float), np.array(hi, float)

    def prof(i, v, x_prev):
        free = [j for j in range(p) if j != i]
        slope = cov[:, i] / cov[i, i] if math.isfinite(cov[i, i]) and cov[i, i] > 0 else np.zeros(p)
        slope = np.where(np.isfinite(slope), slope, 0.0)
        start = x_prev + slope * (v - x_prev[i])
        full = np.array(x_prev, float)
        full[i] = v

        def residual(theta):
            full[free] = theta
            a, b, T_, h_ = unpack(full)
            return _predict(t, a, b, T_, h_, n_grid, cache, extrapolate) - hstar
        x0 = np.clip(start[free], lo_a[free], hi_a[free])
        x0 = np.where(np.isfinite(x0), x0, np.asarray(x_prev)[free])
        r = scipy.optimize.least_squares(residual, x0, bounds=(lo_a[free], hi_a[free]), method="trf",
                                         x_scale="jac", max_nfev=200)
        nfev[0] += r.nfev
        if weak.any():       # a near-flat valley: the warm start may end in a local minimum
            r2 = scipy.optimize.least_squares(residual, np.clip(res.x[free], lo_a[free], hi_a[free]),
                                              bounds=(lo_a[free], hi_a[free]), method="trf", x_scale="jac",
                                              max_nfev=200)
            nfev[0] += r2.nfev
            r = r2 if r2.cost < r.cost else r
        out = np.array(x_prev, float)
        out[free], out[i] = r.x, v
        return float(r.cost), out

    weak_profile = {}
    paths = {}
    lowest, lowest_x, found = res.cost, None, [None]
    for name in PROFILE_PARAMS:
        if name not in names:
            continue
        i = names.index(name)
        x_hat = res.x[i]
        if math.isfinite(se[i]) and se[i] > 0 and not weak[i]:
            step = float(se[i])
        else:
            step = 0.02 if name == "alpha" else 0.05 * max(abs(x_hat), 0.1)
        ends = {}
        for direction, bound in ((-1, lo[i]), (+1, hi[i])):
            if direction * (x_hat - bound) >= -1e-12 * max(1.0, abs(bound)):   # estimate at this bound
                ends[direction] = ({z1: float(bound), z2: float(bound)}, True)
                continue
            got, _, low = _profile_side(prof, i, res.x, res.cost, s2, step, bound, direction, (z1, z2),
                                        paths.setdefault(name, []), found)
            if low < lowest:
                lowest, lowest_x = low, found[0]
            ends[direction] = (got, False)
        (g_lo, _), (g_hi, _) = ends[-1], ends[+1]
        # a side still below the threshold after the walk: two far probes (at 1 and 3 x the
        # estimate's size away, inside the bounds) only to see where the others go along it
        for direction, (got, at_b) in ends.items():
            pts = paths.get(name, [])
            if at_b or got[z1] is not None or not pts:
                continue
            size = max(abs(float(x_hat)), 10.0 * step)
            for k in (1.0, 3.0):
                v = float(np.clip(x_hat + direction * k * size, lo[i], hi[i]))
                cost, x_far = prof(i, v, pts[-1][1])
                if cost < lowest:
                    lowest, lowest_x = cost, x_far
                pts.append((math.sqrt(max(2.0 * (cost - res.cost) / s2, 0.0)), x_far))
        lo1 = g_lo[z1] if g_lo[z1] is not None else None
        hi1 = g_hi[z1] if g_hi[z1] is not None else None
        at_lo = g_lo[z1] is not None and g_lo[z1] == lo[i]
        at_hi = g_hi[z1] is not None and g_hi[z1] == hi[i]
        # a side that never reached the threshold before the bound: the interval runs to the bound
        open_lo, open_hi = lo1 is None, hi1 is None
        lo1 = float(lo[i]) if open_lo else lo1
        hi1 = float(hi[i]) if open_hi else hi1
        lo2 = float(lo[i]) if g_lo[z2] is None else g_lo[z2]
        hi2 = float(hi[i]) if g_hi[z2] is None else g_hi[z2]
        half = 0.5 * (hi1 - lo1)
        limit = _half_width_limit(name, x_hat)
        wide = not half <= limit or (open_lo and open_hi)
        if name == "beta" and x_hat <= 0:
            wide = not half <= NOT_IDENTIFIED_REL_SE * max(hi1, 1e-12) and open_hi
        weak_profile[name] = bool(wide)
        method = "profile-likelihood"
        if open_lo or open_hi or at_lo or at_hi:
            method += " (reaches the bound " + ", ".join(
                f"{v:g}" for v, f in ((lo[i], open_lo or at_lo), (hi[i], open_hi or at_hi)) if f) + ")"
        if wide:
            method = "not identified (" + method + ")"
        intervals[name] = {"lo": float(lo1), "hi": float(hi1), "lo2": float(lo2), "hi2": float(hi2),
                           "level": LEVEL_1, "level2": LEVEL_2, "method": method,
                           "kind": "not identified" if wide else "profile", "widened_by": (),
                           "linearised_se": float(se[i])}
    for j, name in enumerate(names):             # every parameter: the range the other profiles' paths reach
        if weak[j] or name not in intervals or intervals[name].get("lo") is None or weak_profile.get(name):
            continue
        iv, widened_by = intervals[name], []
        for level_lo, level_hi, z in (("lo", "hi", z1), ("lo2", "hi2", z2)):
            for by, pts in paths.items():
                if by == name:
                    continue
                vals = [float(x[j]) for zp, x in pts if zp <= z]
                if vals and (min(vals) < iv[level_lo] or max(vals) > iv[level_hi]):
                    iv[level_lo], iv[level_hi] = min(iv[level_lo], min(vals)), max(iv[level_hi], max(vals))
                    widened_by.append(by)
        if widened_by:
            iv["widened_by"] = tuple(dict.fromkeys(widened_by))
            iv["method"] = f"{iv['method']}, widened to the profile path of {', '.join(iv['widened_by'])}"
            half = 0.5 * (iv["hi"] - iv["lo"])
            if not half <= _half_width_limit(name, res.x[j]):
                weak_profile[name] = True
                iv["method"] = f"not identified ({iv['method']})"
                iv["kind"] = "not identified"
    # a parameter tied to a not-identified one follows it along its flat valley: its interval
    # is widened by the linearised slope over that parameter's interval (capped at +-its size)
    wide_by_profile = [by for by in PROFILE_PARAMS if weak_profile.get(by)]
    for j, name in enumerate(names):
        if name in PROFILE_PARAMS or weak[j] or weak_profile.get(name) \
                or intervals.get(name, {}).get("lo") is None or not math.isfinite(cov[j, j]):
            continue
        iv, along = intervals[name], False
        for by in wide_by_profile:
            i = names.index(by)
            if not (math.isfinite(cov[i, i]) and cov[i, i] > 0) or intervals[by].get("lo") is None:
                continue
            size = max(abs(float(res.x[i])), float(se[i]))
            ends = [max(intervals[by]["lo"], res.x[i] - size), min(intervals[by]["hi"], res.x[i] + size)]
            moved = [float(np.clip(res.x[j] + cov[j, i] / cov[i, i] * (e - res.x[i]), lo[j], hi[j]))
                     for e in ends]
            if min(moved) < iv["lo"] or max(moved) > iv["hi"]:
                for a_, b_ in (("lo", "hi"), ("lo2", "hi2")):
                    iv[a_], iv[b_] = min(iv[a_], min(moved)), max(iv[b_], max(moved))
                iv["method"] += f", widened along {by} (not identified) by the linearised slope"
                iv["widened_by"] = tuple(dict.fromkeys(iv["widened_by"] + (by,)))
                along = True
        half = 0.5 * (iv["hi"] - iv["lo"])
        if along and not half <= _half_width_limit(name, res.x[j]):
            weak_profile[name] = True
            iv["method"] = f"not identified ({iv['method']})"
            iv["kind"] = "not identified"
    better = lowest_x if 2.0 * (res.cost - lowest) / s2 > RESTART_Z2 else None
    return weak_profile, nfev[0], better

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
    like N^-0.4 at alpha 0.2 and like N^-1 above 0.5)."""
    return 256 if alpha >= 0.6 else (512 if alpha >= 0.35 else 1024)


def fit(t, hstar, *, alpha0=None, beta0=None, T=None, h_end=None, partial=False,
        convention="sect4", N=None, h_bed=None, profile=True):
    """Fit h*(t) (height loss h_bed - h(t), eq. 8 and 15) by bounded least squares.

    t : sample times (s), strictly increasing, >= 0. hstar : height loss at t (any unit).
    alpha0, beta0 : starting values (default: a grid, see below).
    T : total emptying time (s); None -> fitted. h_end : final loss h*(T) = h_bed; None -> fitted.
    partial : True when the record stops before the silo is empty (then T >= t[-1]);
        False: the silo empties within the record (T <= t[-1], a flat tail after T is fine).
    convention : "sect4" (beta = lam**(1-alpha), default) or "sect3" (beta = lam**alpha).
    N : None (default): the model is the scheme extrapolated to N -> inf by Richardson from
        grids N, 2N, 4N, base N = 256 (alpha >= 0.6), 512 (>= 0.35), 1024 (below), doubled
        (up to MAX_GRID) until the estimated grid error of every parameter is below
        GRID_ERROR_SE x its standard error. An integer N: the plain scheme on N intervals
        (biased low in alpha; no refinement).
    h_bed : loss of an empty silo (default: h_end when fixed); with it an arrested record
        (`arrest_check`) is recognised: arrested=True, success=False.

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
        return FitResult(alpha, beta, math.inf, math.inf, None, None, convention, T_, h_, None, None,
                         rmse, False, f"fit failed: {err}", t.size, N or _N_START, nfev, partial,
                         param_names=tuple(names), arrested=arrested, status="failed",
                         notes=(f"fit failed: {err}",))

    notes_before = list(notes)
    for restart in range(2):                   # a second pass only after a restart from the profile
        se, cov, weak, at_bound = _identification(prob, res, notes)
        intervals = _linearised_intervals(prob, res, se, weak, at_bound)
        better = None
        if profile:
            weak_profile, n_prof, better = _profile_intervals(res, names, lo, hi, se, cov, weak, prob.unpack, t,
                                                              hstar, n_grid, prob.cache, auto_N, intervals, notes)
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
    not_identified = tuple(nm for i, nm in enumerate(names) if weak[i])
    alpha, beta, T_, h_ = prob.unpack(res.x)

    if names[0] == "alpha" and not weak[0]:
        _alpha_at_bound(res, se, intervals, profile, t.size, len(names))
    if not_identified:
        notes.append(f"not identified from these data (near-collinear Jacobian, se or profile interval "
                     f"too wide): {', '.join(not_identified)}")
    if "alpha" not in not_identified and se[0] > POORLY_DETERMINED_ALPHA_SE:
        notes.append(f"alpha poorly determined (standard error {se[0]:.3g} > {POORLY_DETERMINED_ALPHA_SE})")
    lam, lam_se = _lam_and_se(alpha, beta, cov, convention, notes)
    if arrested:
        notes.insert(0, arrest_note)
    # usable at a bound: alpha = 1 (mass flow), beta = 0, and T = t[-1] of a complete record
    # (the record ends as the silo empties, like the DEM records); T at t_half or 20 t[-1] is not
    usable_bound = {"alpha", "beta"}
    if "T" in at_bound and not partial and res.x[names.index("T")] >= T_hi - 1e-9 * T_hi:
        usable_bound.add("T")
    success = (bool(res.status > 0) and bool(np.all(np.isfinite(res.x))) and not arrested
               and not (set(at_bound) - usable_bound) and "alpha" not in not_identified)
    if not success and not arrested and res.status > 0:
        notes.insert(0, "estimate not usable")
    status = "ok" if success else ("arrested" if arrested else ("not usable" if res.status > 0 else "failed"))
    T_se = float(se[names.index("T")]) if "T" in names else None
    h_se = float(se[names.index("h_end")]) if "h_end" in names else None
    message = "; ".join([res.message] + notes)
    return FitResult(alpha=float(alpha), beta=float(beta), alpha_se=float(se[0]), beta_se=float(se[1]),
                     lam=lam, lam_se=lam_se, convention=convention, T=float(T_), h_end=float(h_),
                     T_se=T_se, h_end_se=h_se, rmse=float(np.sqrt(np.mean(res.fun ** 2))),
                     success=success, message=message, n_points=int(t.size), N=int(n_grid),
                     nfev=int(nfev), partial=partial, param_names=tuple(names), at_bound=tuple(at_bound),
                     not_identified=not_identified, intervals=intervals, arrested=arrested, grid=grid,
                     grid_error=grid_error, bounds={nm: tuple(float(v) if math.isfinite(v) else None for v in (lo[i], hi[i]))
                             for i, nm in enumerate(names)},
                     status=status, notes=tuple(notes), _cov=cov, _jac=res.jac)


class _Problem:
    """The least-squares problem of one fit: data (t in s, hstar), the fitted parameter
    names in the order alpha, beta[, T][, h_end], their bounds, and the model cache."""

    def __init__(self, t, hstar, T_fixed, h_end_fixed, T_lo, T_hi):
        self.t, self.hstar, self.T_fixed, self.h_end_fixed = t, hstar, T_fixed, h_end_fixed
        self.names = ["alpha", "beta"] + (["T"] if T_fixed is None else []) + (["h_end"] if h_end_fixed is None else [])
        self.lo = [ALPHA_MIN, 0.0] + ([T_lo] if T_fixed is None else []) + ([-np.inf] if h_end_fixed is None else [])
        self.hi = [1.0, BETA_MAX] + ([T_hi] if T_fixed is None else []) + ([np.inf] if h_end_fixed is None else [])
        self.cache = {}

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

    def local(self, x0, n_grid, extrapolate, max_nfev=400):
        """Bounded least squares (scipy trf) from x0 with the model on grid n_grid."""
        t, hstar, cache = self.t, self.hstar, self.cache

        def residual(theta):
            a, b, T_, h_ = self.unpack(theta)
            return _predict(t, a, b, T_, h_, n_grid, cache, extrapolate) - hstar
        return scipy.optimize.least_squares(residual, np.clip(x0, self.lo, self.hi), bounds=(self.lo, self.hi),
                                            method="trf", x_scale="jac", max_nfev=max_nfev)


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
            grid, u = _unit_model(a, b, _N_START, prob.cache, False)
            shapes = np.interp(t_star, grid, u)
            if h_end_fixed is not None:
                h_s = np.full(T_grid.size, h_end_fixed)
            else:                                  # h_end by linear projection, per T
                h_s = (shapes @ hstar) / np.maximum(np.einsum("ij,ij->i", shapes, shapes), 1e-300)
            sse = np.einsum("ij,ij->i", h_s[:, None] * shapes - hstar, h_s[:, None] * shapes - hstar)
            starts += [(float(sse[k]), a, b, float(T_grid[k]), float(h_s[k])) for k in range(T_grid.size)]
    starts.sort(key=lambda q: q[0])
    chosen = [starts[0]]
    if T_fixed is None:                       # the best start in each quarter of the T range
        edges = np.linspace(T_grid[0], T_grid[-1], 5) if not partial else np.geomspace(T_grid[0], T_grid[-1], 5)
        for q in range(4):
            inside = [st for st in starts if edges[q] <= st[3] <= edges[q + 1]]
            if inside and inside[0] is not chosen[0]:
                chosen.append(inside[0])
    return starts, chosen


def _best_local_fit(prob, chosen):
    """(lowest-cost local fit from the chosen starts on the coarse plain grid, evaluations)."""
    best, nfev = None, 0
    for st in chosen:
        r = prob.local(prob.pack(*st[1:]), _N_START, False)
        nfev += r.nfev
        if best is None or r.cost < best.cost:
            best = r
    return best, nfev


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


def _identification(prob, res, notes):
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
