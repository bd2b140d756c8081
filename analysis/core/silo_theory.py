"""Silo-theory side of the paper: Fig. 1 geometry, wall stresses (Fig. 5), Table 1, Fig. 4.

Formulas (angles in degrees at the interface, SI units everywhere):

* Vertical section, Janssen (1895) slice:  d sigma_v/dz = -gamma + sigma_v K mu_w U/A,
  z the height above the outlet, U/A = 4/W for the square W x W section,
  mu_w = tan(phi_w), wall normal stress sigma_n = K sigma_v, K = 1 - sin(phi) (Jaky)
  by default.
* Hopper, Walker/Walters-type slice for the flow (passive) state:
  d(sigma_v A)/dz = -gamma A + P_inc sigma_n (tan(theta) + mu_w) + P_vert K mu_w sigma_v,
  sigma_n = K_h sigma_v on the inclined walls with the Enstad/Jenike wall ratio
  K_h = (1 + sin(delta) cos(2 eps)) / (1 - sin(delta) cos(2 (theta + eps))),
  eps = (phi_w + asin(sin(phi_w)/sin(delta))) / 2 (angle between wall normal and
  major principal stress). sigma_v is continuous at the transition, the wall ratio
  switches from K to K_h: that is the switch-stress peak. Assumptions: the slice-mean
  vertical stress equals the one at the wall (distribution factor 1), constant
  rho_b, and the slice solution is not forced to zero at the outlet.
* Stress at the outlet: Enstad's closed form of Jenike's radial stress field
  (as in Schulze, Powders and Bulk Solids, Sect. 10.3), m = 0 plane / m = 1 conical:
  sigma_1 = gamma b (1 + sin delta) Y / (2 (X - 1) sin theta),
  X = 2**m sin(delta)/(1 - sin(delta)) (sin(2 eps + theta)/sin(theta) + 1),
  Y = ((2 (1 - cos(eps + theta)))**m eps**(1-m) sin(theta) + sin(eps) sin(eps + theta)**(1+m))
      / ((1 - sin(delta)) sin(eps + theta)**(2+m)).
  The paper cites Arnold & McLean's flow factor but prints neither it nor H(theta).
* Arch (Jenike): stress in the arch sigma_cs = gamma b / H(theta); H = 1 reproduces
  Table 1's sigma_cs within 1 %.
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from . import paper

HOPPERS = ("pyramid", "wedge")


@dataclass(frozen=True)
class Geometry:
    """Fig. 1 silo: square W x W vertical section over a hopper of height h_hopper.

    `pyramid`: four inclined walls, square outlet b x b; `wedge`: two inclined walls,
    outlet b x W (two vertical end walls). Lengths in m.
    """
    hopper: str = "pyramid"
    b_outlet: float = paper.B_OUTLET_M
    w_section: float = paper.W_SECTION_M
    h_hopper: float = paper.H32_M - paper.H31_M
    source: str = "paper Fig. 1"

    def __post_init__(self):
        if self.hopper not in HOPPERS:
            raise ValueError(f"hopper={self.hopper!r}: allowed {HOPPERS}")
        if not 0 < self.b_outlet < self.w_section:
            raise ValueError(f"b_outlet={self.b_outlet!r} m: allowed 0 < b_outlet < "
                             f"w_section={self.w_section!r} m")
        if self.h_hopper <= 0:
            raise ValueError(f"h_hopper={self.h_hopper!r} m: allowed > 0")

    @property
    def theta_deg(self):
        """Hopper half angle from the vertical (deg)."""
        return math.degrees(math.atan((self.w_section - self.b_outlet) / (2 * self.h_hopper)))

    @property
    def h_apex(self):
        """Distance from the outlet to the virtual hopper apex (m); paper h_si = 0.139 m."""
        return self.b_outlet / (2 * math.tan(math.radians(self.theta_deg)))


GEOMETRY_KEYS = {"b_outlet": ("outlet_w_m", "b_outlet_m", "outlet_m"),
                 "w_section": ("section_w_m", "w_section_m", "section_m"),
                 "h_hopper": ("h_hopper_m", "hopper_height_m")}


def geometry_from_meta(meta):
    """Geometry from a record's meta.json: `hopper` (a name, or a dict with `type`) and the
    lengths of `geometry` or `inputs.geometry` (`outlet_w_m`, `section_w_m`, `h_hopper_m`);
    paper Fig. 1 defaults for whatever the meta does not give."""
    hopper = meta.get("hopper", "pyramid")
    specs = [meta.get("geometry"), (meta.get("inputs") or {}).get("geometry")]
    if isinstance(hopper, dict):
        specs.insert(0, hopper)
        hopper = hopper.get("type", hopper.get("kind", hopper.get("shape", "pyramid")))
    values = {}
    for spec in (s for s in specs if isinstance(s, dict)):
        for key, names in GEOMETRY_KEYS.items():
            for name in names:
                if key not in values and isinstance(spec.get(name), (int, float)) \
                        and not isinstance(spec.get(name), bool):
                    values[key] = float(spec[name])
    return Geometry(hopper=str(hopper), source="meta.json" if values else
                    "paper Fig. 1 (hopper type from meta.json)", **values)


def janssen_K(phi_deg):
    """Lateral stress ratio K = 1 - sin(phi) (Jaky) for the vertical section."""
    return 1 - math.sin(math.radians(phi_deg))


def _eps(delta_deg, phi_w_deg):
    delta, phi_w = math.radians(delta_deg), math.radians(phi_w_deg)
    if not 0 < phi_w < delta:
        raise ValueError(f"phi_w_deg={phi_w_deg!r}: allowed 0 < phi_w < delta={delta_deg!r}")
    return 0.5 * (phi_w + math.asin(math.sin(phi_w) / math.sin(delta)))


def hopper_K(delta_deg, phi_w_deg, theta_deg):
    """Wall normal / vertical stress ratio K_h in the hopper during flow (module doc)."""
    eps, delta, theta = _eps(delta_deg, phi_w_deg), math.radians(delta_deg), math.radians(theta_deg)
    return (1 + math.sin(delta) * math.cos(2 * eps)) / \
        (1 - math.sin(delta) * math.cos(2 * (theta + eps)))


@dataclass(frozen=True)
class WallProfile:
    """Theory wall stresses along the height z (m above the outlet, ascending), Pa."""
    z: np.ndarray
    sigma_v: np.ndarray
    sigma_n: np.ndarray      # on the inclined hopper walls below h_hopper, on the vertical walls above
    # z = h_hopper appears twice: hopper side (K_h) first, section side (K) second
    K: float
    K_h: float
    geometry: Geometry


def wall_stress_profile(geom, h_bed, rho_b, phi_deg, delta_deg, phi_w_deg, K=None, n=401):
    """Janssen above the transition, hopper slice below it (module doc). h_bed in m."""
    if not 0 < h_bed:
        raise ValueError(f"h_bed={h_bed!r} m: allowed > 0")
    gamma = rho_b * paper.G
    K = janssen_K(phi_deg) if K is None else K
    mu_w = math.tan(math.radians(phi_w_deg))
    tan_t = math.tan(math.radians(geom.theta_deg))
    K_h = hopper_K(delta_deg, phi_w_deg, geom.theta_deg)
    W = geom.w_section

    def rhs(z, y):
        if z > geom.h_hopper:
            return [-gamma + y[0] * K * mu_w * 4 / W]
        w = geom.b_outlet + 2 * z * tan_t
        if geom.hopper == "pyramid":
            A, P_inc, P_vert, dA = w * w, 4 * w, 0.0, 4 * w * tan_t
        else:
            A, P_inc, P_vert, dA = w * W, 2 * W, 2 * w, 2 * W * tan_t
        return [-gamma + y[0] * (P_inc * K_h * (tan_t + mu_w) + P_vert * K * mu_w - dA) / A]

    # two grids meeting at the transition, so the switch shows as a jump at z = h_hopper
    h_t = min(geom.h_hopper, h_bed)
    parts = [(h_bed, h_t, np.linspace(h_t, h_bed, n)), (h_t, 0.0, np.linspace(0.0, h_t, n))]
    zs, svs, sns = [], [], []
    y0 = [0.0]
    for top, bottom, z in parts:
        if top <= bottom:
            continue
        sol = solve_ivp(rhs, (top, bottom), y0, t_eval=z[::-1], rtol=1e-9, atol=1e-9)
        sv = sol.y[0][::-1]
        y0 = [sol.y[0][-1]]
        in_hopper = bottom < geom.h_hopper * (1 - 1e-12)
        zs.append(z)
        svs.append(sv)
        sns.append((K_h if in_hopper else K) * sv)
    z, sigma_v, sigma_n = (np.concatenate(a[::-1]) for a in (zs, svs, sns))
    return WallProfile(z=z, sigma_v=sigma_v, sigma_n=sigma_n, K=K, K_h=K_h, geometry=geom)


def sigma1_outlet_enstad(b, rho_b, delta_deg, phi_w_deg, theta_deg, m):
    """Major principal stress at an outlet of width b (Pa), Enstad's radial-field form."""
    if m not in (0, 1):
        raise ValueError(f"m={m!r}: allowed 0 (plane) or 1 (conical)")
    eps, delta, theta = _eps(delta_deg, phi_w_deg), math.radians(delta_deg), math.radians(theta_deg)
    s = math.sin(delta)
    X = 2 ** m * s / (1 - s) * (math.sin(2 * eps + theta) / math.sin(theta) + 1)
    Y = ((2 * (1 - math.cos(eps + theta))) ** m * eps ** (1 - m) * math.sin(theta)
         + math.sin(eps) * math.sin(eps + theta) ** (1 + m)) / ((1 - s) * math.sin(eps + theta) ** (2 + m))
    return rho_b * paper.G * b * (1 + s) * Y / (2 * (X - 1) * math.sin(theta))


