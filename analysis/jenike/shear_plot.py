"""Plots of the virtual shear tests: tau vs sigma_n with the fitted Mohr-Coulomb lines (Fig. 2 analogue).

Plain python3 with matplotlib (not a YADE script; in analysis/ because yade_scripts/ has no matplotlib; calibration.py writes
results/shear/summary.json). Usage:
    python3 -m analysis.jenike.shear_plot [--tags dry ff600 ...]
Writes results/shear/mohr_coulomb.png (peak and residual panels) and, per series,
results/shear/<tag>/tau_disp.png (tau over shear displacement for each load).
"""
import argparse
import csv
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from ..core.figure import plt, save_figure

SHEAR = str(Path(__file__).resolve().parents[2] / "results" / "shear")
PAPER = [("paper dry (Table 1)", 43.0, 0.0, "k:"), ("paper wet c_max", 39.1, 10.6e3, "k--")]


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tags", nargs="*", default=None, help="series to draw (default: all)")
    p.add_argument("--out", default="mohr_coulomb.png", help="file name under results/shear/")
    a = p.parse_args(argv)
    with open(os.path.join(SHEAR, "summary.json")) as f:
        series = [s for s in json.load(f)["series"] if "peak" in s and (not a.tags or s["tag"] in a.tags)]
    if not series:
        raise ValueError(f"no fitted series with tags {a.tags} in results/shear/summary.json")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    s_max = 1.15 * max(pt["sigma_n_at_peak_Pa"] for s in series for pt in s["points"]) / 1e3
    for ax, kind, skey, tkey in ((axes[0], "peak", "sigma_n_at_peak_Pa", "tau_peak_Pa"),
                                 (axes[1], "residual", "sigma_n_residual_Pa", "tau_residual_Pa")):
        x = np.linspace(0, s_max, 50)
        for name, phi, c, style in PAPER:
            if c / 1e3 < 0.5 * s_max:   # the 10.6 kPa line would dwarf a low-stress plot
                ax.plot(x, c / 1e3 + x * math.tan(math.radians(phi)), style, lw=1, label=name)
        ax.plot(x, 0.115 + x * math.tan(math.radians(39.1)), "k-.", lw=1,
                label="Table 1 wet: c = sigma_cp / (2 tan(45 + phi/2)) = 0.115 kPa")
        for s in series:
            f = s[kind]
            sig = [(pt[skey] + (pt.get("sigma_overburden_Pa") or 0.0)) / 1e3 for pt in s["points"]]
            tau = [pt[tkey] / 1e3 for pt in s["points"]]
            line, = ax.plot(sig, tau, "o")
            ax.plot(x, f["c_Pa"] / 1e3 + x * f["tan_phi"], "-", color=line.get_color(),
                    label=(f"{s['tag']} c*={s['cstar']:g}: phi {f['phi_deg']:.1f}$\\pm${f['phi_se_deg']:.1f} deg, "
                           f"c {f['c_Pa'] / 1e3:.1f}$\\pm${f['c_se_Pa'] / 1e3:.1f} kPa"))
        ax.set_xlim(0, s_max)
        ax.set_ylim(bottom=0)
        ax.set_xlabel("normal stress on the shear plane sigma_n (kPa)")
        ax.set_title(f"{kind} shear stress, DEM direct shear {series[0]['box_m'] * 1e3:.0f} mm box")
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("shear stress tau (kPa)")
    fig.tight_layout()
    out = Path(SHEAR) / a.out
    save_figure(fig, out.parent, out.stem, exts=(out.suffix.lstrip(".") or "png",), dpi=120, bbox_inches=None)
    print(f"shear_plot: wrote {out}")
    for s in series:
        fig, ax = plt.subplots(figsize=(6, 4))
        for pt in s["points"]:
            path = os.path.join(SHEAR, s["tag"], f"cstar-{s['cstar']:g}", f"load-{pt['load_kg']:g}kg", "shear.csv")
            rows = list(csv.DictReader(open(path)))
            ax.plot([float(r["disp_m"]) * 1e3 for r in rows], [float(r["tau_Pa"]) / 1e3 for r in rows],
                    lw=0.8, label=f"{pt['load_kg']:g} kg")
        ax.set_xlabel("shear displacement (mm)")
        ax.set_ylabel("tau (kPa)")
        ax.set_title(f"{s['tag']}, c* = {s['cstar']:g}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        out = Path(SHEAR) / s["tag"] / f"tau_disp_cstar-{s['cstar']:g}.png"
        save_figure(fig, out.parent, out.stem, exts=("png",), dpi=110, bbox_inches=None)
        print(f"shear_plot: wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
