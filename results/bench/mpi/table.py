"""Markdown tables of the silo_mpi.py summaries in this folder (plain Python).

Usage: python3 results/bench/mpi/table.py [results/bench/mpi]
"""
import glob
import json
import os
import sys


def rows(folder):
    """The summaries (*.json written by silo_mpi.py --json), sorted by scale, ranks, steps."""
    out = [json.load(open(p)) | {"file": os.path.basename(p)} for p in glob.glob(os.path.join(folder, "*.json"))]
    return sorted(out, key=lambda r: (r["scale"], r["ranks"], r["steps"]))


def fmt(v, spec):
    return "-" if v is None else format(v, spec)


def main(argv):
    folder = argv[0] if argv else os.path.dirname(os.path.abspath(__file__))
    rs = rows(folder)
    print("| file | S | spheres | ranks (workers) | steps timed | wall/step (ms) | particle-steps/s "
          "| CPU s per rank | CPU ms/step (all ranks) | conserved |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rs:
        print(f"| {r['file']} | {r['scale']:g} | {r['particles']} | {r['ranks']} ({r['workers']}) | {r['steps_timed']} "
              f"| {fmt(r['wall_per_step_s'] and 1e3 * r['wall_per_step_s'], '.2f')} "
              f"| {fmt(r['particle_steps_per_s'], '.3g')} | {', '.join(f'{c:.1f}' for c in r['cpu_s_per_rank'])} "
              f"| {1e3 * sum(r['cpu_s_per_rank']) / r['steps']:.2f} | {r['conserved']} |")
    print()
    print("| file | S | spheres | simulated (s) | rate fit from (s) | W_DEM (kg/s) | W_DEM/A (kg/s/m^2) "
          "| Beverloo x Rose-Tanaka (kg/s/m^2) | DEM / corrected | rho_b (kg/m^3) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rs:
        if r["rate_kg_s"] is None:
            continue
        print(f"| {r['file']} | {r['scale']:g} | {r['particles']} | {r['sim_s']:.2f} | {r['t_rate_s']:g} "
              f"| {r['rate_kg_s']:.3f} | {r['rate_kg_s_m2']:.0f} | {r['beverloo_corrected_kg_s_m2']:.0f} "
              f"| {r['ratio_dem_to_corrected']:.2f} | {r['rho_b_kg_m3']:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
