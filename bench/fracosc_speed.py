"""Speed and accuracy tables of fracosc (solver speed, accuracy, fit time); run as `python3 -m bench.fracosc_speed`
(from the repository root).

Prints, as Markdown tables:
  1. speed: the fast solver at N = 4,000 against numpy.linalg.solve on the dense system
     of the same N (assembled literally from eq. 16-18, assembly not timed), and the
     fast solver at N = 1e5 and 1e6 with its peak memory (tracemalloc);
  2. accuracy: alpha = 1 against h_end sinh(sqrt(beta) t)/sinh(sqrt(beta) T), and
     manufactured solutions (fracosc.exact) at alpha in {0.3, 0.6, 0.9}, with the
     observed order (least-squares slope of log error against log N);
  3. the speed-accuracy trade from N = 10 to 1e6;
  4. the time to fit a 200-point record;
  5. the speed table of the faster solver: N = 1e3..1e6, CPU time (time.process_time), FFT work in
     full-size FFTs (machine independent), CG iterations, error against the exact solution,
     beside the numbers of the solver before its rework (measured, printed as constants);
  6. the CPU time of fit(..., profile=False) on DEM-like records (bulk analysis);
  7. before / round 1 / now: the default fit (complete and partial records) and the N = 1e6 solve
     (CPU s and in full-size FFT pairs), the test-suite wall times (measured by hand);
  7b. where the default fit's CPU goes: per phase (multi-start, local fits, grid refinement,
     profile intervals, refit) its CPU, its model solves and their mean cost;
  7p. (--only ratios --baseline COMMIT) table 7's fits paired with a commit's fracosc, as ratios;
  7c. the N = 1e6 solve's full-size FFTs by part, and the CG iterations a looser residual target
     or a warm start from a coarse solve would save (with the accuracy lost);
  8. the same answers: the coverage log's cases refitted, every identified alpha / beta interval
     endpoint against the logged one and against the round-1 commit's fit (--only answers; exit 1
     when a case moved by more than 1 % of the width against the reference);
  8b. the resolution of 8: the same fits with every model solution x (1 + 1e-12).
Timings 1-4 are wall-clock best-of-k on a shared machine; the load average is printed.
Options: --max-N (default 1e6), --repeat (default 3), --only, --replicates, --per-row, --jobs.
"""
import argparse
import math
import os
import platform
import time
import tracemalloc

import numpy as np
import scipy
import scipy.fft

from fracosc import fitting, model, multistart, profile, scheme
from fracosc.exact import Manufactured, sinh_solution
from fracosc.fitting import fit
from fracosc.scheme import dense_system, solve, solve_info

from bench.fracosc_coverage import H_END, LOG as COVERAGE_LOG, N_POINTS, T_TRUE, truth_curve


