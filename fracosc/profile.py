"""Profile-likelihood intervals of alpha and beta* (eq. 8 fits).

For a parameter fixed at v the others are re-optimised; z(v) = sqrt(2 (cost(v) - cost_min) / s**2)
is the signed root of the likelihood ratio, and the interval at level L is {v: z(v)**2 <= F(1, m - p; L)}.
Each end is a bracketed root of z(v) = z_L (Brent's method), checked for conditioning
under a 1e-12 change of the data and a 10x looser inner tolerance.
"""
import math

import numpy as np
import scipy.optimize
import scipy.stats

#: levels of the reported intervals: about +-1 se ("lo", "hi") and about +-2 se ("lo2", "hi2")
LEVEL_1, LEVEL_2 = 0.6827, 0.9545
#: parameters that get profile-likelihood intervals (when fitted)
PROFILE_PARAMS = ("alpha", "beta")
#: the fit restarts from a point its profiles found when that lowers 2 cost / s**2 by more than
#: this (1 = one standard error of a parameter; less is a flat valley, not a better minimum)
RESTART_Z2 = 1.0
#: a parameter whose se exceeds this fraction of its value (alpha: this absolute se) is not identified
NOT_IDENTIFIED_REL_SE = 0.5
NOT_IDENTIFIED_ALPHA_SE = 0.2
#: scipy least_squares ftol = xtol of the profile's inner fits
PROFILE_TOL = 1e-6
#: a root of the profile is accepted when |z(v) - target| is below this (z in units of a se)
Z_TOL = 2e-3
#: a profile side is near-linear when its probes at z_1 and z_2 linearised se give z within this
#: fraction of z_1 and z_2; its ends then come from the quadratic through the probes
NEAR_LINEAR = 0.05
#: largest number of evaluations of one root (Brent's method); a root not within Z_TOL (or its
#: bracket below xtol) by then is not reported: that side of the interval is open
ROOT_MAX_EVALS = 8
#: an interval endpoint whose estimated move under a 10x looser inner tolerance, a cold start or a
#: 1e-12 relative change of the data exceeds this fraction of the interval's width is not reported:
#: that side of the interval is open (one-sided) and the method says why
ENDPOINT_STABILITY = 0.01
#: the reason of an end whose root did not converge
_UNCONVERGED = f"unconverged, |z - z_L| > {Z_TOL:g} after {ROOT_MAX_EVALS} evaluations"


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
        self.prob, self.res, self.i, self.cov, self.s2 = prob, res, i, cov, s2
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

    def root(self, zt, a, za, b, zb, xtol, vtol=0.0):
        """v in the bracket [a, b] (z(a) < zt <= z(b)) where z(v) = zt: Brent's method (scipy brentq;
        the bracket's known ends not re-evaluated), stopped at |z - zt| <= Z_TOL, at |z - zt| / |dz/dv|
        <= vtol (v's units: where the profile is steeper than its linearisation, e.g. next to a wall
        of z) or at a bracket below xtol, within ROOT_MAX_EVALS evaluations. Returns (v, dz/dv between
        the nearest evaluations on either side of zt, converged?); unconverged: v is the evaluation
        nearest zt."""
        seen = {a: za - zt, b: zb - zt}

        def f(v):
            v = float(v)
            if v in seen:
                return seen[v]
            if len(seen) - 2 >= ROOT_MAX_EVALS:
                raise _RootStop(v, False)
            fv = self.evaluate(v)[0] - zt
            seen[v] = fv
            if abs(fv) <= Z_TOL or abs(fv) <= vtol * abs(_secant_slope(seen, v)):
                raise _RootStop(v, True)
            return fv

        try:
            v, r = scipy.optimize.brentq(f, a, b, xtol=xtol, maxiter=4 * ROOT_MAX_EVALS, full_output=True,
                                         disp=False)
            v, converged = float(v), bool(r.converged)
        except _RootStop as stop:
            v, converged = stop.v, stop.converged
            if not converged:               # the budget ran out: the last evaluation stands for v
                v = max((q for q in seen if q not in (a, b)), key=lambda q: -abs(seen[q]), default=v)
        return v, _secant_slope(seen, v), converged


def _secant_slope(seen, v):
    """dz/dv between the evaluations {v: z - zt} of `seen` nearest to v on either side of zt."""
    qa = min((q for q in seen if seen[q] < 0), key=lambda q: abs(q - v))
    qb = min((q for q in seen if seen[q] >= 0), key=lambda q: abs(q - v))
    return (seen[qb] - seen[qa]) / (qb - qa) if qb != qa else math.inf


