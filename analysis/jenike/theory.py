"""Jenike's flow properties from virtual shear tests, and his critical outlet b_crit.

A yield locus (Jenike / ring shear procedure, ASTM D6128; yade_scripts/shear_box.py
--preshear-kg) is the pre-shear point (sigma_pre, tau_pre) at steady flow under the
consolidation load and >= 3 failure points (sigma_i, tau_i) at lower normal stresses. From it
(stresses in Pa, angles in deg):

* the yield locus, the straight line tau = c + mu sigma through the failure points (least
  squares), phi_i = atan(mu);
* the steady-state Mohr circle: through the pre-shear point and tangent to the yield locus
  (centre p, radius R = (p + c/mu) sin(phi_i); of the two such circles the one whose tangent point
  lies at or left of the pre-shear point, where the yield locus ends), with the
  major consolidation stress sigma_1 = p + R and the effective angle of internal friction
  sin(delta) = R / p (the line through the origin tangent to that circle);
* the unconfined yield strength sigma_c = 2 c cos(phi_i) / (1 - sin(phi_i)) (the circle through the
  origin tangent to the yield locus).

The flow function is the line sigma_c = sigma_c0 + a sigma_1 through the loci of one material
(weighted least squares on sigma_c's standard errors). Jenike's critical outlet is where the stress
in a stable arch, sigma_cs = gamma b / H(theta) (H = 1, as analysis.silo_theory reproduces Table 1),
meets the strength the outlet's consolidation sigma_1(b) (Enstad's radial field,
silo_theory.sigma1_outlet_enstad) gives: analysis.silo_theory.b_crit_lines.

Uncertainties: the residual variance of the yield-locus fits is pooled over the loci of one
material (each locus alone has 1 degree of freedom), and propagated by Monte Carlo (fixed seed)
through the Mohr construction; b_crit's interval by Monte Carlo over the flow-function fit and
delta. A steady-state point above its fitted yield locus (scatter) is put on the locus (`mohr`).
"""
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.stats
from ..core import silo_theory

MC_DRAWS = 4000      # Monte Carlo draws of the uncertainty propagation
MC_SEED = 20261217   # fixed: the same records give the same numbers


@dataclass(frozen=True)
class YieldLocus:
    """One consolidation: pre-shear point (sigma_pre, tau_pre, tau_pre_se, Pa) and the failure points
    (sigma, tau: sequences in Pa, sigma < sigma_pre)."""
    sigma_pre: float
    tau_pre: float
    sigma: tuple
    tau: tuple
    tau_pre_se: float = 0.0
    label: str = ""

    def __post_init__(self):
        s, t = np.asarray(self.sigma, float), np.asarray(self.tau, float)
        if s.shape != t.shape or s.ndim != 1 or s.size < 3:
            raise ValueError(f"yield locus {self.label!r}: need >= 3 failure points (sigma, tau) of equal length; "
                             f"got {s.size} and {t.size}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(t)) and math.isfinite(self.sigma_pre)
                and math.isfinite(self.tau_pre)):
            raise ValueError(f"yield locus {self.label!r}: stresses must be finite")
        if np.ptp(s) <= 0:
            raise ValueError(f"yield locus {self.label!r}: the failure points need different normal stresses")
        if not np.all(s < self.sigma_pre):
            raise ValueError(f"yield locus {self.label!r}: every failure point needs sigma < sigma_pre = "
                             f"{self.sigma_pre:.6g} Pa")


def line_fit(sigma, tau):
    """Least-squares line tau = c + mu sigma: (c Pa, mu, residual sum of squares Pa^2, the matrix
    (X^T X)^-1 whose product with the residual variance is the covariance of (c, mu))."""
    X = np.column_stack([np.ones(len(sigma)), np.asarray(sigma, float)])
    coef, *_ = np.linalg.lstsq(X, np.asarray(tau, float), rcond=None)
    resid = np.asarray(tau, float) - X @ coef
    return float(coef[0]), float(coef[1]), float(resid @ resid), np.linalg.inv(X.T @ X)


