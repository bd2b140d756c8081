"""The paper's liquid-bridge force, eqs. (3)-(7) of Sect. 2, as printed and corrected (SI units).

The printed model (a toroidal bridge, lengths in units of the sphere radius R; psi the
half-filling angle, Z the half gap over R, Phi = V_LB / (V_i + V_j)):

    (3) P = pi gamma r~ r^II (r^I + r^II) / r^II,      r~ = r_i r_j / (r_i + r_j)
    (4) r^I  = (1 + Z - cos psi) / cos psi                    (meridian radius / R)
    (5) r^II = ((1 + Z)(sin psi - 1) + cos psi) / cos psi     (neck radius / R)
    (6) Z = max[0, -||S|| / (2 r~)]
    (7) 3/2 ((r^I)^2 ((1 + Z) - (r^I + r^II)) - Z^2 (Z + 3) / 3) - Phi = 0

``printed_model`` evaluates it literally. It is unusable (each point checked in the tests):
eq. (3)'s r^II / r^II cancels, leaving pi gamma r~ (r^I + r^II), which vanishes for small
bridges; eq. (6) is 0 for every S (-||S|| <= 0), so the force never depends on the gap and
never ruptures; eq. (7)'s left side peaks at 0.02374 (psi = 38 deg) at contact, so there is no
root for Phi > 0.0237, and for small psi it is 0.371 psi^4, twice the toroidal 3/(8 pi) pi/2 psi^4.

``corrected_model`` keeps eqs. (4)-(5) and applies, by name:
  C1 (eq. 3) denominator r^I, not r^II: the gorge force 2 pi gamma r2 + pi r2^2 gamma (1/r1 - 1/r2)
     = pi gamma R r^II (r^I + r^II) / r^I (Fisher 1926; Lian et al. 1993);
  C2 (eq. 3) prefactor 2 r~ (= R for equal spheres; Derjaguin's radius otherwise), not r~: with
     r~ the small-bridge limit at contact is pi R gamma, half of Fisher's 2 pi R gamma;
  C3 (eq. 6) S is the signed surface gap (S > 0 apart, < 0 overlapping), Z = max(0, S) / (2 R),
     R = 2 r~: the half gap over R that eq. (4)'s geometry needs (Z = S/(2 r~) = S/R doubles the
     gap: at d = 0.06 R the force is then 46 % below the Laplace-Young value instead of 4 %);
  C4 (eq. 7) the exact toroidal volume V(psi, Z) = Phi (V_i + V_j), with the caps, replaces the
     polynomial (root on the branch r^II > 0, smallest psi);
  C5 (addition) rupture at Lian's S_c = (1 + theta/2) V^(1/3) (theta = 0) or when eq. (7) has no
     root with r^II > 0, whichever is first; the printed model has none.
It is a constant-VOLUME bridge; YADE's Scholtès law is constant-SUCTION (capillary_tables).
"""
import math

import numpy as np
from scipy import optimize

_PSI_GRID = np.linspace(1e-4, math.pi / 2 - 1e-4, 2001)


def _radii(psi, z):
    """Eqs. (4)-(5): meridian and neck radii over R."""
    c, s = np.cos(psi), np.sin(psi)
    return (1 + z - c) / c, ((1 + z) * (s - 1) + c) / c


def _printed_lhs(psi, z):
    """Left side of eq. (7) as printed (without -Phi)."""
    r1, r2 = _radii(psi, z)
    return 1.5 * (r1 ** 2 * ((1 + z) - (r1 + r2)) - z ** 2 * (z + 3) / 3)


def toroidal_volume(psi, z):
    """V / R^3 of a toroidal bridge between equal spheres (C4): meniscus arc minus both caps."""
    r1, r2 = _radii(psi, z)
    c, s = np.cos(psi), np.sin(psi)
    a, zc, hc = r1 + r2, r1 * c, 1 - c      # arc-centre radius, contact-line height, cap height
    half = a * a * zc - a * (r1 * r1 * c * s + r1 * r1 * (math.pi / 2 - psi)) + r1 * r1 * zc - zc ** 3 / 3
    return math.pi * (2 * half - 2.0 / 3.0 * hc * hc * (3 - hc))