def best_time(fn, repeat):
    """(best wall time in s, last result) of `repeat` calls of fn()."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def peak_memory_mb(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2 ** 20
    finally:
        tracemalloc.stop()


def slope(Ns, errs):
    return -np.polyfit(np.log(Ns), np.log(errs), 1)[0]


def table(header, rows):
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()


def bench_speed(max_N, repeat, alpha=0.6, beta=2.0):
    print(f"## 1. Speed (alpha={alpha}, beta={beta}, T=1, h_end=1)\n")
    N = 4000
    t_fast, (_, h_fast, info) = best_time(lambda: solve_info(alpha, beta, N=N, method="fast"), repeat)
    t0 = time.perf_counter()
    A, b = dense_system(alpha, beta, N)
    t_assemble = time.perf_counter() - t0
    t_dense, x = best_time(lambda: np.linalg.solve(A, b), max(1, repeat - 1))
    diff = float(np.max(np.abs(x - h_fast[1:-1])))
    del A
    rows = [[f"{N:,}", f"{t_fast * 1e3:.1f} ms", f"{t_dense * 1e3:.0f} ms", f"{t_dense / t_fast:.0f}x",
             f"{diff:.1e}", str(info.cg_iterations[0])]]
    table(["N", "fast solve", "numpy.linalg.solve (dense)", "ratio", "max |fast - dense|", "CG its"], rows)
    print(f"(dense assembly of eq. 16-18, not timed above: {t_assemble:.1f} s)\n")
    rows = []
    for N in (10 ** 5, 10 ** 6):
        if N > max_N:
            continue
        t_fast, (_, h, info) = best_time(lambda: solve_info(alpha, beta, N=N, method="fast"),
                                         repeat if N <= 10 ** 5 else 1)
        mem = peak_memory_mb(lambda: solve(alpha, beta, N=N, method="fast"))
        rows.append([f"{N:,}", f"{t_fast:.2f} s", f"{mem:.0f} MB", f"{mem * 2 ** 20 / N:.0f}",
                     str(info.cg_iterations[0]), str(info.n_fft), f"{info.residual:.1e}"])
    table(["N", "fast solve", "peak memory", "bytes / N", "CG its", "FFT calls", "rel. residual"], rows)
    print("FFT calls: all sizes (the series inversion's are short); 4 full-size FFTs per CG iteration.\n")


def bench_accuracy():
    print("## 2. Accuracy against exact solutions (max error over the grid nodes)\n")
    Ns = np.array([32, 64, 128, 256, 512, 1024, 2048, 4096])
    cases = [("alpha=1, beta=10: sinh", 1.0, 10.0, None, 2.0)]
    for a in (0.3, 0.6, 0.9):
        cases.append((f"alpha={a}: smooth h* ~ t^(2+a), g=t^2-t^3", a, 2.0, (0.0, 0.0, 1.0, -1.0), 2 - a))
    for a in (0.3, 0.6, 0.9):
        cases.append((f"alpha={a}: natural h* ~ t^a, g=1+t", a, 2.0, (1.0, 1.0), a))
    rows = []
    for name, a, beta, c, expected in cases:
        if c is None:
            exact, h_end, f = (lambda t: sinh_solution(beta, t)), 1.0, None
        else:
            m = Manufactured(a, beta, c)
            exact, h_end, f = m.h, m.h_end, m.f
        errs = np.array([np.max(np.abs(solve(a, beta, N=N, h_end=h_end, f=f)[1]
                                      - exact(np.linspace(0, 1, N + 1)))) for N in Ns])
        rows.append([name] + [f"{e:.2e}" for e in errs[::2]] + [f"{slope(Ns, errs):.2f}", f"{expected:.2f}"])
    table(["case"] + [f"N={N}" for N in Ns[::2]] + ["observed order", "expected"], rows)
    print("observed order: least-squares slope over N = 32..4096 (all 8 grids).\n")


def bench_tradeoff(max_N, alpha=0.6, beta=2.0):
    print(f"## 3. Speed-accuracy trade (alpha={alpha}, beta={beta}; error = max over nodes)\n")
    smooth = Manufactured(alpha, beta)
    natural = Manufactured(alpha, beta, c=(1.0, 1.0))
    rows = []
    for N in (10, 100, 1000, 10 ** 4, 10 ** 5, 10 ** 6):
        if N > max_N:
            continue
        t_plain, _ = best_time(lambda: solve(alpha, beta, N=N), 1 if N >= 10 ** 5 else 3)
        errs = []
        for m in (natural, smooth):
            t, h = solve(alpha, beta, N=N, h_end=m.h_end, f=m.f)
            e = h - m.h(t)
            errs += [np.max(np.abs(e)), np.sqrt(np.mean(e ** 2))]
        rows.append([f"{N:,}", f"{t_plain:.3g} s"] + [f"{e:.2e}" for e in errs])
        print(f"  ... N={N:,} done", flush=True)
    print()
    table(["N", "time (unforced solve)", "natural: max err", "natural: rms err",
           "smooth: max err", "smooth: rms err"], rows)
    print("natural: h* ~ t^alpha near 0 like the solutions of eq. (8) (order alpha in max norm);\n"
          "smooth: h* ~ t^(2+alpha) (order 2-alpha). Relative to h_end ~ 1.\n")


def bench_fit(repeat):
    print("## 4. Fit time, 200-point record (alpha=0.8, beta*=3, T=25 s, h_end=0.2 m, noise 2 mm)\n")
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 25.0, 200)
    ts, hs = solve(0.8, 3.0, N=4000, T=1.0, h_end=0.2)
    y = np.interp(t / 25.0, ts, hs) + rng.normal(0.0, 0.002, t.size)
    part = t <= 15.0
    rows = []
    for label, call in [("T, h_end fixed", lambda: fit(t, y, T=25.0, h_end=0.2)),
                        ("complete, T and h_end fitted", lambda: fit(t, y)),
                        ("partial (first 60 %), T and h_end fitted", lambda: fit(t[part], y[part], partial=True))]:
        dt, r = best_time(call, repeat + 2)
        rows.append([label, str(r.n_points), f"{dt * 1e3:.0f} ms", f"{r.alpha:.4f} +- {r.alpha_se:.4f}",
                     f"{r.beta:.3f} +- {r.beta_se:.3f}", f"{r.T:.2f}", str(r.nfev), str(r.success)])
    table(["fit", "points", "time (best)", "alpha", "beta*", "T (s)", "nfev", "success"], rows)


#: the solver before its rework (commit d60637d, CG preconditioned with B = L + sqrt(c) I,
#: a CG-internal true residual plus a separate final one, Newton series inverse from length 1),
#: measured with the same procedure on the same machine, old and new solver interleaved in one
#: process (2 cores shared with 3-4 DEM runs at nice -5, load 5: CPU times are inflated and
#: noisy; the FFT work is exact; "pair" = CPU of one rfft+irfft pair of full size, 89 ms at
#: N = 1e6 under that load)
BEFORE_REWORK = {  # (N, alpha, beta): (CPU s, CPU in rfft+irfft pairs, FFT work, CG its, max error)
    (10 ** 3, 1.0, 10.0): (0.001, 48.7, 41.7, 5, 1.448e-07), (10 ** 3, 0.6, 2.0): (0.002, 66.2, 73.7, 13, 7.900e-06),
    (10 ** 3, 0.2, 0.5): (0.002, 61.9, 69.7, 12, 1.141e-06), (10 ** 4, 1.0, 10.0): (0.008, 40.1, 40.7, 4, 1.448e-09),
    (10 ** 4, 0.6, 2.0): (0.015, 72.4, 76.7, 13, 3.199e-07), (10 ** 4, 0.2, 0.5): (0.015, 74.4, 76.7, 13, 2.038e-08),
    (10 ** 5, 1.0, 10.0): (0.114, 21.5, 35.1, 3, 1.445e-11), (10 ** 5, 0.6, 2.0): (0.235, 44.1, 71.1, 12, 1.279e-08),
    (10 ** 5, 0.2, 0.5): (0.247, 46.4, 75.1, 13, 3.464e-10), (10 ** 6, 1.0, 10.0): (2.062, 23.1, 33.8, 3, 7.753e-13),
    (10 ** 6, 0.6, 2.0): (4.392, 49.2, 69.8, 12, 5.095e-10), (10 ** 6, 0.2, 0.5): (3.860, 43.2, 73.8, 13, 5.730e-12),
}


def fft_pair_time(N, repeat=3, through_scheme=False):
    """CPU s of one rfft + irfft of full size (next_fast_len(2(N-1))) on one thread (best of k):
    scipy's pocketfft, or (through_scheme) the transforms the solver uses (FFTW when installed)."""
    n = scipy.fft.next_fast_len(2 * (N - 1), real=True)
    x = np.random.default_rng(0).random(N - 1)
    rfft, irfft = ((scheme._rfft, scheme._irfft) if through_scheme else
                   (lambda v, m: scipy.fft.rfft(v, m, workers=1), lambda v, m: scipy.fft.irfft(v, m, workers=1)))
    best = float("inf")
    for _ in range(repeat):
        c0 = time.process_time()
        irfft(rfft(x, n), n)
        best = min(best, time.process_time() - c0)
    return best


def bench_solver_rework(max_N):
    """The speed table of fracosc.fit: CPU s, FFT work, iterations and error, before and after."""
    print("## 5. Speed of solve, before and after the solver rework (CPU s of one unforced solve, one thread)\n")
    full = [1]
    work = [0.0]
    r0, i0 = scheme._rfft, scheme._irfft

    def rf(x, n):
        work[0] += n / full[0]
        return r0(x, n)

    def irf(X, n):
        work[0] += n / full[0]
        return i0(X, n)
    rows = []
    scheme._rfft, scheme._irfft = rf, irf
    try:
        for N in (10 ** 3, 10 ** 4, 10 ** 5, 10 ** 6):
            if N > max_N:
                continue
            full[0] = scipy.fft.next_fast_len(2 * (N - 1), real=True)
            pair = fft_pair_time(N)
            for alpha, beta in ((1.0, 10.0), (0.6, 2.0), (0.2, 0.5)):
                work[0] = 0.0
                c0 = time.process_time()
                r = solve(alpha, beta, N=N, method="fast")
                cpu = time.process_time() - c0
                w = work[0]
                if alpha == 1.0:      # error against the exact solution (sinh; manufactured below 1)
                    err = float(np.max(np.abs(r.h - sinh_solution(beta, r.t))))
                else:
                    m = Manufactured(alpha, beta)
                    rf_ = solve(alpha, beta, N=N, h_end=m.h_end, f=m.f, method="fast")
                    err = float(np.max(np.abs(rf_.h - m.h(rf_.t))))
                b = BEFORE_REWORK.get((N, alpha, beta))
                rows.append([f"{N:,}", f"{alpha}, {beta}",
                             f"{b[0]:.3g}" if b else "-", f"{cpu:.3g}",
                             f"{b[1]:.1f}" if b else "-", f"{cpu / pair:.1f}",
                             f"{b[2]:.1f}" if b else "-", f"{w:.1f}",
                             f"{b[3]}" if b else "-", "+".join(map(str, r.nit)),
                             f"{b[4]:.3e}" if b else "-", f"{err:.3e}", f"{r.residual:.1e}"])
                print(f"  ... N={N:,} alpha={alpha} done", flush=True)
    finally:
        scheme._rfft, scheme._irfft = r0, i0
    print()
    table(["N", "alpha, beta", "CPU s before", "CPU s now", "before / pair", "now / pair",
           "FFT work before", "FFT work now", "CG its before", "CG its now", "error before", "error now",
           "rel. residual now"], rows)
    print("FFT work: the solve's FFTs in units of one full-size FFT (length next_fast_len(2(N-1))).\n"
          "error: max over the nodes against h_end sinh(sqrt(beta) t)/sinh(sqrt(beta)) (alpha = 1) or the\n"
          "manufactured solution g = t^2 - t^3 (fracosc.exact): the discretisation error, equal before and\n"
          "after. '/ pair': the solve's CPU time in units of one rfft+irfft pair of full size measured\n"
          "in the same run, which a loaded machine inflates about as much as the solve.\n")