def sigma_c_mohr_coulomb(c, phi_deg):
    """Uniaxial compressive strength of a Mohr-Coulomb solid, 2 c cos(phi)/(1 - sin(phi)) (Pa)."""
    phi = math.radians(phi_deg)
    return 2 * c * math.cos(phi) / (1 - math.sin(phi))


def sigma_c_from_delta(sigma_1, phi_deg, delta_deg):
    """sigma_c of the yield locus (phi) tangent to the steady-state Mohr circle of sigma_1
    whose effective yield locus has angle delta (Pa); 0 when phi = delta."""
    p = sigma_1 / (1 + math.sin(math.radians(delta_deg)))
    return 2 * p * (math.sin(math.radians(delta_deg)) - math.sin(math.radians(phi_deg))) / \
        (1 - math.sin(math.radians(phi_deg)))


def b_crit_lines(b_si, sigma_1, sigma_cs, sigma_c0, a):
    """Fig. 4 construction: sigma_cs(b) = sigma_cs b/b_si, flow function
    sigma_cp = sigma_c0 + a sigma_1(b), sigma_1(b) = sigma_1 b/b_si. Intersection b (m);
    None when the lines do not cross at b > 0."""
    slope = (sigma_cs - a * sigma_1) / b_si
    if sigma_c0 <= 0 or slope <= 0:
        return None
    return sigma_c0 / slope