def _check(name, value, lo, hi):
    if not (lo <= value <= hi) or not math.isfinite(value):
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value}")


def _common(volume, r_i, r_j, gamma):
    _check("volume (m^3)", volume, 1e-30, 1.0)
    _check("r_i (m)", r_i, 1e-9, 10.0)
    _check("r_j (m)", r_j, 1e-9, 10.0)
    _check("gamma (N/m)", gamma, 0.0, 10.0)
    r_red = r_i * r_j / (r_i + r_j)
    phi = volume / (4.0 / 3.0 * math.pi * (r_i ** 3 + r_j ** 3))
    return r_red, phi


def printed_model(gap, volume, r_i, r_j, gamma):
    """Eqs. (3)-(7) exactly as printed; S = gap (m). Force in N (nan if eq. (7) has no root)."""
    r_red, phi = _common(volume, r_i, r_j, gamma)
    z = max(0.0, -abs(gap) / (2 * r_red))                         # eq. (6): always 0
    lhs = _printed_lhs(_PSI_GRID, z) - phi
    idx = np.nonzero(np.diff(np.sign(lhs)) != 0)[0]
    out = {"Z": z, "Phi": phi, "psi": math.nan, "r_I": math.nan, "r_II": math.nan, "force_N": math.nan,
           "root": False}
    if len(idx) == 0:
        return out
    k = idx[0]
    psi = optimize.brentq(lambda p: _printed_lhs(p, z) - phi, _PSI_GRID[k], _PSI_GRID[k + 1], xtol=1e-14)
    r1, r2 = _radii(psi, z)
    force = math.pi * gamma * r_red * r2 * (r1 + r2) / r2         # eq. (3) as printed
    out.update(psi=psi, r_I=float(r1), r_II=float(r2), force_N=float(force), root=True)
    return out


def rupture_gap(volume, theta=0.0):
    """C5: Lian et al. (1993) rupture gap (m) of a bridge of volume (m^3), contact angle theta (rad)."""
    return (1 + 0.5 * theta) * volume ** (1.0 / 3.0)


def corrected_model(gap, volume, r_i, r_j, gamma):
    """Eqs. (3)-(7) with corrections C1-C5 (module docstring). gap: signed surface gap (m)."""
    r_red, phi = _common(volume, r_i, r_j, gamma)
    big_r = 2 * r_red                                              # C2/C3: length unit R = 2 r~
    z = max(0.0, gap) / (2 * big_r)                                # C3
    v_star = volume / big_r ** 3                                   # C4: V = V(psi, Z) R^3
    out = {"Z": z, "Phi": phi, "psi": math.nan, "r_I": math.nan, "r_II": math.nan, "force_N": 0.0,
           "root": False, "rupture_gap_m": rupture_gap(volume)}
    if gap > out["rupture_gap_m"]:                                 # C5
        return out
    _, r2 = _radii(_PSI_GRID, z)
    f = toroidal_volume(_PSI_GRID, z) - v_star
    ok = (r2[:-1] > 0) & (np.diff(np.sign(f)) != 0)
    idx = np.nonzero(ok)[0]
    if len(idx) == 0:                                              # C5: no bridge holds V here
        return out
    k = idx[0]
    psi = optimize.brentq(lambda p: toroidal_volume(p, z) - v_star, _PSI_GRID[k], _PSI_GRID[k + 1], xtol=1e-14)
    r1, r2 = _radii(psi, z)
    force = math.pi * gamma * big_r * r2 * (r1 + r2) / r1           # C1 + C2
    out.update(psi=psi, r_I=float(r1), r_II=float(r2), force_N=float(force), root=True)
    return out


def fisher_force(radius, gamma):
    """Fisher's small-bridge force at contact of two equal spheres, 2 pi R gamma (N)."""
    return 2 * math.pi * radius * gamma