def mohr(c, mu, sigma_pre, tau_pre):
    """Jenike's construction on one yield locus tau = c + mu sigma and its pre-shear point (Pa):
    {sigma_1, sigma_2, sigma_c, delta_deg, phi_i_deg, c, on_locus}, or None when mu <= 0.
    Steady flow is a failure state, so its point cannot lie above the locus (the envelope of failure
    states): a measured point above the fitted locus (scatter) is put on it, at sigma_pre
    (on_locus True; the circle is then the one tangent there)."""
    if not mu > 0:
        return None
    on_locus = tau_pre >= c + mu * sigma_pre
    if on_locus:
        tau_pre = c + mu * sigma_pre
    phi = math.atan(mu)
    sin_p, cos_p = math.sin(phi), math.cos(phi)
    # (sigma_pre - p)^2 + tau_pre^2 = R^2, R = (mu p + c) cos(phi): a quadratic in the centre p
    qa = cos_p ** 2
    qb = -2.0 * (sigma_pre + c * sin_p * cos_p)
    qc = sigma_pre ** 2 + tau_pre ** 2 - (c * cos_p) ** 2
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0 and disc > -1e-12 * qb * qb:       # a point on the locus: a double root, rounded below 0
        disc = 0.0
    if disc < 0:
        return None
    p = (-qb - math.sqrt(disc)) / (2.0 * qa)          # the circle tangent at or left of the pre-shear point
    R = (mu * p + c) * cos_p
    if not (R > 0 and p > 0 and R < p):
        return None
    return {"sigma_1": p + R, "sigma_2": p - R, "sigma_c": silo_theory.sigma_c_mohr_coulomb(c, math.degrees(phi)),
            "delta_deg": math.degrees(math.asin(R / p)), "phi_i_deg": math.degrees(phi), "c": c,
            "on_locus": bool(on_locus)}


@dataclass
class LocusResult:
    """Flow properties of one yield locus with standard errors (Pa, deg); ok False: no Mohr circle
    (a locus that does not rise, mu <= 0)."""
    label: str
    ok: bool
    values: dict = field(default_factory=dict)
    se: dict = field(default_factory=dict)
    rss: float = 0.0


def analyse_loci(loci, draws=MC_DRAWS, seed=MC_SEED):
    """[LocusResult] of a material's loci and the pooled residual variance (s2 Pa^2, its degrees of
    freedom): c and mu per locus; every quantity's se (half its central 68 % range) by Monte Carlo over
    (c, mu) ~ multivariate t(dof) of the fit with covariance s2 (X^T X)^-1, and tau_pre ~ N(tau_pre, se)."""
    fits = [line_fit(L.sigma, L.tau) for L in loci]
    dof = sum(len(L.sigma) - 2 for L in loci)
    s2 = sum(f[2] for f in fits) / dof if dof > 0 else math.nan
    rng = np.random.default_rng(seed)
    out = []
    for L, (c, mu, rss, xtx_inv) in zip(loci, fits):
        centre = mohr(c, mu, L.sigma_pre, L.tau_pre)
        if centre is None:
            out.append(LocusResult(L.label, False, {"c": c, "phi_i_deg": math.degrees(math.atan(mu))}, {}, rss))
            continue
        cov = s2 * xtx_inv if math.isfinite(s2) else np.zeros((2, 2))
        # (c, mu) from the multivariate t of the pooled fit (dof degrees of freedom), tau_pre normal
        z = rng.multivariate_normal([0.0, 0.0], cov, size=draws)
        cm = np.array([c, mu]) + z / np.sqrt(rng.chisquare(max(dof, 1), size=draws) / max(dof, 1))[:, None]
        tp = L.tau_pre + (L.tau_pre_se or 0.0) * rng.standard_normal(draws)
        samples = [mohr(cc, mm, L.sigma_pre, t) for (cc, mm), t in zip(cm, tp)]
        samples = [s_ for s_ in samples if s_ is not None]
        se = {k: _half_width([s_[k] for s_ in samples]) for k in centre if k != "on_locus"} \
            if len(samples) > 10 else {}
        out.append(LocusResult(L.label, True, centre, se, rss))
    return out, s2, dof


def _half_width(x):
    """Half the central 68.3 % range of samples: a standard error robust to the t tails."""
    lo, hi = np.quantile(x, (0.15866, 0.84134))
    return float(0.5 * (hi - lo))


def flow_function(results):
    """Weighted least-squares line sigma_c = sigma_c0 + a sigma_1 through the usable loci:
    {sigma_c0, a, cov (2x2), n, ff_c (sigma_1 / sigma_c at each locus)}; None with fewer than 2 loci.
    Weights 1/se(sigma_c)^2 (a floor of 1 Pa); the covariance is the weighted fit's, scaled by its
    reduced chi-square when that is above 1."""
    ok = [r for r in results if r.ok]
    if len(ok) < 2:
        return None
    s1 = np.array([r.values["sigma_1"] for r in ok])
    sc = np.array([r.values["sigma_c"] for r in ok])
    w = 1.0 / np.maximum([r.se.get("sigma_c", 0.0) for r in ok], 1.0) ** 2
    X = np.column_stack([np.ones_like(s1), s1])
    A = X.T @ (w[:, None] * X)
    coef = np.linalg.solve(A, X.T @ (w * sc))
    cov = np.linalg.inv(A)
    if len(ok) > 2:
        chi2_red = float(w @ (sc - X @ coef) ** 2) / (len(ok) - 2)
        cov = cov * max(1.0, chi2_red)
    return {"sigma_c0": float(coef[0]), "a": float(coef[1]), "cov": cov.tolist(), "n": len(ok),
            "ff_c": [float(a / b) if b > 0 else math.inf for a, b in zip(s1, sc)]}


