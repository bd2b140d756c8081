"""Driver of the virtual direct shear tests (calibrating the contact parameters against Fig. 2): run series, fit Mohr-Coulomb, write the summary.

Plain python3 (numpy, scipy; no YADE import, no matplotlib). Usage:

  python3 yade_scripts/calibration.py run --tag dry --cstar 0 [--loads 25 50 75 100]
          [--force-factor F] [--box-mm 100] [--seed 1] [--travel-mm 20] [--v-mm-s 25] [--height-mm 44]
      runs `yade -n -j1 -x yade_scripts/shear_box.py` once per (c*, load), one at a
      time, into results/shear/<tag>/cstar-<c>/load-<kg>kg/; complete cases are skipped.
      --wall-plate: a wall yield locus (shear_box.py --wall-plate; analysis/jenike/compute.py reads a
      series tagged jenike-wall*).
  python3 yade_scripts/calibration.py yield-loci --tag TAG --cstar C --preshear-kg P1 P2 P3
          [--fractions 0.25 0.5 0.75] [--force-factor F] [--preshear-mm 8] [--travel-mm 6]
          [--box-mm 60] [--height-mm 30] [--v-mm-s 5] [--seed 1]
      Jenike yield loci (shear_box.py --preshear-kg): for each consolidation load P, one test per
      failure load f P, into results/shear/<tag>/cstar-<c>/pre-<P>kg/load-<fP>kg/ (analysis/jenike/
      reads them); complete cases are skipped.
  python3 yade_scripts/calibration.py summarize [--chosen TAG ...]
      fits tau = c + sigma_n tan(phi) (least squares, scipy.stats.linregress) through
      the peak and through the residual shear stress of every (tag, c*) series and
      writes results/shear/summary.json; with --chosen, also results/shear/calibration.json
      (the fits of the chosen series against the paper's targets, and params.CALIBRATION).

Paper targets (Sect. 2, Fig. 2, Table 1): dry phi = 43 deg (Table 1 "Dry w = 0 %"; 42.7 deg
natural), c ~ 0; wet (c* = 1) phi = 39.1 deg, c = c_max = 10.6 kPa; tolerance 3 deg and 20 %.
"""
import argparse
import glob
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
from scipy import stats

import case_io
import params  # pure-number part only; its YADE builders are not called here

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SHEAR = os.path.join(REPO, "results", "shear")

LOADS_KG = (25.0, 50.0, 75.0, 100.0)   # Sect. 2: dry tests at 25, 50, 75, 100 kg
TARGETS = {"dry": {"cstar": 0.0, "phi_deg": 43.0, "c_Pa": 0.0},
           "wet": {"cstar": 1.0, "phi_deg": 39.1, "c_Pa": params.C_MAX_PA}}
TOL_PHI_DEG, TOL_C_REL = 3.0, 0.20


def case_dir(tag, c_star, load_kg):
    return os.path.join(SHEAR, tag, f"cstar-{c_star:g}", f"load-{load_kg:g}kg")


def is_complete(out):
    try:
        with open(os.path.join(out, "meta.json")) as f:
            return json.load(f).get("status") == "complete"
    except (OSError, ValueError):
        return False


def run_case(out, a, c_star, load, extra=()):
    """One shear_box.py test into `out` (skipped when complete): the series options of `a`, then extra.
    Returns its wall time (s), or None when it was skipped."""
    if is_complete(out):
        print(f"calibration: {out} complete, skipped", flush=True)
        return None
    cmd = [*case_io.yade_command(), "-n", "-j1", "-x", os.path.join(HERE, "shear_box.py"), "--cstar", str(c_star),
           "--load-kg", str(load), "--out", out, "--box-mm", str(a.box_mm), "--seed", str(a.seed),
           "--travel-mm", str(a.travel_mm), "--v-mm-s", str(a.v_mm_s), "--height-mm", str(a.height_mm), *extra]
    if a.force_factor is not None:
        cmd += ["--force-factor", str(a.force_factor)]
    if a.mu is not None:
        cmd += ["--mu", str(a.mu)]
    if a.law:
        cmd += ["--law", a.law]
    os.makedirs(out, exist_ok=True)
    print("calibration: " + " ".join(cmd), flush=True)
    t0 = time.monotonic()
    with open(os.path.join(out, "shear_box.log"), "w") as log:
        proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                              env=dict(os.environ, OMP_NUM_THREADS="1"))
    if proc.returncode != 0 or not is_complete(out):
        sys.exit(f"calibration: case {out} failed (exit {proc.returncode}); see its shear_box.log")
    return time.monotonic() - t0


