"""Speed and accuracy tables of fracosc (issue 3); run as `python3 -m fracosc.bench`.

Prints, as Markdown tables:
  1. speed: the fast solver at N = 4,000 against numpy.linalg.solve on the dense system
     of the same N (assembled literally from eq. 16-18, assembly not timed), and the
     fast solver at N = 1e5 and 1e6 with its peak memory (tracemalloc);
  2. accuracy: alpha = 1 against h_end sinh(sqrt(beta) t)/sinh(sqrt(beta) T), and
     manufactured solutions (fracosc.exact) at alpha in {0.3, 0.6, 0.9}, with the
     observed order (least-squares slope of log error against log N);
  3. the speed-accuracy trade from N = 10 to 1e6;
  4. the time to fit a 200-point record.
Timings are wall-clock best-of-k on a shared machine; the load average is printed.
Options: --max-N (default 1e6), --repeat (default 3).
"""
import argparse
import os
import platform
import time
import tracemalloc

import numpy as np
import scipy

from .exact import Manufactured, sinh_solution
from .fitting import fit
from .scheme import dense_system, solve, solve_info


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


def main(argv=None):
    p = argparse.ArgumentParser(prog="python3 -m fracosc.bench", description=__doc__.splitlines()[0])
    p.add_argument("--max-N", type=float, default=1e6, help="largest N in the tables (default 1e6)")
    p.add_argument("--repeat", type=int, default=3, help="best of this many timings (default 3)")
    args = p.parse_args(argv)
    max_N = int(args.max_N)
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("n/a",)
    print(f"# fracosc benchmark\n\npython {platform.python_version()}, numpy {np.__version__}, "
          f"scipy {scipy.__version__}, {os.cpu_count()} CPUs, load average {load[0]:.2f} at start\n")
    t0 = time.perf_counter()
    bench_speed(max_N, args.repeat)
    bench_accuracy()
    bench_tradeoff(max_N)
    bench_fit(args.repeat)
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("n/a",)
    print(f"total {time.perf_counter() - t0:.0f} s; load average {load[0]:.2f} at end")


if __name__ == "__main__":
    main()
