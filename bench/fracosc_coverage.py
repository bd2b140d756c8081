"""Coverage of fracosc.fit's standard errors and intervals on synthetic records of known truth.

    python3 -m bench.fracosc_coverage [--replicates 100] [--rows all|quick] [--jobs 2] [--log FILE]

With --log every fit is appended to FILE (one JSON line) as it finishes and fits already in
it are not redone, so an interrupted run continues where it stopped and the table can be
built from it at any time (--summarise). The replicates run seed by seed across all rows,
so every row has about the same number of fits when a run is stopped.

Truth: eq. (8) as the scheme extrapolated to N -> inf (Richardson from N = 4096, 8192,
16384), T = 25 s, h_end = 0.2, 200 samples; complete records (t in [0, 30] s, T and
h_end fitted) and partial ones (t in [0, 15] s, partial=True); Gaussian noise 0.5 % and
2 % of h_end. For alpha and beta* it prints the bias (mean of estimate - truth), the
spread over se (std of (estimate - truth) / se; 1 if the se is honest) and the fraction
of fits with the truth inside +-1 se and +-2 se (goal 60-76 % and 90-98 %). Fits whose
parameter is flagged not identified, or with success False, are counted apart. The
"prof" columns use the intervals `fit` reports (`intervals`): profile likelihood, or for
alpha within 3 se of the bound alpha <= 1 the Feldman-Cousins interval.
"""
import argparse
import json
import math
import os
import time

import numpy as np

from fracosc.fitting import STATUS_MESSAGES, fit
from fracosc.scheme import solve

#: the coverage log of the committed tables (fracosc_coverage.md), one fit a line
LOG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fracosc_coverage_log.jsonl")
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


_CURVES = {}


def fit_one(job):
    """One replicate (alpha, beta, kind, noise, seed, profile[, fc]) -> a JSON-able dict.

    profile=True: the default fit (profile likelihood, Feldman-Cousins near alpha = 1); the log
    keeps the reported interval ("iv"), the profile interval it replaced near the bound ("iv_prof")
    and the linearised +-1/+-2 se ("iv_lin"), so the three modes of the trade table come from
    one fit. profile=False: fit(profile=False, feldman_cousins=False), linearised only."""
    alpha, beta, kind, noise, seed, profile = job[:6]
    fc = job[6] if len(job) > 6 else profile        # Feldman-Cousins near alpha = 1 (default: with the profile)
    if (alpha, beta) not in _CURVES:
        _CURVES[alpha, beta] = truth_curve(alpha, beta)
    tg, u = _CURVES[alpha, beta]
    t = np.linspace(0.0, 30.0 if kind == "complete" else 15.0, N_POINTS)
    y = H_END * np.interp(np.clip(t / T_TRUE, 0.0, 1.0), tg, u)
    y = y + np.random.default_rng(seed).normal(0.0, noise * H_END, t.size)
    c0 = time.process_time()
    r = fit(t, y, partial=(kind == "partial"), profile=profile, feldman_cousins=fc)
    out = dict(row=[alpha, beta, kind, noise], seed=seed, profile=profile, cpu_s=time.process_time() - c0,
               success=bool(r.success), status=STATUS_MESSAGES[r.status], describes_data=bool(r.describes_data),
               not_identified=list(r.not_identified))
    for name, est, se in (("alpha", r.alpha, r.alpha_se), ("beta", r.beta, r.beta_se)):
        iv = r.intervals.get(name, {})
        rep = [iv.get(k) for k in ("lo", "hi", "lo2", "hi2")]
        prof = iv.get("replaced", iv)
        lo, hi = r.bounds.get(name, (None, None))
        lin = None
        if se is not None and np.isfinite(se):
            lo_, hi_ = (-np.inf if lo is None else lo), (np.inf if hi is None else hi)
            lin = [max(est - se, lo_), min(est + se, hi_), max(est - 2 * se, lo_), min(est + 2 * se, hi_)]
        out[name] = dict(est=est, se=se if np.isfinite(se) else None, iv=rep,
                         iv_prof=[prof.get(k) for k in ("lo", "hi", "lo2", "hi2")], iv_lin=lin,
                         method=iv.get("method", ""), kind=iv.get("kind", ""))
    return out


#: interval of a log entry by mode: "reported" (the fit's intervals), "profile" (the profile
#: interval, also where Feldman-Cousins replaced it), "linearised" (+-1 / +-2 se)
IV_KEYS = {"reported": "iv", "profile": "iv_prof", "linearised": "iv_lin"}