def b_crit(ff, delta_deg, delta_se, phi_x_deg, rho_b, theta_deg, b_ref, m=1, draws=MC_DRAWS, seed=MC_SEED,
           level=0.68, phi_x_se=0.0):
    """Jenike's critical outlet (m) from a flow function (flow_function) and the hopper: the crossing of
    sigma_cs(b) = rho_b g b (H = 1) with sigma_c0 + a sigma_1(b), sigma_1 from Enstad at (delta, phi_x,
    theta; m = 1 conical, the usual reading of a square pyramid; 0 plane). Returns {b_crit, lo, hi,
    p_no_arch}: the estimate, the central `level` interval of the Monte Carlo draws (flow function ~
    N(fit, cov), delta ~ N(delta, delta_se), phi_x ~ N(phi_x, phi_x_se)), and the fraction of draws with
    no crossing (a material that cannot arch at any outlet, counted as b_crit = 0)."""
    def one(sc0, a, delta, phi_x):
        s1 = silo_theory.sigma1_outlet_enstad(b_ref, rho_b, delta, phi_x, theta_deg, m)
        b = silo_theory.b_crit_lines(b_ref, s1, rho_b * silo_theory.paper.G * b_ref, sc0, a)
        return 0.0 if b is None else b
    est = one(ff["sigma_c0"], ff["a"], delta_deg, phi_x_deg)
    rng = np.random.default_rng(seed)
    coef = rng.multivariate_normal([ff["sigma_c0"], ff["a"]], np.asarray(ff["cov"]), size=draws)
    deltas = np.clip(delta_deg + delta_se * rng.standard_normal(draws), 1.0, 89.0)
    phis = np.clip(phi_x_deg + phi_x_se * rng.standard_normal(draws), 0.0, 89.0)   # drawn last: se 0, as before
    bs = np.array([one(s, a, d, p) for (s, a), d, p in zip(coef, deltas, phis)])
    q = (1.0 - level) / 2.0
    return {"b_crit": est, "lo": float(np.quantile(bs, q)), "hi": float(np.quantile(bs, 1.0 - q)),
            "p_no_arch": float(np.mean(bs == 0.0)), "level": level, "m": m}


def mass_flow_theta_c(delta_deg, phi_x_deg):
    """The steepest half-angle (deg from the vertical) of a conical hopper that still gives mass flow, by
    Arnold and McLean's (1976) fit to Jenike's boundary: theta_c = 90 - acos((1 - sin delta) /
    (2 sin delta)) / 2 - (phi_x + asin(sin phi_x / sin delta)) / 2. A hopper at theta < theta_c flows in mass
    flow, the regime b_crit's arching rule is for; negative (no mass flow at any angle) as phi_x nears delta."""
    if not (0.0 < delta_deg < 90.0 and 0.0 <= phi_x_deg <= delta_deg):
        raise ValueError(f"mass_flow_theta_c: need 0 < delta < 90 and 0 <= phi_x <= delta deg; got "
                         f"{delta_deg!r}, {phi_x_deg!r}")
    sd = math.sin(math.radians(delta_deg))
    a = math.degrees(math.acos((1.0 - sd) / (2.0 * sd)))
    b = phi_x_deg + math.degrees(math.asin(math.sin(math.radians(phi_x_deg)) / sd))
    return 90.0 - 0.5 * a - 0.5 * b


def rumpf_sigma_c(pull_off_N, d_m, porosity, phi_i_deg):
    """Rumpf's (1958) estimate for a packing of equal spheres of diameter d_m (m) and porosity eps with a
    pull-off force F (N) at every contact: the tensile strength sigma_t = (1 - eps) / eps F / d^2 (Pa; a
    coordination number k with k eps ~ pi), the cohesion c = sigma_t tan(phi_i) of a Mohr-Coulomb locus
    through (-sigma_t, 0), and the unconfined yield strength sigma_c = 2 c cos(phi_i) / (1 - sin(phi_i)) of
    that locus (Pa). Returns {"sigma_t", "c", "sigma_c"}."""
    if not (pull_off_N >= 0 and d_m > 0 and 0 < porosity < 1 and 0 < phi_i_deg < 90):
        raise ValueError(f"rumpf_sigma_c: need F >= 0, d > 0, 0 < porosity < 1, 0 < phi_i < 90 deg; got "
                         f"{pull_off_N!r}, {d_m!r}, {porosity!r}, {phi_i_deg!r}")
    sigma_t = (1.0 - porosity) / porosity * pull_off_N / d_m ** 2
    phi = math.radians(phi_i_deg)
    c = sigma_t * math.tan(phi)
    return {"sigma_t": sigma_t, "c": c, "sigma_c": 2.0 * c * math.cos(phi) / (1.0 - math.sin(phi))}