class _RootStop(Exception):
    """Raised inside brentq's function to stop it: at v, converged (|z - zt| <= Z_TOL) or not (budget)."""

    def __init__(self, v, converged):
        super().__init__(v)
        self.v, self.converged = float(v), converged


class _Levels:
    """The thresholds of one fit's profiles: s2 = 2 cost_min / (m - p), z1 and z2 the roots of the
    F(1, m - p) quantiles at LEVEL_1 and LEVEL_2 (in units of a standard error)."""

    def __init__(self, prob, res):
        m, p = prob.t.size, len(prob.names)
        self.s2 = 2.0 * res.cost / max(m - p, 1)
        self.z1 = math.sqrt(_f_threshold(LEVEL_1, m - p))
        self.z2 = math.sqrt(_f_threshold(LEVEL_2, m - p))


def _profile_intervals(prob, res, se, cov, weak, n_grid, extrapolate, intervals, partial, modes=()):
    """Profile-likelihood intervals of PROFILE_PARAMS (in place in `intervals`).

    For parameter i fixed at v the others are re-optimised (h_end by projection); the interval
    at level L is the set of v with z(v)**2 = (RSS(v) - RSS_min) / s**2 <= F(1, m - p; L),
    s**2 = RSS_min / (m - p). Each end is a root of z(v) = z_L, bracketed by probes at
    z_L linearised se (then outwards, `_walk_side`) and found by Brent's method (`_Profile.root`);
    an end not found within ROOT_MAX_EVALS evaluations is open (one-sided).
    A side where z stays below z_1 for twice the not-identified limit (`_half_width_limit`) is
    open; such a parameter is not identified. Conditioning of each end: `_drop_ill_conditioned`.
    Every parameter's interval is then checked against the profile points (`_widen_along_profiles`).
    Returns ({name: not identified?}, evaluations, better): better = the parameters of a point
    with a cost lower than the fit's by more than RESTART_Z2 / 2 s**2, else None.
    """
    lv = _Levels(prob, res)
    weak_profile, profiles, nfev = {}, {}, 0
    for name in PROFILE_PARAMS:
        if name not in prob.names:
            continue
        i = prob.names.index(name)
        pr = _Profile(prob, res, i, cov, lv.s2, n_grid, extrapolate)
        profiles[name] = pr
        intervals[name], weak_profile[name] = _profile_interval(pr, name, float(se[i]), weak, lv, partial, modes)
        nfev += pr.nfev
    _widen_along_profiles(prob, res, weak, intervals, weak_profile, profiles, lv)
    lowest = min(((c, x) for pr in profiles.values() for _, _, x, c in pr.points), key=lambda q: q[0],
                 default=(res.cost, None))
    better = lowest[1] if 2.0 * (res.cost - lowest[0]) / lv.s2 > RESTART_Z2 else None
    return weak_profile, nfev, better


def _profile_interval(pr, name, se_i, weak, lv, partial, modes):
    """(interval dict, not identified?) of one parameter from its profile `pr`: both sides walked
    from the estimate, the hull with the parts around the other local minima, ill-conditioned ends
    dropped, and the method in words."""
    prob, res, i = pr.prob, pr.res, pr.i
    z1, z2 = lv.z1, lv.z2
    x_hat = float(res.x[i])
    limit = _half_width_limit(name, x_hat)
    if name == "beta" and x_hat <= 0:
        limit = NOT_IDENTIFIED_REL_SE * max(se_i if math.isfinite(se_i) else 0.0, 0.1)
    step = se_i if math.isfinite(se_i) and se_i > 0 and not weak[i] else 0.5 * limit
    bound_of = {-1: float(prob.lo[i]), +1: float(prob.hi[i])}
    ends, why = {}, {}
    for direction in (-1, +1):
        ends[direction], w = _walk_side(pr, x_hat, 0.0, direction, bound_of[direction], lv, step, limit)
        if w is not None:
            why[direction] = w
    hull, open_ends = _mode_hulls(pr, modes, lv, step, limit, bound_of)
    flagged = _drop_ill_conditioned(pr, ends, lv, partial, weak, bound_of)
    for key, reason in open_ends.items():
        flagged.setdefault(key, reason)
    val = {(d, zt): (bound_of[d] if ends[d][zt] is None else float(ends[d][zt])) for d in (-1, 1) for zt in (z1, z2)}
    for (d, zt), vs in hull.items():          # the hull with the other modes' parts
        if vs:
            val[(d, zt)] = min([val[(d, zt)]] + vs) if d < 0 else max([val[(d, zt)]] + vs)
    lo1, hi1, lo2, hi2 = val[(-1, z1)], val[(+1, z1)], val[(-1, z2)], val[(+1, z2)]
    wide = (0.5 * (hi1 - lo1) > limit) or any(why.get(d) == "far" and ends[d][z1] is None for d in (-1, 1))
    method = _profile_method(ends, why, flagged, bool(hull), len(modes), bound_of, z1)
    if wide:
        method = "not identified (" + method + ")"
    interval = {"lo": lo1, "hi": hi1, "lo2": min(lo2, lo1), "hi2": max(hi2, hi1), "level": LEVEL_1,
                "level2": LEVEL_2, "method": method, "kind": "not identified" if wide else "profile",
                "widened_by": (), "linearised_se": se_i,
                "one_sided": tuple(sorted({"lower" if d < 0 else "upper" for (d, _) in flagged}))}
    return interval, bool(wide)