def dem_like_records(seed=0):
    """Synthetic records like the DEM ones: t in [0, 1] s every 0.01 s, h* = h_bed - h from 0 to
    h_bed = 0.2 m, emptying at T = 0.9-0.95 s, noise 1 mm; from the solver (N = 8192)."""
    rng = np.random.default_rng(seed)
    out = []
    for alpha, beta, T in ((0.99, 3.6, 0.95), (0.95, 2.0, 0.95), (0.8, 3.0, 0.9), (0.5, 1.0, 0.95),
                           (0.3, 0.5, 0.9)):
        tg, u = solve(alpha, beta, N=8192)
        t = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 10)
        y = 0.2 * np.interp(np.clip(t / T, 0.0, 1.0), tg, u) + rng.normal(0.0, 0.001, t.size)
        out.append((alpha, beta, T, t, y))
    return out


def bench_bulk_fits():
    """CPU time of fit(..., profile=False) as the analysis calls it on ~130 DEM records."""
    print("## 6. Bulk fits: CPU s per fit(..., profile=False) on DEM-like records\n")
    print("Records: t in [0, 1] s every 0.01 s, h* from 0 to 0.2 m, T = 0.9-0.95 s, noise 1 mm; "
          "(alpha, beta*) = (0.99, 3.6), (0.95, 2), (0.8, 3), (0.5, 1), (0.3, 0.5).\n")
    kinds = {"whole, T = 1 and h_end fixed (t / T)": [], "whole, T and h_end fitted": [],
             "first 50 %, partial": [], "first 25 %, partial": [], "first 10 %, partial": []}
    for alpha, beta, T, t, y in dem_like_records():
        calls = [("whole, T = 1 and h_end fixed (t / T)", t[t <= T] / T, y[t <= T], dict(T=1.0, h_end=0.2)),
                 ("whole, T and h_end fitted", t, y, {})]
        for frac in (0.5, 0.25, 0.1):
            m = t <= frac * T + 1e-9
            calls.append((f"first {100 * frac:.0f} %, partial", t[m], y[m], dict(partial=True)))
        for label, tt, yy, kw in calls:
            c0 = time.process_time()
            r = fit(tt, yy, profile=False, **kw)
            kinds[label].append((time.process_time() - c0, r.success))
    rows = []
    for label, vals in kinds.items():
        cpu = np.array([v[0] for v in vals])
        rows.append([label, str(cpu.size), f"{np.mean(cpu):.2f}", f"{np.median(cpu):.2f}", f"{np.max(cpu):.2f}",
                     str(sum(v[1] for v in vals))])
    table(["fit", "records", "mean CPU s", "median", "max", "success"], rows)


#: the code before the speed work (commit of the "before" columns) and after its first round
#: (shared operator, warm-started CG: the "round 1" columns)
BASELINE_COMMIT = "6fa2f37"
ROUND1_COMMIT = "6093fcf"
#: CPU s of one full-size rfft+irfft pair at N = 1e6 on one idle core, in pocketfft and in FFTW (the
#: solver's path with pyFFTW; measured by hand on the AMD EPYC VM, best of 7); the "idle s" column of
#: table 7 is the solve's CPU in pairs of its own transforms, timed in the same run, x the idle pair
IDLE_PAIR_S = {"pocketfft": 0.083, "FFTW": 0.047}
#: wall times of the test suite, {target: (before, after)} in s, measured by hand (not rerun by
#: `make bench`): before, make test 505 s (8 min 25 s, 434 tests), make test-fast 530 s (462 tests,
#: load 5-8), the fracosc fit test files 482 s wall under load 5-7 on 2 cores; after, make test
#: 303 s, the median of four clean clones' CI runs with nothing else running (289, 302, 304 and 309 s,
#: 576-580 tests on 2 xdist workers, the longest files first; 604 s with two DEM processes beside it),
#: make test-fast 44 s (449 tests, one process, load 4); None: not measured. A later clean clone
#: (584 tests) took 318 s idle on a day the 1e6 solve at (0.6, 2) took 2.2 s against 2.0 s (pocketfft): this
#: VM's speed varies by about 10 % from day to day, so 300 s is not reliably met. Latest (an AMD EPYC
#: VM, solve index 2.20 s, idle): 313 s with Slurm and ParaView installed (586 passed, 13 skipped),
#: 270 s as CI runs it, before `make slurm-test` installs them (577 passed, 19 skipped; 290 s on 3
#: workers); make test-fast 24 s (465 tests, 2 workers). The next idle run there, with Slurm and ParaView:
#: 297 s (594 passed, 12 skipped; make's wall 303 s with the venv's reinstall after a pyproject change),
#: so the two idle runs with everything installed straddle 300 s (297, 313 s)
TEST_WALL_S = {"fracosc fit test files (pytest)": (482.0, None), "make test": (505.0, 297.0),
               "make test (as CI runs it: no Slurm, no ParaView)": (None, 270.0),
               "make test-fast": (530.0, 24.0)}


def _baseline_package(tmp, commit=BASELINE_COMMIT):
    """Import the fracosc of `commit` (from git) as `fracosc_<commit>`; None without git or a
    repository (optional: only --baseline / --reference use it; fracosc itself needs neither)."""
    import importlib
    import subprocess
    import sys
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    dest = os.path.join(tmp, f"fracosc_{commit}")
    os.makedirs(dest, exist_ok=True)
    try:                           # every module of the package at that commit
        r = subprocess.run(["git", "-C", repo, "ls-tree", "--name-only", f"{commit}:fracosc"], capture_output=True)
    except OSError:
        return None
    if r.returncode != 0:
        return None
    for name in [n for n in r.stdout.decode().split() if n.endswith(".py")]:
        try:
            r = subprocess.run(["git", "-C", repo, "show", f"{commit}:fracosc/{name}"], capture_output=True)
        except OSError:
            return None
        if r.returncode != 0:
            return None
        with open(os.path.join(dest, name), "wb") as fh:
            fh.write(r.stdout)
    if tmp not in sys.path:
        sys.path.insert(0, tmp)
    return importlib.import_module(f"fracosc_{commit}")


def table7_records(kind, replicates):
    """The records of tables 7, 7b and 8b: (t, y) for the truths (0.99, 3.6), (0.72, 3.1),
    (0.5, 1.0), (0.2, 0.5) of the coverage bench, complete (t to 30 s) or partial (to 15 s), 200
    points, noise 0.5 % of h_end from seeds 0..replicates-1."""
    for alpha, beta in ((0.99, 3.6), (0.72, 3.1), (0.5, 1.0), (0.2, 0.5)):
        tg, u = truth_curve(alpha, beta)
        t = np.linspace(0.0, 30.0 if kind == "complete" else 15.0, N_POINTS)
        clean = H_END * np.interp(np.clip(t / T_TRUE, 0.0, 1.0), tg, u)
        for seed in range(replicates):
            yield t, clean + np.random.default_rng(seed).normal(0.0, 0.005 * H_END, t.size)