def failed(f):
    """A failed fit: the optimiser or the solver gave up (status "failed"). A fit that converged
    but flags alpha as not identified, or finds that eq. (8) does not describe the data, is not a
    failure: it is counted apart (`unidentified`)."""
    return f.get("status", "ok" if f["success"] else "failed") == "failed"


def summarise(fits, alpha, beta, kind, noise, mode="reported"):
    """The row's statistics (as `one_row`) from the fit dicts of `fit_one`; coverage of the
    intervals of `mode` (IV_KEYS) over the usable fits where the parameter is identified."""
    mine = [f for f in fits if f["row"] == [alpha, beta, kind, noise]]
    key = IV_KEYS[mode]
    out = dict(truth=(alpha, beta), kind=kind, noise=noise, n=len(mine),
               failed=sum(failed(f) for f in mine),
               unusable=sum(not f["success"] and not failed(f) for f in mine),
               not_identified=sum(bool(f["not_identified"]) for f in mine if f["success"]),
               cpu_s=float(np.mean([f["cpu_s"] for f in mine])) if mine else np.nan,
               cpu_median=float(np.median([f["cpu_s"] for f in mine])) if mine else np.nan)
    for name, truth in (("alpha", alpha), ("beta", beta)):
        ok = [f for f in mine if f["success"] and name not in f["not_identified"] and f[name]["se"]]
        ee = np.array([f[name]["est"] - truth for f in ok])
        zz = np.array([(f[name]["est"] - truth) / f[name]["se"] for f in ok])
        ivs = [f[name].get(key) if key != "iv" else f[name]["iv"] for f in ok]
        ivs = [iv if iv is not None and None not in iv else (f[name]["iv"] if key == "iv_prof" else None)
               for iv, f in zip(ivs, ok)]
        ins = np.array([(iv[0] <= truth <= iv[1], iv[2] <= truth <= iv[3]) for iv in ivs
                        if iv is not None and None not in iv], dtype=float).reshape(-1, 2)
        n_fc = sum("Feldman-Cousins" in f[name]["method"] for f in ok)
        out[name] = dict(m=len(ok), bias=float(ee.mean()) if ee.size else np.nan,
                         spread=float(np.std(zz)) if zz.size else np.nan,
                         cov1=float(np.mean(np.abs(zz) <= 1)) if zz.size else np.nan,
                         cov2=float(np.mean(np.abs(zz) <= 2)) if zz.size else np.nan,
                         pcov1=float(ins[:, 0].mean()) if ins.size else np.nan,
                         pcov2=float(ins[:, 1].mean()) if ins.size else np.nan, n_fc=n_fc,
                         flagged=sum(name in f["not_identified"] for f in mine if f["success"]))
    return out


#: a parameter needs this many usable fits with it identified for its coverage to count in the
#: verdict; below that the row says how often it was flagged "not identified" instead
MIN_IDENTIFIED = 20


def verdict(row, key1="pcov1", key2="pcov2"):
    """"ok" when the coverages of alpha (and of beta* where it is identified in at least
    MIN_IDENTIFIED fits) lie in the goal bands (60-76 %, 90-98 %) and no fit failed; a coverage
    outside a band but within 2 binomial standard errors of it (sqrt(p (1-p) / m), m fits) is
    "within sampling error" rather than "outside goal". A beta* the records do not identify is
    flagged in the fits ("beta* flagged not identified in k of n"), not a miss."""
    reasons, loose, flags = [], [], []
    if row.get("failed"):
        reasons.append(f"{row['failed']} failed fits")
    for name in ("alpha", "beta"):
        s = row[name]
        if name == "beta" and s["m"] < MIN_IDENTIFIED:
            flags.append(f"beta* flagged not identified in {s.get('flagged', '?')} of {row.get('n', '?')}")
            continue
        if s["m"] == 0:
            reasons.append(f"{name}: not identified / no usable fit")
            continue
        for key, lo, hi in ((key1, 0.60, 0.76), (key2, 0.90, 0.98)):
            p = s[key]
            if lo <= p <= hi:
                continue
            target = lo if p < lo else hi
            sd = math.sqrt(target * (1.0 - target) / s["m"])
            (loose if abs(p - target) <= 2.0 * sd else reasons).append(f"{name} {_pct(p)} %")
    tail = ("; " + "; ".join(flags)) if flags else ""
    if reasons:
        return "outside goal: " + ", ".join(reasons + loose) + tail
    return ("ok" if not loose else "within sampling error: " + ", ".join(loose)) + tail