def one_sided_note(name, interval):
    """The fit's note on the ends of `name`'s profile interval that are not reported (one-sided), or None."""
    sides = interval.get("one_sided") or ()
    method = interval.get("method", "")
    if not sides or "(one-sided: " not in method:
        return None
    reason = method.split("(one-sided: ", 1)[1].split(")", 1)[0]
    return f"{name} interval one-sided, its {' and '.join(sides)} end not reported: {reason}"


def _probe_outwards(pr, x_hat, z0, direction, bound, lv, step, limit):
    """Probes [(v, z)] of one side from (x_hat, z0): at z_1 and z_2 step, then along the last two
    probes' secant towards 1.1 z_2, until z >= z_2, the bound, 4 x the limit, or z < z_1 beyond
    twice the limit."""
    z1, z2 = lv.z1, lv.z2
    probes, d = [], z1 * step
    while True:
        v = x_hat + direction * d
        hit = direction * (v - bound) >= 0
        v = bound if hit else v
        z = pr.evaluate(v)[0]
        probes.append((v, z))
        if z >= z2 or hit or abs(v - x_hat) >= 4.0 * limit or (z < z1 and abs(v - x_hat) >= 2.0 * limit):
            return probes
        if d < z2 * step:
            d = z2 * step
        else:                          # towards z_2 x 1.1 along the last two probes' secant
            (v_a, z_a), (v_b, z_b) = ([(x_hat, z0)] + probes)[-2:]
            grow = (1.1 * z2 - z_b) / (z_b - z_a) if z_b > z_a else 1.0
            d = abs(v_b - x_hat) + min(max(grow, 0.2), 3.0) * abs(v_b - v_a)


def _walk_side(pr, x_hat, z0, direction, bound, lv, step, limit):
    """({z_L: (end, dz/dv, near-linear, converged) | bound | None}, why) of one side of the profile from
    (x_hat, z0) outwards; None: not reached (why "hit" the bound or "far"), why "at": the estimate
    sits at this bound."""
    z1, z2 = lv.z1, lv.z2
    got, why = {z1: None, z2: None}, None
    if direction * (x_hat - bound) >= -1e-12 * max(1.0, abs(bound)):     # the estimate sits at this bound
        return {z1: bound, z2: bound}, "at"
    probes = _probe_outwards(pr, x_hat, z0, direction, bound, lv, step, limit)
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
            why = "hit" if abs(chain[-1][0] - bound) <= 1e-12 * max(1.0, abs(bound)) else "far"
            continue
        if linear:
            got[zt] = _quadratic_end(chain[:3], zt)
            continue
        (va, za), (vb, zb) = chain[k - 1], chain[k]
        v, slope, converged = pr.root(zt, va, za, vb, zb, xtol=1e-4 * step, vtol=Z_TOL * step)
        got[zt] = (v, slope, False, converged)
    return got, why


def _quadratic_end(chain, zt):
    """(v, dz/dv, True, True): v where the quadratic in z through the three (v, z) of `chain` reaches zt
    (inverse Lagrange interpolation)."""
    (za, va), (zb, vb), (zc, vc) = [(q[1], q[0]) for q in chain]
    v = (va * (zt - zb) * (zt - zc) / ((za - zb) * (za - zc))
         + vb * (zt - za) * (zt - zc) / ((zb - za) * (zb - zc))
         + vc * (zt - za) * (zt - zb) / ((zc - za) * (zc - zb)))
    return float(v), (zc - za) / (vc - va), True, True


