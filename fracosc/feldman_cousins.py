"""alpha near its bound 1: the Feldman-Cousins interval of a Gaussian mean below a bound
(likelihood-ratio ordering, Neyman construction), in units of the linearised se of alpha."""
import math

import scipy.optimize
import scipy.special

from .problem import ALPHA_MIN
from .profile import LEVEL_1, LEVEL_2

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