def _nll_logistic(b50, log_s, b, y):
    """Negative log-likelihood of P(arch | b) = 1 / (1 + exp((b - b50) / s)) for outcomes y (1 arched);
    log_s a number (a float returned) or an array (one value per element)."""
    z = (np.asarray(b, float) - b50) / np.exp(np.asarray(log_s, float))[..., None]
    # log P = -log(1 + e^z), log (1 - P) = z - log(1 + e^z)
    nll = np.sum(np.logaddexp(0.0, z) - (1.0 - np.asarray(y, float)) * z, axis=-1)
    return float(nll) if nll.ndim == 0 else nll


def critical_outlet(b, arched, level=0.68, grid=400):
    """The DEM's critical outlet b_DEM: where P(arch | b) = 0.5 under the logistic model
    P = 1 / (1 + exp((b - b50) / s)) fitted by maximum likelihood to outcomes (b in m, arched 0/1),
    with the profile-likelihood interval at `level` (likelihood ratio against chi2_1), b50 searched on
    a grid over [min b - range, max b + range]. Returns {b50, lo, hi, s, n}; lo / hi None when the
    profile does not reach the threshold inside that range (open), b50 None when every case has the
    same outcome. Perfectly separated outcomes give the gap between the widths as the interval."""
    b, y = np.asarray(b, float), np.asarray(arched, float)
    if b.size < 2 or np.ptp(b) <= 0:
        raise ValueError(f"critical_outlet needs outcomes at >= 2 different widths; got {b.size} at {np.unique(b)}")
    n = int(b.size)
    if y.min() == y.max():
        return {"b50": None, "lo": None, "hi": None, "s": None, "n": n, "all": "arched" if y[0] else "flowed"}
    span = float(np.ptp(b))
    s_bounds = (math.log(1e-4 * span), math.log(10.0 * span))
    s_grid = np.linspace(*s_bounds, 60)

    h = float(s_grid[1] - s_grid[0])

    def profile(b50):
        """(min over log s of the nll at b50, its log s): the s grid in one array operation, then the
        vertex of the parabola through the three grid values around its minimum (one more evaluation)."""
        vals = _nll_logistic(b50, s_grid, b, y)
        k = int(np.argmin(vals))
        j = min(max(k, 1), len(s_grid) - 2)
        curv = vals[j - 1] - 2.0 * vals[j] + vals[j + 1]
        ls = s_grid[j] + (0.5 * h * (vals[j - 1] - vals[j + 1]) / curv if curv > 0 else 0.0)
        ls = float(np.clip(ls, s_grid[j - 1], s_grid[j + 1]))
        v = _nll_logistic(b50, ls, b, y)
        return (v, ls) if v <= vals[k] else (float(vals[k]), float(s_grid[k]))
    b50s = np.linspace(b.min() - span, b.max() + span, grid)
    prof = np.array([profile(v)[0] for v in b50s])
    i = int(np.argmin(prof))
    lo_i = max(i - 1, 0)
    hi_i = min(i + 1, grid - 1)
    r = scipy.optimize.minimize_scalar(lambda v: profile(v)[0], bounds=(b50s[lo_i], b50s[hi_i]), method="bounded")
    b50, nll_min = (float(r.x), float(r.fun)) if r.fun <= prof[i] else (float(b50s[i]), float(prof[i]))
    threshold = nll_min + 0.5 * float(scipy.stats.chi2.ppf(level, 1))
    inside = prof <= threshold
    left, right = np.flatnonzero(inside)[[0, -1]]
    lo = None if left == 0 else float(np.interp(threshold, [prof[left], prof[left - 1]], [b50s[left], b50s[left - 1]]))
    hi = None if right == grid - 1 else float(np.interp(threshold, [prof[right], prof[right + 1]],
                                                          [b50s[right], b50s[right + 1]]))
    return {"b50": b50, "lo": lo, "hi": hi, "s": math.exp(profile(b50)[1]), "n": n, "level": level}