def _mode_hulls(pr, modes, lv, step, limit, bound_of):
    """({(direction, z_L): [ends]}, {(direction, z_L): reason}) of the parts of {v: z(v) <= z_L} around
    the other local minima within the 95 % threshold (the multi-start's other modes: (x, cost, grid N));
    an end whose root did not converge is the bound (and its reason is returned); their profile points
    join `pr`."""
    res, i, z1, z2 = pr.res, pr.i, lv.z1, lv.z2
    hull, open_ends = {}, {}
    for x_m, cost_m, n_m in modes:
        z0 = math.sqrt(max(2.0 * (cost_m - res.cost) / lv.s2, 0.0))
        if z0 >= z2:
            continue
        pm = _Profile(pr.prob, res, i, pr.cov, lv.s2, n_m, pr.extrapolate, centre=(x_m, cost_m))
        for direction in (-1, +1):
            got, _ = _walk_side(pm, float(x_m[i]), z0, direction, bound_of[direction], lv, step, limit)
            for zt in (z1, z2):
                if zt <= z0:
                    continue
                g = got[zt]
                if isinstance(g, tuple) and not g[3]:
                    open_ends[(direction, zt)] = _UNCONVERGED + ", around another local minimum"
                    g = None
                v = bound_of[direction] if g is None else (g[0] if isinstance(g, tuple) else g)
                hull.setdefault((direction, zt), []).append(float(v))
        pr.points += pm.points[1:]
        pr.nfev += pm.nfev
    return hull, open_ends


def _drop_ill_conditioned(pr, ends, lv, partial, weak, bound_of):
    """Conditioning of every end found (ENDPOINT_STABILITY), in place in `ends` (an end becomes its
    value, or None when dropped): an end whose root did not converge is dropped; on partial records,
    where the profile is not near-linear or another parameter is not identified, z is recomputed at
    the end (`_Profile.recheck`); its change over the profile's slope is the end's move. Returns
    {(direction, z_L): reason} of the dropped ends."""
    flagged = {}
    for zt in (lv.z1, lv.z2):
        got = [ends[d][zt] for d in (-1, +1)]
        vals = [g if not isinstance(g, tuple) else (g[0] if g[3] else None) for g in got]
        width = ((vals[1] if vals[1] is not None else bound_of[+1]) - (vals[0] if vals[0] is not None else bound_of[-1]))
        for d, g in zip((-1, +1), got):
            if not isinstance(g, tuple):
                continue
            v, slope, linear, converged = g
            if not converged:
                flagged[(d, zt)] = _UNCONVERGED
                ends[d][zt] = None
                continue
            move = 0.0
            if partial or not linear or weak.any():
                move = abs(pr.recheck(v) - zt) / max(abs(slope), 1e-300)
            if not (math.isfinite(width) and move <= ENDPOINT_STABILITY * width):
                mv = move / width if width > 0 and math.isfinite(width) else math.inf
                flagged[(d, zt)] = (f"ill-conditioned, it moves {mv:.2g} of the width under a 1e-12 change of the "
                                    f"data and a 10x looser tolerance")
                ends[d][zt] = None
            else:
                ends[d][zt] = v
    return flagged


def _profile_method(ends, why, flagged, hull, n_modes, bound_of, z1):
    """The `method` text of a profile interval: the bounds it reaches, flat sides, the ends dropped
    as ill-conditioned and the hull with other local minima."""
    method = "profile-likelihood"
    reached = [f"{bound_of[d]:g}" for d in (-1, 1) if ends[d][z1] is None and why.get(d) in ("at", "hit")]
    if reached:
        method += " (reaches the bound " + ", ".join(reached) + ")"
    far = [("below" if d < 0 else "above") for d in (-1, 1) if why.get(d) == "far" and ends[d][z1] is None]
    if far:
        method += f" (flat {' and '.join(far)}: z < {z1:.2f} beyond twice the identification limit)"
    if flagged:
        method += " (one-sided: " + "; ".join(
            f"the {'lower' if d < 0 else 'upper'} {100 * (LEVEL_1 if zt == z1 else LEVEL_2):.0f} % end is {reason}, open to the bound "
            f"{bound_of[d]:g}" for (d, zt), reason in flagged.items()) + ")"
    if hull:
        method += f" (hull with {n_modes} other local minim{'um' if n_modes == 1 else 'a'} within the threshold)"
    return method


def _widen_along_profiles(prob, res, weak, intervals, weak_profile, profiles, lv):
    """Every interval widened to the range of the profile points at z <= z_L of the other
    parameters' profiles (they lie inside it), in place; one widened beyond its identification
    limit becomes not identified."""
    for j, name in enumerate(prob.names):
        iv = intervals.get(name)
        if weak[j] or iv is None or iv.get("lo") is None or weak_profile.get(name):
            continue
        widened_by = []
        for level_lo, level_hi, z in (("lo", "hi", lv.z1), ("lo2", "hi2", lv.z2)):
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