def flow_function_for(b_si, sigma_1, sigma_cs, sigma_cp, b_crit):
    """The linear flow function (sigma_c0 Pa, slope a) through Table 1's sigma_cp at b_si
    that makes the Fig. 4 lines cross at b_crit: what the paper's b_crit implies."""
    r = b_crit / b_si
    a = (sigma_cp - r * sigma_cs) / (sigma_1 * (1 - r))
    return sigma_cp - a * sigma_1, a


def beverloo_fit(b, rate, rho_b, level=0.68):
    """Beverloo's law for an outlet of side b, rate = C rho_b sqrt(g) (b - b0)**(5/2) (kg/s; b, b0 = k d in m):
    the straight line rate**(2/5) = (C rho_b sqrt(g))**(2/5) (b - b0) fitted to one point per emptied case.
    Returns b0 (m) with its `level` interval (delta method on the line's intercept and slope, Student t with
    n - 2 degrees of freedom), C, the rms relative residual of the rate, n and the number of widths;
    None with fewer than 3 widths."""
    from scipy import stats
    b, rate = np.asarray(b, float), np.asarray(rate, float)
    widths = len(set(b.tolist()))
    if widths < 3:
        return None
    fit = stats.linregress(b, rate ** 0.4)
    b0 = -fit.intercept / fit.slope
    cov = -np.mean(b) * fit.stderr ** 2          # cov(intercept, slope) of a least-squares line
    se = math.sqrt(fit.intercept_stderr ** 2 + b0 ** 2 * fit.stderr ** 2 + 2 * b0 * cov) / abs(fit.slope)
    t = stats.t.ppf(0.5 + level / 2, len(b) - 2)
    model = (fit.slope * (b - b0)) ** 2.5
    return {"b0_m": float(b0), "lo": float(b0 - t * se), "hi": float(b0 + t * se), "level": level,
            "C": float(fit.slope ** 2.5 / (rho_b * math.sqrt(paper.G))),
            "rms_rel": float(np.sqrt(np.mean((rate / model - 1) ** 2))), "n": int(len(b)), "widths": widths}


