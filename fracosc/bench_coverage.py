"""Coverage of fracosc.fit's standard errors on synthetic records of known truth (issue 13).

    python3 -m fracosc.bench_coverage [--replicates 200] [--rows all|quick]

Truth: eq. (8) as the scheme extrapolated to N -> inf (Richardson from N = 4096, 8192,
16384), T = 25 s, h_end = 0.2, 200 samples; complete records (t in [0, 30] s, T and
h_end fitted) and partial ones (t in [0, 15] s, partial=True); Gaussian noise 0.5 % and
2 % of h_end. For alpha and beta* it prints the bias (mean of estimate - truth), the
spread over se (std of (estimate - truth) / se; 1 if the se is honest) and the fraction
of fits with the truth inside +-1 se and +-2 se (goal 60-76 % and 90-98 %). Fits whose
parameter is flagged not identified, or with success False, are counted apart.
"""
import argparse
import time

import numpy as np

from .fitting import fit
from .scheme import solve

TRUTHS = ((0.99, 3.6), (0.72, 3.1), (0.5, 1.0), (0.2, 0.5))
T_TRUE, H_END, N_POINTS = 25.0, 0.2, 200
NOISES = (0.005, 0.02)               # fraction of h_end


def truth_curve(alpha, beta, N=4096):
    """(t* grid, unit solution) extrapolated to N -> inf from N, 2N, 4N (Richardson)."""
    u1, u2, u4 = (solve(alpha, beta, N=k)[1] for k in (N, 2 * N, 4 * N))
    d1, d2 = u2[::2] - u1, u4[::4] - u2[::2]
    r = np.linalg.norm(d2) / np.linalg.norm(d1)
    return np.linspace(0.0, 1.0, N + 1), u4[::4] + d2 * r / (1.0 - r)


def one_row(alpha, beta, kind, noise, replicates, seed=0, curve=None, profile=True):
    """dict of the row's statistics over `replicates` fits with seeds seed..seed+replicates-1.

    Per parameter: m (fits where it is identified), bias, spread (std of (est - truth)/se),
    cov1/cov2 (truth within +-1/+-2 linearised se), and with profile=True pcov1/pcov2 (truth
    inside the reported 68.3 % / 95.45 % interval of `intervals`, the profile-likelihood one).
    """
    tg, u = truth_curve(alpha, beta) if curve is None else curve
    t = np.linspace(0.0, 30.0 if kind == "complete" else 15.0, N_POINTS)
    clean = H_END * np.interp(np.clip(t / T_TRUE, 0.0, 1.0), tg, u)
    z = {"alpha": [], "beta": []}
    err = {"alpha": [], "beta": []}
    inside = {"alpha": [], "beta": []}
    n_fail = n_noid = 0
    for k in range(replicates):
        y = clean + np.random.default_rng(seed + k).normal(0.0, noise * H_END, t.size)
        r = fit(t, y, partial=(kind == "partial"), profile=profile)
        if not r.success:
            n_fail += 1
            continue
        if r.not_identified:
            n_noid += 1
        for name, truth, est, se in (("alpha", alpha, r.alpha, r.alpha_se), ("beta", beta, r.beta, r.beta_se)):
            if name in r.not_identified:
                continue
            err[name].append(est - truth)
            z[name].append((est - truth) / se if se > 0 else np.inf)
            iv = r.intervals[name]
            inside[name].append((iv["lo"] <= truth <= iv["hi"], iv["lo2"] <= truth <= iv["hi2"]))
    out = dict(truth=(alpha, beta), kind=kind, noise=noise, n=replicates, failed=n_fail, not_identified=n_noid)
    for name in ("alpha", "beta"):
        zz, ee = np.abs(np.array(z[name])), np.array(err[name])
        ins = np.array(inside[name], dtype=float).reshape(-1, 2)
        out[name] = dict(m=int(zz.size), bias=float(ee.mean()) if ee.size else np.nan,
                         spread=float(np.std(np.array(z[name]))) if zz.size else np.nan,
                         cov1=float(np.mean(zz <= 1)) if zz.size else np.nan,
                         cov2=float(np.mean(zz <= 2)) if zz.size else np.nan,
                         pcov1=float(ins[:, 0].mean()) if ins.size else np.nan,
                         pcov2=float(ins[:, 1].mean()) if ins.size else np.nan)
    return out


def _row_job(job):
    alpha, beta, kind, noise, replicates, profile = job
    return one_row(alpha, beta, kind, noise, replicates, curve=truth_curve(alpha, beta), profile=profile)


def verdict(row, key1="pcov1", key2="pcov2"):
    reasons = []
    for name in ("alpha", "beta"):
        s = row[name]
        if s["m"] == 0:
            reasons.append(f"{name}: not identified / no usable fit")
        elif not (0.60 <= s[key1] <= 0.76 and 0.90 <= s[key2] <= 0.98):
            reasons.append(f"{name} outside goal")
    return "ok" if not reasons else "; ".join(reasons)


def _pct(x):
    return "-" if not np.isfinite(x) else f"{100 * x:.0f}"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--replicates", type=int, default=200)
    p.add_argument("--rows", choices=("all", "quick"), default="all")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (rows run in parallel)")
    p.add_argument("--no-profile", action="store_true", help="linearised se only (fit(profile=False))")
    args = p.parse_args(argv)
    truths = TRUTHS if args.rows == "all" else TRUTHS[1:2]
    profile = not args.no_profile
    jobs = [(a, b, kind, noise, args.replicates, profile) for a, b in truths
            for kind in ("complete", "partial") for noise in NOISES]
    print(f"## Coverage of fit's uncertainties ({args.replicates} replicates a row, seeds 0..{args.replicates - 1})\n")
    print("lin: truth within +-1 / +-2 linearised se; prof: truth inside the reported 68.3 % / 95.45 % "
          "interval (`intervals`, profile likelihood). Goal 60-76 / 90-98 %. spread/se = std((est - truth)/se).\n")
    print("| alpha | beta* | record | noise | ok fits | alpha bias | alpha spread/se | alpha lin | alpha prof "
          "| beta* bias | beta* spread/se | beta* lin | beta* prof | failed / not identified | verdict (prof) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    if args.jobs > 1:
        import multiprocessing
        with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
            rows = pool.imap_unordered(_row_job, jobs)   # rows print as they finish
            _print_rows(rows, profile)
    else:
        _print_rows(map(_row_job, jobs), profile)
    print(f"\n({time.perf_counter() - t0:.0f} s wall)")


def _print_rows(rows, profile):
    for r in rows:
        a, b = r["alpha"], r["beta"]
        ver = verdict(r) if profile else verdict(r, "cov1", "cov2")
        print(f"| {r['truth'][0]} | {r['truth'][1]} | {r['kind']} | {100 * r['noise']:g} % | {a['m']}/{b['m']} | "
              f"{a['bias']:+.2g} | {a['spread']:.2f} | {_pct(a['cov1'])} / {_pct(a['cov2'])} | "
              f"{_pct(a['pcov1'])} / {_pct(a['pcov2'])} | {b['bias']:+.2g} | {b['spread']:.2f} | "
              f"{_pct(b['cov1'])} / {_pct(b['cov2'])} | {_pct(b['pcov1'])} / {_pct(b['pcov2'])} | "
              f"{r['failed']} / {r['not_identified']} | {ver} |", flush=True)


if __name__ == "__main__":
    main()