#: the three fit modes of the trade table: (label, log entries of profile=..., interval kind)
TRADE_MODES = (("linearised se only: fit(profile=False, feldman_cousins=False)", False, "reported"),
               ("profile likelihood: fit(feldman_cousins=False)", True, "profile"),
               ("profile + Feldman-Cousins near alpha = 1: fit() (default)", True, "reported"))


def trade_table(fits, rows=None):
    """The speed/accuracy trade, one row per fit mode (TRADE_MODES) and record class (complete /
    partial x noise, pooled over the four truths): CPU per fit (median, mean), coverage of alpha
    and of beta* (68 / 95 %, over the usable fits where the parameter is identified), and the shares
    of failed fits, of fits with alpha not identified (or not usable), and with beta* not
    identified. Rows of the table: (mode, record, noise, fits, cells...)."""
    out = []
    for label, profile, mode in TRADE_MODES:
        mine = [f for f in fits if f["profile"] == profile and "status" in f]
        for kind in ("complete", "partial"):
            for noise in NOISES:
                cell = [f for f in mine if f["row"][2] == kind and f["row"][3] == noise]
                if not cell:
                    continue
                stats = [summarise(cell, a, b, kind, noise, mode=mode) for a, b in TRUTHS]
                stats = [st for st in stats if st["n"]]
                cpu = np.array([f["cpu_s"] for f in cell])
                n = len(cell)

                def pooled(name, key):
                    m = sum(st[name]["m"] for st in stats)
                    if m == 0:
                        return "-"
                    return f"{100 * sum(st[name][key] * st[name]['m'] for st in stats if st[name]['m']) / m:.0f}"
                m_a = sum(st["alpha"]["m"] for st in stats)
                m_b = sum(st["beta"]["m"] for st in stats)
                n_fail = sum(failed(f) for f in cell)
                n_unusable = sum(not f["success"] and not failed(f) for f in cell)
                n_beta = sum("beta" in f["not_identified"] for f in cell if f["success"])
                out.append([label, kind, f"{100 * noise:g} %", str(n), f"{np.median(cpu):.2f} ({cpu.mean():.2f})",
                            f"{pooled('alpha', 'pcov1')} / {pooled('alpha', 'pcov2')} ({m_a})",
                            f"{pooled('beta', 'pcov1')} / {pooled('beta', 'pcov2')} ({m_b})",
                            f"{100 * n_fail / n:.0f} %", f"{100 * n_unusable / n:.0f} %", f"{100 * n_beta / n:.0f} %"])
    return out


def print_trade(fits):
    """Print `trade_table` as Markdown."""
    reps = {}
    for f in fits:
        if "status" in f:
            reps.setdefault((f["profile"], f["row"][2]), set()).add(f["seed"])
    print("## The speed/accuracy trade of fracosc.fit (synthetic records of known truth, `--log`)\n")
    print("Pooled over the truths (alpha, beta*) = " + ", ".join(f"({a}, {b})" for a, b in TRUTHS)
          + f"; 200 points, T = {T_TRUE:g} s, h_end = {H_END}; complete: t to 30 s, partial: t to 15 s. "
          "Coverage: truth inside the 68.3 / 95.45 % interval (goal 60-76 / 90-98 %), over the usable fits "
          "where the parameter is identified (their number in brackets). failed: the fit gave up; "
          "unusable: alpha not identified, eq. (8) does not describe the data, or another bound; "
          "beta* n.i.: usable fits with beta* flagged not identified. CPU: process time per fit, "
          "median (mean), on the machine and load of the run that made the log.\n")
    print("replicates: " + "; ".join(f"{'profile' if p else 'linearised'} {k}: seeds {min(v)}..{max(v)} ({len(v)})"
                                      for (p, k), v in sorted(reps.items())) + "\n")
    header = ["mode", "record", "noise", "fits", "CPU s / fit", "alpha 68 / 95 % (fits)", "beta* 68 / 95 % (fits)",
              "failed", "unusable", "beta* n.i."]
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for r in trade_table(fits):
        print("| " + " | ".join(r) + " |")
    print()