def bench_before_after(replicates=3, commits=(BASELINE_COMMIT, ROUND1_COMMIT)):
    """Fit and 1e6-solve CPU times of `commits` (read with git: optional, only with --baseline)
    and this tree, interleaved in one process (the same machine state): median over the coverage
    bench's records; the solves also in units of one full-size rfft+irfft pair timed beside them."""
    import statistics
    import tempfile
    print(f"## 7. Commits {', '.join(commits)} and now: default fit (honest intervals) and the N = 1e6 solve\n")
    with tempfile.TemporaryDirectory() as tmp:
        versions = [(c, _baseline_package(tmp, c)) for c in commits]
        for c, mod in versions:
            if mod is None:
                print(f"(git or commit {c} not available: no column for it)\n")
        versions = [(c, mod) for c, mod in versions if mod is not None] + [("now", None)]
        rows = []
        for kind in ("complete", "partial"):
            times = {c: [] for c, _ in versions}
            dev = 0.0
            for t, y in table7_records(kind, replicates):
                results = {}
                for c, mod in versions:
                    c0 = time.process_time()
                    results[c] = (fit if mod is None else mod.fit)(t, y, partial=kind == "partial")
                    times[c].append(time.process_time() - c0)
                dev = max(dev, answer_shift(results[versions[0][0]], results["now"])[0])
            goal = "0.3" if kind == "complete" else "1"
            rows.append([f"fit, {kind} 200-point record ({len(times['now'])} fits)"]
                        + [f"{statistics.median(times[c]):.2f}" for c, _ in versions] + ["-", f"<= {goal}",
                                                                                          f"{dev:.1e}"])
        backend = "FFTW" if scheme._fftw_plan(scheme.FFTW_MIN) is not None else "pocketfft"
        for alpha, beta in ((1.0, 10.0), (0.6, 2.0), (0.2, 0.5)):
            cpu = {c: [] for c, _ in versions}
            pairs, own_pairs = [], []
            for _ in range(2):
                pairs.append(fft_pair_time(10 ** 6, 2))
                own_pairs.append(fft_pair_time(10 ** 6, 2, through_scheme=True))
                for c, mod in versions:
                    c0 = time.process_time()
                    (solve if mod is None else mod.solve)(alpha, beta, N=10 ** 6)
                    cpu[c].append(time.process_time() - c0)
            pair, own_pair = min(pairs), min(own_pairs)
            rows.append([f"solve({alpha:g}, {beta:g}, N=1e6)"]
                        + [f"{min(cpu[c]):.2f} ({min(cpu[c]) / pair:.1f} pairs)" for c, _ in versions[:-1]]
                        + [f"{min(cpu['now']):.2f} ({min(cpu['now']) / own_pair:.1f} {backend} pairs)",
                           f"{min(cpu['now']) / own_pair * IDLE_PAIR_S[backend]:.2f}", "<= 1.5", "-"])
    for name, (before, after) in TEST_WALL_S.items():
        rows.append([name + " (wall, measured by hand)", f"{before:.0f}" if before else "-"]
                    + ["-"] * (len(versions) - 2) + [f"{after:.0f}" if after else "-", "-",
                                                      "<= 300" if name.split(" (")[0] == "make test" else
                                                      ("<= 60" if name == "make test-fast" else "-"), "-"])
    table(["what"] + [f"CPU s {c}" for c, _ in versions] + ["idle s (now's pairs x idle pair)", "goal s",
                                                             "max endpoint shift / width"], rows)
    print(f"CPU: median over the fits (fits), best of 2 (solves); all columns in one process, alternating.\n"
          f"pairs: the solve's CPU over that of one rfft+irfft pair of full size timed in the same run (the\n"
          f"load inflates both alike), in pocketfft for the old code and in the solver's own transforms for now;\n"
          f"idle s: now's pairs x the idle pair ({IDLE_PAIR_S['pocketfft']} s pocketfft, {IDLE_PAIR_S['FFTW']} s FFTW), an estimate (an\n"
          f"isolated pair on warm buffers can be cheaper than the solve's own FFTs; table 7c times the solve directly,\n"
          f"and fracosc/README.md quotes it on an idle core). Fits: noise 0.5 % of h_end, seeds 0..replicates-1;\n"
          f"shift: endpoints of alpha and beta now against {BASELINE_COMMIT}.\n"
          f"Fits above their goal: the floor under the same-answers test (endpoints within 1 % of their width;\n"
          f"fracosc/README.md, 'The default fit'). Partial records' endpoints move up to 7 % of their width when\n"
          f"every model solution is scaled by 1 + 1e-12 (table 8b), so no change of the arithmetic passes there;\n"
          f"on complete records a profile tolerance of 1e-5 reaches 0.3 s (-26 % CPU) but moves one endpoint by\n"
          f"8.6 % of its width (the walk bisects another bracket), so the default tolerance stays.\n"
          f"now: transforms of >= {scheme.FFTW_MIN:,} points through "
          f"{'FFTW (pyFFTW)' if backend == 'FFTW' else 'pocketfft (pyFFTW not installed)'}.\n")


#: the same-run speed ratios before this round: CPU / (CPU of 20 rffts of 2e6 points), measured in
#: one process on the shared VM at load about 1 (median over the 4 truths of table 7, seed 0; the
#: issue's own figures, taken under load, were 5.8x partial, 0.42x complete, 1.85x solve at 0.6)
BEFORE_RATIOS = {"fit, complete 200-point record": 0.26, "fit, partial 200-point record": 2.19,
                 "solve(0.2, 0.5, N=1e6)": 1.36, "solve(0.6, 2, N=1e6)": 0.90}
#: the goals, as the same ratios
GOAL_RATIOS = {"fit, complete 200-point record": 0.24, "fit, partial 200-point record": 0.8,
               "solve(0.2, 0.5, N=1e6)": 1.2, "solve(0.6, 2, N=1e6)": 1.2}


def rfft_reference(repeat=3):
    """CPU s of 20 rffts of 2e6 random points (scipy, one worker), best of `repeat`: the unit of
    the speed ratios (a loaded machine inflates it about as much as a fit)."""
    x = np.random.default_rng(0).random(2 * 10 ** 6)
    best = float("inf")
    for _ in range(repeat):
        c0 = time.process_time()
        for _ in range(20):
            scipy.fft.rfft(x, workers=1)
        best = min(best, time.process_time() - c0)
    return best