def table1_recomputed(geom=None):
    """Table 1 and b_crit rebuilt from the paper's inputs; one dict per material."""
    geom = geom or Geometry()
    b = geom.b_outlet
    shear = {"natural wet": (paper.C_NATURAL_PA, paper.PHI_NATURAL_DEG),
             "wet": (paper.C_MAX_PA, paper.PHI_WET_DEG)}
    rows = []
    for row in paper.TABLE1:
        gamma = row.rho_b * paper.G
        out = {"material": row.material, "moisture_pct": row.moisture_pct, "paper": row,
               "theta_deg": geom.theta_deg, "h_apex_m": geom.h_apex,
               "gamma": gamma, "sigma_cs_H1": gamma * b,
               "sigma_1_plane": sigma1_outlet_enstad(b, row.rho_b, row.delta_deg, row.phi_w_deg, geom.theta_deg, 0),
               "sigma_1_conical": sigma1_outlet_enstad(b, row.rho_b, row.delta_deg, row.phi_w_deg, geom.theta_deg, 1),
               "ff_paper": row.sigma_1 / row.sigma_cs,
               "sigma_cp_tangent": sigma_c_from_delta(row.sigma_1, row.phi_deg, row.delta_deg),
               "sigma_cp_mc": sigma_c_mohr_coulomb(*shear[row.material]) if row.material in shear else None}
        if row.sigma_cp > 0:
            # assumption A: sigma_cp does not depend on the consolidation (constant strength)
            out["b_crit_const"] = b_crit_lines(b, row.sigma_1, row.sigma_cs, row.sigma_cp, 0.0)
            # assumption B: sigma_cp proportional to sigma_1 (what the paper's text says)
            out["b_crit_prop"] = b_crit_lines(b, row.sigma_1, row.sigma_cs, 0.0, row.sigma_cp / row.sigma_1)
            b_paper = paper.B_CRIT_M.get(row.moisture_pct)
            out["b_crit_paper"] = b_paper
            out["flow_function_implied"] = flow_function_for(b, row.sigma_1, row.sigma_cs, row.sigma_cp, b_paper)
        rows.append(out)
    return rows


def fig5_numbers(profile):
    """Key numbers of a wall-stress profile for the report: [(quantity, value)]."""
    g = profile.geometry
    at_t = np.flatnonzero(np.isclose(profile.z, g.h_hopper))
    rows = [("hopper reading", g.hopper), ("geometry source", g.source),
            ("half angle theta (deg)", f"{g.theta_deg:.2f}"),
            ("Janssen K = 1 - sin(phi)", f"{profile.K:.3f}"),
            ("hopper wall ratio K_h", f"{profile.K_h:.3f}")]
    if at_t.size == 2:
        rows += [("sigma_v at the transition (Pa)", f"{profile.sigma_v[at_t[0]]:.0f}"),
                 ("sigma_n just above the transition, Janssen (Pa)", f"{profile.sigma_n[at_t[1]]:.0f}"),
                 ("sigma_n just below, switch peak (Pa)", f"{profile.sigma_n[at_t[0]]:.0f}"),
                 ("peak / Janssen ratio", f"{profile.sigma_n[at_t[0]] / profile.sigma_n[at_t[1]]:.2f}")]
    rows.append(("sigma_n at the outlet, slice theory (Pa)", f"{profile.sigma_n[0]:.0f}"))
    return rows


def dem_over_theory(profile, z, sigma_n):
    """Median DEM / theory wall-stress ratio in the hopper and in the vertical section, over
    the DEM bins inside the bed (z below the fill height): {"hopper": r, "section": r}."""
    g = profile.geometry
    out = {}
    for name, inside in (("hopper", (z > 0) & (z < g.h_hopper)),
                         ("section", (z > g.h_hopper) & (z < profile.z.max()))):
        section = profile.z <= g.h_hopper if name == "hopper" else profile.z > g.h_hopper
        if not inside.any() or section.sum() < 2:
            out[name] = None
            continue
        theory = np.interp(z[inside], profile.z[section], profile.sigma_n[section])
        ok = theory > 0
        out[name] = float(np.median(sigma_n[inside][ok] / theory[ok])) if ok.any() else None
    return out