class Progress:
    """'test k/n' lines with an ETA: the tests left times the mean wall time of those run so far."""

    def __init__(self, n):
        self.n, self.k, self.times = n, 0, []

    def done(self, wall_s):
        self.k += 1
        if wall_s is not None:
            self.times.append(wall_s)
        left = self.n - self.k
        eta = (f", ETA {left * sum(self.times) / len(self.times) / 60:.0f} min" if self.times and left
               else "")
        took = "" if wall_s is None else f" in {wall_s / 60:.1f} min"
        print(f"calibration: test {self.k}/{self.n} done{took}{eta}", flush=True)


def run_series(a):
    """Run the missing cases of one series, one YADE job at a time (--wall-plate: a wall yield locus)."""
    progress = Progress(len(a.cstar) * len(a.loads))
    for c_star in a.cstar:
        for load in a.loads:
            progress.done(run_case(case_dir(a.tag, c_star, load), a, c_star, load,
                                   (["--wall-plate", "--walls", a.walls] if a.wall_plate else [])))


def locus_dir(tag, c_star, preshear_kg, load_kg):
    return os.path.join(SHEAR, tag, f"cstar-{c_star:g}", f"pre-{preshear_kg:g}kg", f"load-{load_kg:g}kg")


def run_yield_loci(a):
    """The missing tests of a set of yield loci (one per consolidation load), one YADE job at a time."""
    progress = Progress(len(a.preshear_kg) * len(a.fractions))
    for i, pre in enumerate(a.preshear_kg):
        for j, f in enumerate(a.fractions):
            load = round(f * pre, 4)
            print(f"calibration: yield locus {i + 1}/{len(a.preshear_kg)}, failure load {load:g} kg", flush=True)
            progress.done(run_case(locus_dir(a.tag, a.cstar[0], pre, load), a, a.cstar[0], load,
                                   ["--preshear-kg", str(pre), "--preshear-mm", str(a.preshear_mm)]))


def mohr_coulomb(sigma, tau):
    """Least-squares tau = c + sigma tan(phi): phi (deg), c (Pa), their standard errors, r^2, n."""
    sigma, tau = np.asarray(sigma, float), np.asarray(tau, float)
    if len(sigma) < 3:
        raise ValueError(f"a Mohr-Coulomb fit needs >= 3 normal loads, got {len(sigma)}")
    fit = stats.linregress(sigma, tau)
    slope = fit.slope
    return {"phi_deg": math.degrees(math.atan(slope)),
            "phi_se_deg": math.degrees(fit.stderr / (1.0 + slope ** 2)),
            "c_Pa": float(fit.intercept), "c_se_Pa": float(fit.intercept_stderr),
            "tan_phi": float(slope), "r2": float(fit.rvalue ** 2), "n": int(len(sigma))}


def load_series():
    """{(tag, c*): [meta, ...]} of every complete case under results/shear/."""
    series = {}
    for path in sorted(glob.glob(os.path.join(SHEAR, "*", "cstar-*", "load-*kg", "meta.json"))):
        with open(path) as f:
            meta = json.load(f)
        if meta.get("status") != "complete":
            continue
        tag = os.path.relpath(path, SHEAR).split(os.sep)[0]
        series.setdefault((tag, meta["cstar"]), []).append(meta)
    return series