def bench_ratios(replicates=1):
    """The speed goals as same-run ratios: the default fit (median over table 7's records) and the
    N = 1e6 solve (best of 2 after a warm-up) in units of `rfft_reference`, timed between references."""
    import statistics
    print("## 7. Speed as a ratio to 20 rffts of 2e6 points timed in the same run\n")
    refs, rows, cpu = [rfft_reference()], [], {}
    for kind in ("complete", "partial"):
        times = []
        for t, y in table7_records(kind, replicates):
            c0 = time.process_time()
            fit(t, y, partial=kind == "partial")
            times.append(time.process_time() - c0)
        cpu[f"fit, {kind} 200-point record"] = statistics.median(times)
        refs.append(rfft_reference())
    solve(0.6, 2.0, N=10 ** 6)                      # warm-up (FFTW plans)
    for alpha, beta in ((0.2, 0.5), (0.6, 2.0)):
        best = float("inf")
        for _ in range(2):
            c0 = time.process_time()
            solve(alpha, beta, N=10 ** 6)
            best = min(best, time.process_time() - c0)
        cpu[f"solve({alpha:g}, {beta:g}, N=1e6)"] = best
        refs.append(rfft_reference())
    ref = statistics.median(refs)
    for what, c in cpu.items():
        rows.append([what, f"{c:.2f}", f"{c / ref:.2f}x", f"{BEFORE_RATIOS[what]:.2f}x", f"<= {GOAL_RATIOS[what]:.2f}x",
                     "met" if c / ref <= GOAL_RATIOS[what] else "not met"])
    table(["what", "CPU s now", "ratio now", "ratio before", "goal", ""], rows)
    print(f"reference: 20 rffts of 2e6 points, median of {len(refs)} timings in this run: {ref:.3f} CPU s "
          f"(range {min(refs):.3f}-{max(refs):.3f}); fits: median over {replicates} seed(s) of the 4 truths of table 7.\n")


def bench_ratios_paired(commit, replicates=1, repeat=2):
    """Table 7 paired with a commit's fracosc (read with git): every record fitted by both, alternating,
    best of `repeat` each, and 20 rffts of 2e6 points timed between; the ratios' medians over the
    records, before (the commit) and now, and the largest endpoint shift now against it."""
    import statistics
    import tempfile
    print(f"## 7p. Speed ratios to 20 rffts of 2e6 points: {commit} and now, paired in one process\n")
    with tempfile.TemporaryDirectory() as tmp:
        old = _baseline_package(tmp, commit)
        if old is None:
            print(f"(git or commit {commit} not available)\n")
            return
        rows = []
        for kind in ("complete", "partial"):
            ratios, shift = {"before": [], "now": []}, 0.0
            for t, y in table7_records(kind, replicates):
                best, res = {"before": math.inf, "now": math.inf}, {}
                for _ in range(repeat):
                    for label, f in (("before", old.fit), ("now", fit)):
                        c0 = time.process_time()
                        res[label] = f(t, y, partial=kind == "partial")
                        best[label] = min(best[label], time.process_time() - c0)
                ref = rfft_reference()
                for label in best:
                    ratios[label].append(best[label] / ref)
                shift = max(shift, answer_shift(res["before"], res["now"])[0])
            what = f"fit, {kind} 200-point record"
            rows.append([what, f"{statistics.median(ratios['before']):.2f}x", f"{statistics.median(ratios['now']):.2f}x",
                         " ".join(f"{r:.2f}" for r in ratios["now"]), f"<= {GOAL_RATIOS[what]:.2f}x", f"{shift:.1e}"])
    table(["what", f"ratio {commit}", "ratio now", "now per record", "goal", "max endpoint shift / width"], rows)
    print(f"ratio: CPU of the fit (best of {repeat}) over 20 rffts of 2e6 points timed right after it; median over "
          f"the {len(ratios['now'])} records of table 7 ({replicates} seed(s)).\n")


