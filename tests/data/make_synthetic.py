"""Write the SYNTHETIC test records under tests/data/synthetic/ (not DEM, never reported).

    python3 tests/data/make_synthetic.py

Each case follows the DEM data contract (record.csv + meta.json, DESIGN.md) so the
analysis can be tested without YADE. Heights of the emptying cases are
fracosc.solve(alpha, beta) scaled to [0, T_d] plus 1 mm Gaussian noise (seed 5);
the blocked case loses 4 mm in 0.1 s and stays; the censored case (outcome
"t_max reached while flowing", T_d null) follows an emptying curve of true T_d 6 s
but is cut at t_max = 3 s, still flowing. Every meta says
"synthetic": true and yade_version "synthetic (not DEM)".
"""
import csv
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
import fracosc  # noqa: E402

H_BED = 0.215        # m
M0 = 3.0             # kg in the silo at t = 0
N0 = 3000
CASES = {            # case: (cstar, alpha, beta, T_d s or None when blocked, dt_sample s[, t_max s])
    "synthetic-cstar-0": (0.0, 0.99, 2.0, 0.90, 0.01),
    "synthetic-cstar-0.25": (0.25, 0.80, 5.0, 3.00, 0.02),
    "synthetic-cstar-1": (1.0, None, None, None, 0.02),
    "synthetic-cstar-0.1": (0.1, 0.85, 3.0, 6.00, 0.02, 3.0),     # censored: T_d 6 s > t_max 3 s
}
CENSORED = "t_max reached while flowing"


def write_case(root, rng, case, cstar, alpha, beta, T_d, dt, t_max=None):
    out = root / case
    out.mkdir(parents=True, exist_ok=True)
    censored = t_max is not None and T_d is not None and T_d > t_max
    if T_d is None:
        sim_end = 2.0
        t = np.arange(0, sim_end + dt / 2, dt)
        hstar = 0.004 * np.minimum(t / 0.1, 1.0)
    else:
        sim_end = t_max if censored else T_d + 0.05
        t = np.arange(0, sim_end + dt / 2, dt)
        tstar, hs = fracosc.solve(alpha, beta, N=400, T=1.0, h_end=H_BED)
        hstar = np.interp(np.minimum(t / T_d, 1.0), tstar, hs)
    noise = rng.normal(0, 0.001, t.size)
    noise[0] = 0.0
    noise[t >= (T_d or np.inf)] = 0.0
    h = np.clip(H_BED - hstar + noise, 0.0, None)
    frac_left = np.clip(1 - hstar / H_BED, 0.0, 1.0)
    with open(out / "record.csv", "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(["t_s", "h_m", "mass_in_silo_kg", "n_in_silo"])
        for row in zip(t, h, M0 * frac_left, np.round(N0 * frac_left)):
            writer.writerow([f"{row[0]:.4f}", f"{row[1]:.5f}", f"{row[2]:.5f}", int(row[3])])
    outcome = "blocked" if T_d is None else (CENSORED if censored else "empty")
    meta = {"synthetic": True, "note": "SYNTHETIC test record made by tests/data/make_synthetic.py, not DEM",
            "cstar": cstar, "n_particles": N0, "seed": 5, "dt_s": 2e-5, "hopper": "pyramid",
            "h_bed_m": H_BED, "T_d_s": None if censored else T_d, "blocked": T_d is None,
            "outcome": outcome, "sim_end_s": round(sim_end, 4),
            "wall_s": 0.0, "yade_version": "synthetic (not DEM)", "git_commit": "synthetic",
            "status": "complete", "alpha_true": alpha, "beta_true": beta}
    if censored:
        meta.update(t_max_s=t_max, T_d_true_s=T_d)
    (out / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")
    if case == "synthetic-cstar-0":
        z = np.linspace(0.005, 0.205, 21)
        sigma = np.where(z < 0.1, 900 * (z / 0.1) ** 3, 200 * (1 - (z - 0.1) / 0.115))
        with open(out / "wall_stress.csv", "w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(["z_m", "sigma_n_Pa"])
            for zi, si in zip(z, sigma):
                writer.writerow([f"{zi:.4f}", f"{si:.2f}"])


def main():
    rng = np.random.default_rng(5)
    root = HERE / "synthetic"
    for case, spec in CASES.items():
        write_case(root, rng, case, *spec)
        print(f"wrote {root / case}")


if __name__ == "__main__":
    main()