def summarize_series(tag, c_star, metas):
    metas = sorted(metas, key=lambda m: m["load_kg"])
    out = {"tag": tag, "cstar": c_star, "loads_kg": [m["load_kg"] for m in metas],
           "box_m": metas[0]["box_m"], "n_particles": [m["n_particles"] for m in metas],
           "calibration": (metas[0]["physics"].get("capillary") or {}).get("calibration"),
           "contact_law": metas[0]["physics"]["contact_law"],
           "points": [{k: m.get(k) for k in ("load_kg", "sigma_n_nominal_Pa", "sigma_overburden_Pa",
                                            "sigma_n_at_peak_Pa", "tau_peak_Pa", "disp_peak_m",
                                            "sigma_n_residual_Pa", "tau_residual_Pa", "tau_residual_se_Pa",
                                            "h_consolidated_m", "mean_overlap_over_radius", "wall_s")}
                      for m in metas]}
    if len(metas) >= 3:   # normal stress on the shear plane: plate load + weight of the upper half
        ob = [m.get("sigma_overburden_Pa") or 0.0 for m in metas]
        out["peak"] = mohr_coulomb([m["sigma_n_at_peak_Pa"] + o for m, o in zip(metas, ob)],
                                   [m["tau_peak_Pa"] for m in metas])
        out["residual"] = mohr_coulomb([m["sigma_n_residual_Pa"] + o for m, o in zip(metas, ob)],
                                       [m["tau_residual_Pa"] for m in metas])
    return out


def verdict(fit, target):
    """Does a fit meet the paper's target within 3 deg and 20 % (c near 0: within 20 % of c_max)?"""
    d_phi = fit["phi_deg"] - target["phi_deg"]
    c_scale = target["c_Pa"] if target["c_Pa"] > 0 else params.C_MAX_PA
    d_c = (fit["c_Pa"] - target["c_Pa"]) / c_scale
    return {"d_phi_deg": float(d_phi), "d_c_rel": float(d_c), "phi_ok": bool(abs(d_phi) <= TOL_PHI_DEG),
            "c_ok": bool(abs(d_c) <= TOL_C_REL)}


def summarize(a):
    series = [summarize_series(tag, c, metas) for (tag, c), metas in sorted(load_series().items())]
    write_json(os.path.join(SHEAR, "summary.json"), {
        "what": "virtual direct shear tests (yade_scripts/shear_box.py), Mohr-Coulomb fits per series",
        "fit": "tau = c + sigma_n tan(phi), scipy.stats.linregress; se from the regression (n - 2 dof)",
        "series": series})
    for s in series:
        for kind in ("peak", "residual"):
            if kind in s:
                f = s[kind]
                print(f"{s['tag']:>14} c*={s['cstar']:<5g} {kind:8} phi = {f['phi_deg']:5.1f} +- "
                      f"{f['phi_se_deg']:.1f} deg  c = {f['c_Pa'] / 1e3:6.2f} +- {f['c_se_Pa'] / 1e3:.2f} kPa")
    if a.chosen:
        chosen = [s for s in series if s["tag"] in a.chosen and "peak" in s]
        per_cstar = []
        for s in chosen:
            entry = {"tag": s["tag"], "cstar": s["cstar"], "box_m": s["box_m"], "loads_kg": s["loads_kg"],
                     "sigma_n_range_Pa": [min(p["sigma_n_nominal_Pa"] for p in s["points"]),
                                          max(p["sigma_n_nominal_Pa"] for p in s["points"])],
                     "force_factor": (s["calibration"] or {}).get("bridge_force_factor", 0.0),
                     "peak": s["peak"], "residual": s["residual"]}
            for name, target in TARGETS.items():
                if s["cstar"] == target["cstar"]:
                    entry["target"] = dict(target, name=name)
                    entry["peak_vs_target"] = verdict(s["peak"], target)
                    entry["residual_vs_target"] = verdict(s["residual"], target)
            per_cstar.append(entry)
        write_json(os.path.join(SHEAR, "calibration.json"), {
            "calibration_in_params": params.CALIBRATION,
            "machine": ("27-T2160 direct/residual shear machine: 100 x 100 mm box for the paper's loads "
                        "(25, 50, 75, 100 kg -> 24.5-98.1 kPa), 60 x 60 mm box for the silo-stress series; "
                        "normal force = load_kg * 9.81 N (+ weight of the upper half)"),
            "targets": TARGETS, "tolerance": {"phi_deg": TOL_PHI_DEG, "c_rel": TOL_C_REL},
            "per_series": sorted(per_cstar, key=lambda e: (e["box_m"], e["cstar"])),
            "notes": a.note or []})