def bench_solve_floor(N=10 ** 6, looser=100.0):
    """Where the N = 1e6 solve's work goes and what the two ways to fewer CG iterations buy: its
    full-size FFTs by part (series inverse of the preconditioner, CG, the rest: symbols, the last
    B^-1 product and the true-residual check of eq. 16), and the CG iterations with a residual target
    `looser` times wider (with the error against the exact solution) or warm-started from the
    N/8 solution (interpolated, scaled by its best factor: a bound for any such start)."""
    from unittest import mock
    print(f"## 7c. The N = {N:.0e} solve: where its FFTs go, and what fewer CG iterations would cost\n")
    full = scipy.fft.next_fast_len(2 * (N - 1), real=True)
    work, part = {}, ["rest"]
    r0, i0, cg0, si0, target0 = scheme._rfft, scheme._irfft, scheme._cg, scheme._series_inverse, scheme.residual_target

    def counted(fn):
        def run(x, n):
            work[part[0]] = work.get(part[0], 0.0) + n / full
            return fn(x, n)
        return run

    def in_part(name, fn):
        def run(*a, **k):
            outer, part[0] = part[0], name
            try:
                return fn(*a, **k)
            finally:
                part[0] = outer
        return run

    def exact_error(alpha, beta):
        if alpha == 1.0:
            r = solve(alpha, beta, N=N)
            return float(np.max(np.abs(r.h - sinh_solution(beta, r.t))))
        m = Manufactured(alpha, beta)
        r = solve(alpha, beta, N=N, h_end=m.h_end, f=m.f)
        return float(np.max(np.abs(r.h - m.h(r.t))))
    rows, saved = [], []
    for alpha, beta in ((1.0, 10.0), (0.6, 2.0), (0.2, 0.5)):
        cpu = []
        for _ in range(2):
            c0 = time.process_time()
            solve(alpha, beta, N=N)
            cpu.append(time.process_time() - c0)
        work.clear()
        with mock.patch.object(scheme, "_rfft", counted(r0)), mock.patch.object(scheme, "_irfft", counted(i0)), \
                mock.patch.object(scheme, "_cg", in_part("cg", cg0)), \
                mock.patch.object(scheme, "_series_inverse", in_part("series", si0)):
            x, info, x_w = scheme._solve_fast(alpha, beta, N, 1.0 / N, 1.0, np.zeros(N - 1))
        err = exact_error(alpha, beta)
        with mock.patch.object(scheme, "residual_target", lambda n: looser * target0(n)):
            its_loose = scheme._solve_fast(alpha, beta, N, 1.0 / N, 1.0, np.zeros(N - 1))[1].cg_iterations[0]
            err_loose = exact_error(alpha, beta)
        coarse = solve(alpha, beta, N=N // 8)
        start = np.interp(np.linspace(0.0, 1.0, N + 1)[1:N], coarse.t, coarse.h)
        start *= _dot_ratio(start, x_w)
        its_warm = scheme._solve_fast(alpha, beta, N, 1.0 / N, 1.0, np.zeros(N - 1), x_w0=start)[1].cg_iterations[0]
        its = info.cg_iterations[0]
        saved.append((work.get("cg", 0.0), sum(work.values()), its - its_loose, its - its_warm, err_loose / err))
        rows.append([f"{alpha:g}, {beta:g}", f"{min(cpu):.2f}", f"{work.get('series', 0):.1f}",
                     f"{work.get('cg', 0):.1f}", f"{work.get('rest', 0):.1f}", str(info.cg_iterations[0]),
                     f"{err:.1e}", f"{its_loose} ({err_loose:.1e})", str(its_warm)])
    table(["alpha, beta", "CPU s (best of 2)", "FFTs: series inverse", "FFTs: CG", "FFTs: rest", "CG its",
           "error vs exact", f"CG its at {looser:g} x the residual target (error)", "CG its from N/8, best scale"],
          rows)
    share = sum(r[0] for r in saved) / sum(r[1] for r in saved)
    print(f"FFTs in units of one of full size ({full:,}); CG: 4 per iteration, {share:.0%} of all FFTs here.\n"
          f"A {looser:g} x looser target saves {min(r[2] for r in saved)}-{max(r[2] for r in saved)} CG iterations "
          f"and multiplies the error against the exact\nsolution by {min(r[4] for r in saved):.2g}-"
          f"{max(r[4] for r in saved):.2g}; the best-scaled start from the N/8 solution saves "
          f"{min(r[3] for r in saved)}-{max(r[3] for r in saved)}\n(and costs that solve). The error is that of the "
          f"forced manufactured solution at alpha < 1.\n")


def _dot_ratio(a, b):
    """The factor s minimising |s a - b| (least squares)."""
    return float(a @ b) / float(a @ a)


#: the phases of `fit`, in call order: the function (of fracosc.fitting and fracosc.multistart) that each one is
FIT_PHASES = (("multi-start grid", "_starts"), ("local fits from the starts", "_best_local_fit"),
              ("Richardson grid refinement", "_refine_grid"), ("profile intervals", "_profile_intervals"))


def bench_fit_phases(replicates=2):
    """Where the default fit's CPU goes: per phase (FIT_PHASES; "refit" = the restart from a
    lower minimum a profile found) its share of the CPU, the number of model solves (new
    (alpha, beta, N), i.e. not cached) and their mean CPU; on the records of table 7."""
    import collections
    from contextlib import ExitStack
    from unittest import mock
    print("## 7b. Where the default fit's time goes (CPU per phase; solves: new (alpha, beta, N) of the model)\n")
    cpu, solves, solve_cpu, phase = collections.Counter(), collections.Counter(), collections.Counter(), ["refit"]
    unit_solution = model._unit_solution

    def counted_solution(alpha, beta, N, cache):
        if (alpha, beta, N) in cache:
            return cache[(alpha, beta, N)]
        c0 = time.process_time()
        try:
            return unit_solution(alpha, beta, N, cache)
        finally:
            solve_cpu[phase[0]] += time.process_time() - c0
            solves[phase[0]] += 1

    def timed(name, fn):
        def run(*a, **k):
            outer, phase[0], c0 = phase[0], name, time.process_time()
            try:
                return fn(*a, **k)
            finally:
                cpu[name] += time.process_time() - c0
                phase[0] = outer
        return run
    rows = []
    for kind in ("complete", "partial"):
        cpu.clear(), solves.clear(), solve_cpu.clear()
        total, n = 0.0, 0
        with ExitStack() as stack:
            stack.enter_context(mock.patch.object(model, "_unit_solution", counted_solution))
            for label, fn in FIT_PHASES:           # in fitting and in multistart (_other_modes refines too)
                wrapped = timed(label, getattr(fitting, fn))
                for module in (fitting, multistart):
                    if hasattr(module, fn):
                        stack.enter_context(mock.patch.object(module, fn, wrapped))
            for t, y in table7_records(kind, replicates):
                c0 = time.process_time()
                fitting.fit(t, y, partial=kind == "partial")
                total, n = total + time.process_time() - c0, n + 1
        cpu["refit"] = total - sum(cpu[label] for label, _ in FIT_PHASES)
        for label in [lb for lb, _ in FIT_PHASES] + ["refit"]:
            k = solves[label]
            rows.append([f"{kind} ({n} fits)", label, f"{cpu[label] / n:.3f}", f"{100 * cpu[label] / total:.0f} %",
                         f"{k / n:.0f}", f"{1e3 * solve_cpu[label] / k:.2f}" if k else "-"])
    table(["record", "phase", "CPU s per fit", "share", "solves per fit", "ms per solve"], rows)
    print("refit: the rest of the fit, mostly the local refit from a lower minimum a profile found and the\n"
          "identification; a Richardson model evaluation is three solves (N, 2N, 4N).\n")


def bench_answer_sensitivity(replicates=2, eps=1e-12):
    """How far the fit's intervals move (a) when every model solution is multiplied by (1 + eps),
    (b) when the data are multiplied by (1 + eps (-1)**k) and (c) when the fit's tolerances
    (PROFILE_TOL, START_TOL, Z_TOL) are 10x looser: the "same answers" resolution. An end that the
    fit's own conditioning check finds ill-conditioned is not reported (one-sided), so it does not
    count here; a change of identification or success is listed."""
    from contextlib import ExitStack
    from unittest import mock
    print(f"## 8b. The answers under rounding-size changes (model or data x (1 + {eps:g})) and 10x looser tolerances\n")
    unit_solution = model._unit_solution

    def perturbed(alpha, beta, N, cache):
        if (alpha, beta, N) not in cache:
            cache[(alpha, beta, N)] = unit_solution(alpha, beta, N, cache) * (1.0 + eps)
        return cache[(alpha, beta, N)]
    rows = []
    for kind in ("complete", "partial"):
        shifts = {"model": [], "data": [], "tol": []}
        changed = []
        for t, y in table7_records(kind, replicates):
            partial = kind == "partial"
            r0 = fit(t, y, partial=partial)
            with mock.patch.object(model, "_unit_solution", perturbed):
                sh, ch = answer_shift(r0, fit(t, y, partial=partial))
            shifts["model"].append(sh)
            changed += ch
            sh, ch = answer_shift(r0, fit(t, y * (1.0 + eps * (1.0 - 2.0 * (np.arange(t.size) % 2))), partial=partial))
            shifts["data"].append(sh)
            changed += ch
            with ExitStack() as st:
                for module, name in ((profile, "PROFILE_TOL"), (multistart, "START_TOL"), (profile, "Z_TOL")):
                    st.enter_context(mock.patch.object(module, name, 10.0 * getattr(module, name)))
                sh, ch = answer_shift(r0, fit(t, y, partial=partial))
            shifts["tol"].append(sh)
            changed += ch
        rows.append([f"{kind} ({len(shifts['model'])} fits)"]
                    + [f"{np.median(v):.1e} / {max(v):.1e} ({sum(x > ANSWER_TOL for x in v)})" for v in shifts.values()]
                    + [", ".join(changed) or "none"])
    table(["record", "model x (1 + eps): median / max shift (> 1 %)", "data x (1 +- eps)", "tolerances x 10",
           "changed identification / success"], rows)
    print("shift: the largest move of an alpha / beta* interval end, in widths of the 68 % interval, over the\n"
          "ends identified in both fits.\n")


def log_cases(log_path, per_row, kinds=("complete", "partial")):
    """The first `per_row` fits (by seed) of every row of the coverage log (JSON lines)."""
    import json
    rows = {}
    with open(log_path) as fh:
        for line in fh:
            e = json.loads(line)
            if e.get("profile", True) and e["row"][2] in kinds:
                rows.setdefault(tuple(e["row"]), []).append(e)
    return [e for key in rows for e in sorted(rows[key], key=lambda e: e["seed"])[:per_row]]


def _iv(name, r):
    """(lo, hi, lo2, hi2) of a FitResult's or a log entry's interval of `name`, or None when the
    fit failed or the parameter is not identified (its interval is then not an answer)."""
    if isinstance(r, dict):
        e = r.get(name)
        ok = r["success"] and e and e.get("iv") is not None and name not in r["not_identified"]
        return tuple(e["iv"]) if ok else None
    iv = r.intervals.get(name, {})
    if not r.success or name in r.not_identified or iv.get("lo") is None:
        return None
    return iv["lo"], iv["hi"], iv["lo2"], iv["hi2"]


def answer_shift(ref, r):
    """(largest |endpoint of r - endpoint of ref| / ref's 68 % width over the four endpoints of
    alpha and beta identified in both, what changed: "success" or a parameter identified in one
    and not in the other). ref: a coverage-log entry or a FitResult."""
    worst, changed = 0.0, []
    ok = (lambda x: x["success"]) if isinstance(ref, dict) else (lambda x: x.success)
    if ok(ref) != r.success:
        changed.append("success")
    for name in ("alpha", "beta"):
        a, b = _iv(name, ref), _iv(name, r)
        if (a is None) != (b is None) and ok(ref) and r.success:
            changed.append(name)
        if a is None or b is None or not a[1] > a[0]:
            continue
        worst = max(worst, max(abs(x - y) for x, y in zip(a, b)) / (a[1] - a[0]))
    return worst, changed


_CURVES = {}
#: an interval endpoint counts as the same answer within this fraction of the logged width
ANSWER_TOL = 0.01
_REF = {}


def _refit_log_entry(entry, reference=None):
    """(entry, CPU s now, (shift, changed) against the log[, the same for `reference`, a
    fracosc package of another commit, and now against it])."""
    alpha, beta, kind, noise = entry["row"]
    key = (alpha, beta)
    if key not in _CURVES:
        _CURVES[key] = truth_curve(alpha, beta)
    tg, u = _CURVES[key]
    t = np.linspace(0.0, 30.0 if kind == "complete" else 15.0, N_POINTS)
    y = H_END * np.interp(np.clip(t / T_TRUE, 0.0, 1.0), tg, u) \
        + np.random.default_rng(entry["seed"]).normal(0.0, noise * H_END, t.size)
    c0 = time.process_time()
    r = fit(t, y, partial=kind == "partial")
    cpu = time.process_time() - c0
    if reference is None:
        return entry, cpu, answer_shift(entry, r)
    r0 = reference.fit(t, y, partial=kind == "partial")
    return entry, cpu, answer_shift(entry, r), answer_shift(entry, r0), answer_shift(r0, r)


def _refit_with_reference(entry):
    return _refit_log_entry(entry, _REF.get("mod"))


def bench_answers(log_path, per_row, jobs=1, kinds=("complete", "partial"), reference=None):
    """Refit the coverage log's cases (the first per_row seeds of each row) and compare every
    identified alpha / beta interval endpoint with the logged one (and, with reference = a commit,
    also that commit's fit against the log and now against it); prints a table and returns the
    number of cases now beyond ANSWER_TOL of the width (or with a changed verdict) against the
    reference's fit, or against the log without one."""
    import tempfile
    cases = log_cases(log_path, per_row, kinds)
    print(f"## 8. The same answers: {len(cases)} cases of {os.path.basename(log_path)} refitted "
          f"(endpoint shift / 68 % width)\n")
    with tempfile.TemporaryDirectory() as tmp:
        _REF["mod"] = _baseline_package(tmp, reference) if reference else None
        if reference and _REF["mod"] is None:
            print(f"(commit {reference} not available: no reference column)\n")
        if jobs > 1:
            import multiprocessing
            with multiprocessing.get_context("fork").Pool(jobs) as pool:
                out = pool.map(_refit_with_reference, cases, chunksize=1)
        else:
            out = [_refit_with_reference(e) for e in cases]
    with_ref = _REF["mod"] is not None
    rows, bad = {}, 0
    for item in out:
        entry, cpu, (shift, changed) = item[:3]
        r = rows.setdefault(tuple(entry["row"]), {"n": 0, "cpu_old": [], "cpu": [], "worst": 0.0, "bad": [],
                                                  "ref_worst": 0.0, "ref_bad": [], "vs_worst": 0.0, "vs_bad": []})
        r["n"] += 1
        r["cpu_old"].append(entry["cpu_s"])
        r["cpu"].append(cpu)
        checks = [("", shift, changed)]
        if with_ref:
            checks += [("ref_", *item[3]), ("vs_", *item[4])]
        for prefix, sh, ch in checks:
            r[prefix + "worst"] = max(r[prefix + "worst"], sh)
            if sh > ANSWER_TOL or ch:
                r[prefix + "bad"].append(f"s{entry['seed']} {sh:.1%}" + (f" ({', '.join(ch)})" if ch else ""))
        decisive = r["vs_bad" if with_ref else "bad"]
        bad += bool(decisive) and decisive[-1].startswith(f"s{entry['seed']} ")
    header = ["alpha, beta*, record, noise", "cases", "CPU s now (median)", "now vs log: largest", "beyond 1 %"]
    if with_ref:
        header += [f"{reference} vs log: largest", "beyond 1 %", f"now vs {reference}: largest", "beyond 1 %"]
    body = []
    for k, v in rows.items():
        row = [f"{k[0]}, {k[1]}, {k[2]}, {100 * k[3]:g} %", str(v["n"]), f"{np.median(v['cpu']):.2f}",
               f"{v['worst']:.2%}", "; ".join(v["bad"]) or "none"]
        if with_ref:
            row += [f"{v['ref_worst']:.2%}", "; ".join(v["ref_bad"]) or "none", f"{v['vs_worst']:.2%}",
                    "; ".join(v["vs_bad"]) or "none"]
        body.append(row)
    table(header, body)
    print(f"{bad} of {len(cases)} cases beyond {ANSWER_TOL:.0%} of the width or with a changed verdict "
          f"(against {reference if with_ref else 'the log'}). Parameters not identified (in either fit) "
          f"have no answer to compare; a change of identification is listed.\n")
    return bad


def extremes_table(max_N=10 ** 7):
    """The solve at the edges of its inputs: one row per case, a dict with case, call, finite,
    residual (relative residual of eq. 16) and its target, error (against the reference named in
    `reference`) and its bound, ok, and note. Each solve is finite with residual <= its target
    and error <= bound, or raises a one-line ValueError naming the limit (then ok when it does).
    Cases: alpha 1e-3 and 1 - 1e-9, beta 0 and 1e6, N 2 and 1e7, T 1e-3 and 1e4 s, h_end 0."""
    rows = []

    def run(case, kw, reference, ref_fn, bound):
        row = dict(case=case, call=", ".join(f"{k}={v:.10g}" for k, v in kw.items()), reference=reference, bound=bound)
        try:
            r = solve(**kw)
        except ValueError as err:
            msg = str(err)
            row.update(finite=None, residual=None, target=None, error=None, note=f"refused: {msg}",
                       ok=("\n" not in msg and f"N={kw.get('N')}" in msg and "memory" in msg))
            rows.append(row)
            return
        h = r.h
        err = float(ref_fn(r)) if ref_fn is not None else 0.0
        target = scheme.residual_target(kw.get("N", 1000))
        h_end = kw.get("h_end", 1.0)
        lo_, hi_ = min(0.0, h_end), max(0.0, h_end)
        monotone = bool(np.all(h >= lo_ - 1e-12 * max(1.0, abs(h_end))) and np.all(h <= hi_ + 1e-12 * max(1.0, abs(h_end))))
        row.update(finite=bool(np.all(np.isfinite(h))), residual=float(r.residual), target=target, error=err,
                   note="" if monotone else "outside [0, h_end]",
                   ok=bool(np.all(np.isfinite(h)) and r.residual <= target and err <= bound and monotone))
        rows.append(row)

    def vs_dense(alpha, beta, N):
        return lambda r: np.max(np.abs(r.h - solve(alpha, beta, N=N, method="dense").h))
    run("alpha = 1e-3", dict(alpha=1e-3, beta=2.0, N=200), "dense solve of eq. (16)-(18)", vs_dense(1e-3, 2.0, 200), 1e-10)
    run("alpha = 1e-3, large N", dict(alpha=1e-3, beta=2.0, N=10 ** 5), "-", None, 0.0)
    run("alpha = 1 - 1e-9", dict(alpha=1 - 1e-9, beta=10.0, N=4000), "alpha = 1 solve (limit alpha -> 1-)",
        lambda r: np.max(np.abs(r.h - solve(1.0, 10.0, N=4000).h)), 1e-6)
    run("beta = 0", dict(alpha=0.6, beta=0.0, N=200), "dense solve", vs_dense(0.6, 0.0, 200), 1e-10)
    run("beta = 1e6", dict(alpha=0.6, beta=1e6, N=200), "dense solve", vs_dense(0.6, 1e6, 200), 1e-10)
    run("beta = 1e6, alpha = 1", dict(alpha=1.0, beta=1e6, N=4000), "sinh(sqrt(beta) t)/sinh(sqrt(beta) T) (N -> inf)",
        lambda r: np.max(np.abs(r.h - np.exp(np.sqrt(1e6) * (r.t - 1.0)))), (1e3 / 4000) ** 2)   # O((sqrt(beta) dt)**2)
    run("N = 2", dict(alpha=0.6, beta=2.0, N=2), "dense solve", vs_dense(0.6, 2.0, 2), 1e-14)
    if max_N >= 10 ** 7:
        run("N = 1e7", dict(alpha=0.6, beta=2.0, N=10 ** 7), "-", None, 0.0)
    for T in (1e-3, 1e4):                       # beta on [0, T] is beta* / T**(2 alpha): the same curve on t/T
        beta_T = 2.0 / T ** 1.2
        run(f"T = {T:g} s", dict(alpha=0.6, beta=beta_T, N=1000, T=T), "T = 1 solve with beta* = beta T**(2 alpha), on t/T",
            lambda r: np.max(np.abs(r.h - solve(0.6, 2.0, N=1000).h)), 1e-10)
    run("h_end = 0", dict(alpha=0.6, beta=2.0, N=1000, h_end=0.0), "h = 0", lambda r: np.max(np.abs(r.h)), 0.0)
    return rows


def bench_extremes(max_N=10 ** 7):
    print("## 9. Extremes of solve: finite and within the stated error, or a one-line error naming the limit\n")
    rows = extremes_table(max_N)
    table(["case", "call", "finite", "residual / target", "error vs reference", "bound", "ok", "note"],
          [[r["case"], r["call"], str(r["finite"]), "-" if r["residual"] is None else f"{r['residual']:.1e} / {r['target']:.0e}",
            "-" if r["error"] is None else f"{r['error']:.1e} ({r['reference']})", f"{r['bound']:g}", str(r["ok"]),
            r["note"] or ""] for r in rows])


def main(argv=None):
    p = argparse.ArgumentParser(prog="python3 -m bench.fracosc_speed", description=__doc__.splitlines()[0])
    p.add_argument("--max-N", type=float, default=1e6, help="largest N in the tables (default 1e6)")
    p.add_argument("--repeat", type=int, default=3, help="best of this many timings (default 3)")
    p.add_argument("--only", choices=("all", "speed", "ratios", "before-after", "solve-floor", "phases", "sensitivity",
                                      "answers", "extremes"),
                   default="all",
                   help="speed: only tables 5 and 6 (speed before/after, bulk fits); "
                        "before-after: only table 7 (fit and 1e6 solve against the baseline commit); "
                        "solve-floor: only table 7c (the 1e6 solve's FFTs by part, fewer CG iterations); "
                        "phases: only table 7b (the fit's CPU per phase); sensitivity: only table 8b")
    p.add_argument("--replicates", type=int, default=3, help="records per row of table 7 (default 3)")
    p.add_argument("--per-row", type=int, default=3,
                   help="table 8 (--only answers): refit this many of each coverage-log row's cases (default 3)")
    p.add_argument("--kinds", default="complete,partial", help="table 8: record kinds (default complete,partial)")
    p.add_argument("--jobs", type=int, default=1, help="table 8: worker processes (default 1)")
    p.add_argument("--reference", default="",
                   help=f"table 8: also fit with this commit's fracosc, read with git from the repository around "
                        f"the package (e.g. {ROUND1_COMMIT}; default none: fracosc needs no repository)")
    p.add_argument("--baseline", default="",
                   help=f"table 7: also time these commits' fracosc (comma-separated, e.g. {BASELINE_COMMIT},"
                        f"{ROUND1_COMMIT}; needs git and the repository; default none)")
    args = p.parse_args(argv)
    max_N = int(args.max_N)
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("n/a",)
    print(f"# fracosc benchmark\n\npython {platform.python_version()}, numpy {np.__version__}, "
          f"scipy {scipy.__version__}, {os.cpu_count()} CPUs, load average {load[0]:.2f} at start\n")
    t0 = time.perf_counter()
    if args.only == "before-after":
        bench_before_after(args.replicates, tuple(c for c in args.baseline.split(",") if c))
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    if args.only == "ratios":
        if args.baseline:
            bench_ratios_paired(args.baseline, args.replicates)
        else:
            bench_ratios(args.replicates)
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    if args.only == "extremes":
        bench_extremes(max_N)
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    if args.only == "solve-floor":
        bench_solve_floor(max_N)
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    if args.only in ("phases", "sensitivity"):
        (bench_fit_phases if args.only == "phases" else bench_answer_sensitivity)(args.replicates)
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    if args.only == "answers":
        bad = bench_answers(COVERAGE_LOG, args.per_row, args.jobs, tuple(args.kinds.split(",")), args.reference or None)
        print(f"total {time.perf_counter() - t0:.0f} s")
        raise SystemExit(1 if bad else 0)
    if args.only == "speed":
        bench_solver_rework(max_N)
        bench_bulk_fits()
        print(f"total {time.perf_counter() - t0:.0f} s")
        return
    bench_speed(max_N, args.repeat)
    bench_accuracy()
    bench_tradeoff(max_N)
    bench_fit(args.repeat)
    bench_solver_rework(max_N)
    bench_bulk_fits()
    bench_ratios(args.replicates)
    if args.baseline:
        bench_before_after(args.replicates, tuple(c for c in args.baseline.split(",") if c))
    bench_fit_phases(args.replicates)
    bench_solve_floor(max_N)
    bench_answers(COVERAGE_LOG, 1, args.jobs,
                  tuple(args.kinds.split(",")), args.reference or None)
    bench_answer_sensitivity(args.replicates)
    bench_extremes(max_N)
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("n/a",)
    print(f"total {time.perf_counter() - t0:.0f} s; load average {load[0]:.2f} at end")


if __name__ == "__main__":
    main()
