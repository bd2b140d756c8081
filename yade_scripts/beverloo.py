"""Beverloo check of a DEM discharge record (is the discharge rate plausible?): a sanity check, not a target.

Usage (plain Python, no YADE):  python3 yade_scripts/beverloo.py results/dem/cstar-0 [...]

Beverloo, Leniger & van de Velde (1961) for a flat-bottomed silo,
    W_B = C rho_b sqrt(g) (D - k d)^(5/2),  C = 0.58, k = 1.5,
with D the diameter of the circle of the outlet's area (square b x b:
D = b sqrt(4/pi); wedge slot b x L: D = sqrt(4 b L / pi)), d the mean sphere
diameter and rho_b the bulk density of the settled DEM bed (its mass over the
silo volume below h_bed). Hopper correction of Rose & Tanaka (1959, in
Nedderman, Statics and kinematics of granular materials, 1992, eq. 10.9):
    F = (tan theta tan phi_d)^(-0.35) if theta < 90 deg - phi_d, else 1,
theta the hopper half-angle from the vertical, phi_d the angle of the stagnant
zone boundary from the horizontal, taken = 45 deg (Nedderman's typical value).
The DEM rate is the least-squares slope of mass_in_silo_kg over the samples
between 80 % and 20 % of the initial mass.
"""
import argparse
import csv
import json
import math
import os
import sys

import numpy as np

import params

C_BEVERLOO = 0.58
K_BEVERLOO = 1.5
PHI_D_DEG = 45.0


def silo_volume_below(h, hopper, outlet=params.OUTLET_W):
    """Volume (m^3) of the silo between the outlet plane and height h (m)."""
    z = np.linspace(0.0, h, 2001)
    s = np.clip(z / params.H_HOPPER, 0.0, 1.0)
    w = outlet + (params.SECTION_W - outlet) * s
    area = w * w if hopper == "pyramid" else w * params.SECTION_W
    return float(np.sum(0.5 * (area[1:] + area[:-1]) * np.diff(z)))  # trapezoid (numpy 1 and 2)


def hopper_half_angle_deg(outlet=params.OUTLET_W):
    return math.degrees(math.atan(0.5 * (params.SECTION_W - outlet) / params.H_HOPPER))


def beverloo_rate(rho_b, d, hopper, outlet=params.OUTLET_W, phi_d_deg=PHI_D_DEG):
    """(W_B, F, W_B * F): Beverloo rate (kg/s), Rose-Tanaka factor, corrected rate."""
    area = outlet * (outlet if hopper == "pyramid" else params.SECTION_W)
    D = math.sqrt(4.0 * area / math.pi)
    w_b = C_BEVERLOO * rho_b * math.sqrt(params.GRAVITY) * (D - K_BEVERLOO * d) ** 2.5
    theta = hopper_half_angle_deg(outlet)
    f = 1.0
    if theta < 90.0 - phi_d_deg:
        f = (math.tan(math.radians(theta)) * math.tan(math.radians(phi_d_deg))) ** -0.35
    return w_b, f, w_b * f


def dem_rate(t, m):
    """Least-squares discharge rate (kg/s) between 80 % and 20 % of the initial mass."""
    sel = (m <= 0.8 * m[0]) & (m >= 0.2 * m[0])
    if sel.sum() < 3:
        raise ValueError(f"record has {sel.sum()} samples between 80 % and 20 % of the mass; need >= 3")
    return -np.polyfit(t[sel], m[sel], 1)[0]


def check(folder):
    meta = json.load(open(os.path.join(folder, "meta.json")))
    rows = list(csv.DictReader(open(os.path.join(folder, "record.csv"))))
    t = np.array([float(r["t_s"]) for r in rows])
    m = np.array([float(r["mass_in_silo_kg"]) for r in rows])
    hopper = meta["hopper"]
    outlet = meta["inputs"]["geometry"]["outlet_w_m"]
    rho_b = meta["mass_total_kg"] / silo_volume_below(meta["h_bed_m"], hopper, outlet)
    d = 2 * np.mean(params.sample_radii(meta["n_particles"], meta["seed"]))
    w_dem = dem_rate(t, m)
    w_b, f, w_bf = beverloo_rate(rho_b, d, hopper, outlet)
    return {"case": meta["case"], "hopper": hopper, "rho_b_kg_m3": rho_b, "d_mean_m": d,
            "W_dem_kg_s": w_dem, "W_beverloo_kg_s": w_b, "rose_tanaka_F": f,
            "W_beverloo_corrected_kg_s": w_bf, "ratio_dem_to_corrected": w_dem / w_bf,
            "ratio_dem_to_flat": w_dem / w_b}


def main(argv):
    ap = argparse.ArgumentParser(prog="beverloo.py", description="Beverloo check of DEM discharge records.")
    ap.add_argument("folders", nargs="+", metavar="RECORD", help="record folders (meta.json + record.csv)")
    folders = ap.parse_args(argv).folders
    for folder in folders:                          # every folder checked before the first is read
        missing = [f for f in ("meta.json", "record.csv") if not os.path.isfile(os.path.join(folder, f))]
        if missing:
            ap.error(f"{folder}: no {' or '.join(missing)} (not a record folder)")
    for folder in folders:
        r = check(folder)
        print(f"{r['case']} ({r['hopper']}): rho_b {r['rho_b_kg_m3']:.0f} kg/m3, W_DEM {r['W_dem_kg_s']:.3f} kg/s, "
              f"Beverloo {r['W_beverloo_kg_s']:.3f} kg/s x Rose-Tanaka {r['rose_tanaka_F']:.2f} = "
              f"{r['W_beverloo_corrected_kg_s']:.3f} kg/s; ratio DEM/corrected {r['ratio_dem_to_corrected']:.2f} "
              f"(DEM/flat-bottom {r['ratio_dem_to_flat']:.2f})")


if __name__ == "__main__":
    main(sys.argv[1:])