def _pct(x):
    return "-" if not np.isfinite(x) else f"{100 * x:.0f}"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--replicates", type=int, default=100)
    p.add_argument("--rows", choices=("all", "quick"), default="all")
    p.add_argument("--jobs", type=int, default=1, help="worker processes")
    p.add_argument("--no-profile", action="store_true", help="linearised se only (fit(profile=False))")
    p.add_argument("--log", default=None, help="append every fit to this JSON-lines file; skip fits already in it")
    p.add_argument("--summarise", action="store_true", help="only print the table of the fits in --log")
    p.add_argument("--trade", action="store_true",
                   help="only print the speed/accuracy trade table of the fits in --log (all three modes)")
    p.add_argument("--alpha", type=float, default=None, help="only the rows of this true alpha (e.g. 0.99)")
    p.add_argument("--kind", choices=("complete", "partial"), default=None, help="only these records")
    p.add_argument("--mode", choices=tuple(IV_KEYS), default="reported",
                   help="intervals whose coverage the prof columns give (default: the reported ones)")
    args = p.parse_args(argv)
    truths = TRUTHS if args.rows == "all" else TRUTHS[1:2]
    profile = not args.no_profile
    rows = [(a, b, kind, noise) for a, b in truths for kind in ("complete", "partial") for noise in NOISES
            if (args.alpha is None or a == args.alpha) and (args.kind is None or kind == args.kind)]
    fits = []
    if args.log and os.path.exists(args.log):
        with open(args.log) as fh:
            fits = [json.loads(line) for line in fh if line.strip()]
    if args.trade:
        print_trade([f for f in fits if f["seed"] < args.replicates])
        return
    fits = [f for f in fits if f["profile"] == profile and "status" in f]   # this mode and this code's log only
    done = {(tuple(f["row"]), f["seed"]) for f in fits}
    jobs = [(a, b, kind, noise, seed, profile) for seed in range(args.replicates) for a, b, kind, noise in rows
            if ((a, b, kind, noise), seed) not in done]
    t0 = time.perf_counter()
    if jobs and not args.summarise:
        log = open(args.log, "a") if args.log else None
        if args.jobs > 1:
            import multiprocessing
            pool = multiprocessing.get_context("fork").Pool(args.jobs)
            results = pool.imap(fit_one, jobs)
        else:
            pool, results = None, map(fit_one, jobs)
        for f in results:
            fits.append(f)
            if log:
                log.write(json.dumps(f) + "\n")
                log.flush()
        if pool:
            pool.close()
    fits = [f for f in fits if f["seed"] < args.replicates]
    print(f"## Coverage of fit's uncertainties (up to {args.replicates} replicates a row, seeds 0..{args.replicates - 1})\n")
    print("lin: truth within +-1 / +-2 linearised se; prof: truth inside the reported 68.3 % / 95.45 % "
          "interval (`intervals`: profile likelihood, or Feldman-Cousins for alpha near 1 (FC = how many)). "
          "Goal 60-76 / 90-98 %. spread/se = std((est - truth)/se).\n")
    print("| alpha | beta* | record | noise | fits | ok fits a/b | alpha bias | alpha spread/se | alpha lin "
          "| alpha prof (FC) | beta* bias | beta* spread/se | beta* lin | beta* prof | failed / unusable / not identified "
          "| CPU s / fit (median) | verdict (prof) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    _print_rows((summarise(fits, *r, mode=args.mode) for r in rows), profile)
    print(f"\n({time.perf_counter() - t0:.0f} s wall)")


def _print_rows(rows, profile):
    for r in rows:
        if r["n"] == 0:
            continue
        a, b = r["alpha"], r["beta"]
        ver = verdict(r) if profile else verdict(r, "cov1", "cov2")
        fc = f" ({a['n_fc']})" if a.get("n_fc") else ""
        print(f"| {r['truth'][0]} | {r['truth'][1]} | {r['kind']} | {100 * r['noise']:g} % | {r['n']} | "
              f"{a['m']}/{b['m']} | {a['bias']:+.2g} | {a['spread']:.2f} | {_pct(a['cov1'])} / {_pct(a['cov2'])} | "
              f"{_pct(a['pcov1'])} / {_pct(a['pcov2'])}{fc} | {b['bias']:+.2g} | {b['spread']:.2f} | "
              f"{_pct(b['cov1'])} / {_pct(b['cov2'])} | {_pct(b['pcov1'])} / {_pct(b['pcov2'])} | "
              f"{r['failed']} / {r['unusable']} / {r['not_identified']} | {r.get('cpu_s', float('nan')):.2g} "
              f"({r.get('cpu_median', float('nan')):.2g}) | {ver} |", flush=True)


if __name__ == "__main__":
    main()
