"""The least-squares problem of one fit and its local optimisers.

The model h*(t) = h_end u(t/T; alpha, beta*) (eq. 8, 15 on t* = t/T) is separable: h_end enters
linearly (projected out) and T only through the interpolation at t/T (`_best_T`, Gauss-Newton on
the interpolant), so scipy's trf works on (alpha, beta*) only (`_Problem.local`); a profile's
one free parameter is fitted by secant Gauss-Newton (`_secant_min`). `_standard_errors` gives the
linearised standard errors and the parameters the data do not determine.
"""
import math

import numpy as np
import scipy.optimize

from .model import _hermite, _predict, _unit_curve

#: upper bound of the fitted beta* (dimensionless); far beyond the paper's values
BETA_MAX = 1e4
#: lower bound of the fitted alpha (the scheme allows any alpha > 0)
ALPHA_MIN = 1e-3
#: singular value of the column-scaled Jacobian below this x the largest: not identified
COLLINEAR_RTOL = 1e-6
#: scipy least_squares gtol of every local fit: far below the default 1e-8, which stops trf at the
#: start in a flat valley (x_scale="jac" scales the gradient there to nothing) before the cost is
#: converged; ftol and xtol end the fits instead
GTOL = 1e-15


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
        resolved = T_RESOLVED if fixed else 0.0               # a profile's inner fit: `_best_T`
        out = _LSQ()

        def residual(theta):
            full[idx] = theta
            curve = _unit_curve(full[0], full[1], n_grid, self.cache, extrapolate)
            if k_T is not None:
                full[k_T] = _best_T(curve, self.t, y, self.h_end_fixed, lo[k_T], hi[k_T], T_start,
                                    resolved=resolved)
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


#: a profile's inner fits end `_best_T` at a Gauss-Newton trial of T within this relative distance
#: that raises the cost: the rise is rounding (the cost resolves T no better), and quartering the
#: step again and again only repeats it (the other fits keep quartering, as before)
T_RESOLVED = 1e-9


def _best_T(curve, t, y, h_fixed, T_lo, T_hi, T0, max_iter=40, resolved=0.0):
    """T (s) minimising |h u(t/T) - y|**2 for the unit model (`curve` of `_unit_curve`, `_hermite`;
    h = h_fixed, or projected when None): damped
    Gauss-Newton in (T, h) from T0 with du/dT = -(t/T**2) u'(t/T) for t < T, within [T_lo, T_hi].
    resolved: a rejected trial within this relative distance of T ends the search (0: never)."""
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
            if abs(T_new - T_) <= resolved * T_:    # a rise at the rounding level of the cost: converged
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