def write_json(path, obj):
    """obj with the git commit it was made at, written atomically (case_io)."""
    case_io.write_atomic(path, json.dumps({**obj, "git_commit": case_io.git_commit()}, indent=1))
    print(f"calibration: wrote {os.path.relpath(path, REPO)}")


def _test_options(parser, box_mm, travel_mm, v_mm_s, height_mm, travel_what="shear displacement"):
    """The options every series passes to shear_box.py (the defaults differ by series kind)."""
    parser.add_argument("--tag", required=True, help="series name (folder under results/shear/)")
    parser.add_argument("--force-factor", type=float, default=None, help="override CALIBRATION bridge_force_factor")
    parser.add_argument("--law", default=None, help="contact law (shear_box.py --law; default: params' law for c*)")
    parser.add_argument("--box-mm", type=float, default=box_mm, help=f"box side, mm (default {box_mm:g})")
    parser.add_argument("--seed", type=int, default=1, help="packing seed")
    parser.add_argument("--mu", type=float, default=None,
                        help="sphere-sphere friction after the fill (default mu_st(c*))")
    parser.add_argument("--travel-mm", type=float, default=travel_mm, help=f"{travel_what}, mm (default {travel_mm:g})")
    parser.add_argument("--v-mm-s", type=float, default=v_mm_s, help=f"shear velocity, mm/s (default {v_mm_s:g})")
    parser.add_argument("--height-mm", type=float, default=height_mm,
                        help=f"settled sample height aimed at, mm (default {height_mm:g})")


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run one series of shear tests")
    _test_options(r, 100.0, 20.0, 25.0, 44.0)
    r.add_argument("--cstar", type=float, nargs="+", required=True, help="c* values, each in [0, 1]")
    r.add_argument("--loads", type=float, nargs="+", default=list(LOADS_KG), help="normal loads, kg")
    r.add_argument("--wall-plate", action="store_true",
                   help="Jenike's wall friction test: the sample slides over a plate of the wall material")
    r.add_argument("--walls", choices=("dry", "wet"), default="dry",
                   help="with --wall-plate: wet = liquid bridges to the plate (shear_box.py --walls wet)")
    y = sub.add_parser("yield-loci", help="Jenike yield loci: pre-shear, then shear to failure at lower loads")
    _test_options(y, 60.0, 6.0, 5.0, 30.0, travel_what="shear displacement after the pre-shear")
    y.add_argument("--cstar", type=float, nargs=1, required=True, help="c*, in [0, 1]")
    y.add_argument("--preshear-kg", type=float, nargs="+", required=True, help="consolidation loads, kg")
    y.add_argument("--fractions", type=float, nargs="+", default=[0.25, 0.5, 0.75],
                   help="failure loads as fractions of the consolidation load, each in (0, 1) (default 0.25 0.5 0.75)")
    y.add_argument("--preshear-mm", type=float, default=8.0, help="pre-shear displacement, mm (default 8)")
    s = sub.add_parser("summarize", help="fit every series; write summary.json (and calibration.json)")
    s.add_argument("--chosen", nargs="*", default=None, help="tags of the series that make the calibration")
    s.add_argument("--note", nargs="*", default=None, help="notes copied into calibration.json")
    a = p.parse_args(argv)
    if a.cmd in ("run", "yield-loci") and (not a.tag or os.sep in a.tag or a.tag.startswith(".")):
        raise ValueError(f"--tag must be a plain folder name, got {a.tag!r}")
    if a.cmd == "run":
        for c in a.cstar:
            params._check("--cstar", c, 0.0, 1.0)
        for load in a.loads:
            params._check("--loads", load, 1e-3, 500.0)
        run_series(a)
    elif a.cmd == "yield-loci":
        params._check("--cstar", a.cstar[0], 0.0, 1.0)
        for pre in a.preshear_kg:
            params._check("--preshear-kg", pre, 1e-3, 500.0)
        for f in a.fractions:
            if not 0.0 < f < 1.0:
                raise ValueError(f"--fractions must each be in (0, 1), got {f}")
        run_yield_loci(a)
    else:
        summarize(a)


if __name__ == "__main__":
    main(sys.argv[1:])
