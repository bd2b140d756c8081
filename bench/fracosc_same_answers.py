"""Bit-for-bit check of a refactor of fracosc: every answer of fit, solve and the CLI, saved and compared.

    python3 -m bench.fracosc_same_answers --save FILE      # before the edit
    python3 -m bench.fracosc_same_answers --compare FILE   # after: exit 1 on any difference

Cases: the coverage bench's four truths, complete and partial records, noise 0.5 % and 2 %, two
seeds, the default fit and profile=False; a plain grid N = 256, fixed T and h_end, given starts;
the synthetic test records (tests/data/synthetic) through `python -m fracosc fit` (its JSON and
printed text); solves fast and dense, with and without forcing. Every float is compared exactly
(NaN equal to NaN), every array element by element.
"""
import argparse
import contextlib
import dataclasses
import io
import math
import os
import pickle
import sys
import tempfile

import numpy as np

from fracosc import fit, solve
from fracosc.__main__ import main as cli_main
from fracosc.exact import Manufactured

from bench.fracosc_coverage import H_END, N_POINTS, T_TRUE, TRUTHS, truth_curve

SYNTHETIC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "data", "synthetic")


def _record(alpha, beta, kind, noise, seed, _curves={}):
    """(t in s, y in m) of the coverage bench's record of that row and seed."""
    if (alpha, beta) not in _curves:
        _curves[alpha, beta] = truth_curve(alpha, beta)
    tg, u = _curves[alpha, beta]
    t = np.linspace(0.0, 30.0 if kind == "complete" else 15.0, N_POINTS)
    y = H_END * np.interp(np.clip(t / T_TRUE, 0.0, 1.0), tg, u)
    return t, y + np.random.default_rng(seed).normal(0.0, noise * H_END, t.size)


def plain(value):
    """A FitResult (or anything) as plain Python / numpy values, private fields included."""
    if dataclasses.is_dataclass(value):
        out = {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        out["type"] = type(value).__name__
        return out
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return np.array(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def fit_cases(quick=False):
    """(label, t, y, kwargs) of every fit compared."""
    seeds = (0,) if quick else (0, 1)
    for alpha, beta in TRUTHS:
        for kind in ("complete", "partial"):
            for noise in (0.005, 0.02):
                for seed in seeds:
                    t, y = _record(alpha, beta, kind, noise, seed)
                    for profile in (True, False):
                        yield (f"{alpha},{beta},{kind},{noise},s{seed},profile={profile}", t, y,
                               dict(partial=kind == "partial", profile=profile))
    t, y = _record(0.72, 3.1, "complete", 0.005, 3)
    yield "N=256 complete", t, y, dict(N=256)
    yield "T, h_end fixed", t, y, dict(T=25.0, h_end=H_END)
    yield "h_end fixed, sect3", t, y, dict(h_end=H_END, convention="sect3")
    yield "starts given", t, y, dict(alpha0=0.7, beta0=3.0, profile=False)
    yield "no Feldman-Cousins", *_record(0.99, 3.6, "complete", 0.005, 3), dict(feldman_cousins=False)
    t, y = _record(0.5, 1.0, "partial", 0.005, 3)
    yield "N=256 partial", t, y, dict(N=256, partial=True)
    yield "T fixed partial", t, y, dict(T=25.0, partial=True, profile=False)


def solve_cases():
    for alpha, beta, N in ((0.2, 0.5, 5000), (0.6, 2.0, 20000), (0.99, 3.6, 3000), (1.0, 10.0, 4000),
                           (0.6, 2.0, 12), (0.5, 0.0, 300), (0.3, 1e6, 500)):
        yield f"solve {alpha},{beta},{N}", dict(alpha=alpha, beta=beta, N=N)
    m = Manufactured(0.6, 2.0)
    yield "solve forced 0.6", dict(alpha=0.6, beta=2.0, N=3000, h_end=m.h_end, f=m.f)
    yield "solve dense 0.4", dict(alpha=0.4, beta=2.0, N=400, method="dense")
    yield "solve T=25", dict(alpha=0.72, beta=3.1 / 25 ** 1.44, N=2000, T=25.0, h_end=0.2)


def cli_cases():
    for case in sorted(os.listdir(SYNTHETIC)):
        rec = os.path.join(SYNTHETIC, case, "record.csv")
        yield f"cli {case} height", [rec, "--height-col", "h_m"]
        yield f"cli {case} mass", [rec, "--mass-col", "mass_in_silo_kg", "--partial"]
    rec = os.path.join(SYNTHETIC, "synthetic-cstar-0.25", "record.csv")
    yield "cli decimate h-bed", [rec, "--decimate", "2", "--h-bed", "0.215", "--T", "3.0"]


def run_cli(argv):
    """(exit code, stdout, stderr, JSON written) of `python -m fracosc fit argv --json`."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "fit.json")
        so, se = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
            try:
                code = cli_main(["fit"] + argv + ["--json", out, "--no-progress"])
            except SystemExit as err:
                code = err.code
        text = open(out).read() if os.path.exists(out) else None
    return code, so.getvalue().replace(tmp, "TMP"), se.getvalue().replace(tmp, "TMP"), text


def collect(quick=False):
    answers = {}
    for label, t, y, kw in fit_cases(quick):
        r = fit(t, y, **kw)
        answers[label] = plain(r)
        answers[label]["model(t)"] = r.model(t)
        print(label, r.alpha, r.nfev, flush=True)
    for label, kw in solve_cases():
        r = solve(**kw)
        answers[label] = {"h": r.h, "t": r.t, "residual": r.residual, "nit": r.nit, "message": r.message}
    for label, argv in cli_cases():
        answers[label] = run_cli(argv)
        print(label, answers[label][0], flush=True)
    return answers


def differences(a, b, where=""):
    """Paths where a and b differ (exact comparison)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        same = a.shape == b.shape and a.dtype == b.dtype and (
            np.array_equal(a, b, equal_nan=True) if a.dtype.kind in "fc" else np.array_equal(a, b))
        return [] if same else [where]
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}/{k} (missing on one side)" for k in set(a) ^ set(b)]
        for k in a:
            if k in b:
                out += differences(a[k], b[k], f"{where}/{k}")
        return out
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{where} (length)"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    return [] if (type(a) is type(b) or {type(a), type(b)} <= {int, bool}) and a == b else [where]


def endpoint_shift(a, b):
    """Largest |endpoint b - endpoint a| / a's 68 % width over alpha's and beta*'s identified interval
    ends (a, b: `plain` FitResults); inf when success or identification differ."""
    if a["success"] != b["success"] or a["not_identified"] != b["not_identified"]:
        return math.inf
    worst = 0.0
    for name in ("alpha", "beta"):
        ia, ib = a["intervals"].get(name, {}), b["intervals"].get(name, {})
        ends = ("lo", "hi", "lo2", "hi2")
        if name in a["not_identified"] or any(ia.get(k) is None or ib.get(k) is None for k in ends):
            continue
        width = ia["hi"] - ia["lo"]
        if width > 0:
            worst = max(worst, max(abs(ib[k] - ia[k]) for k in ends) / width)
    return worst


def main(argv=None):
    p = argparse.ArgumentParser(prog="python3 -m bench.fracosc_same_answers", description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", metavar="FILE")
    g.add_argument("--compare", metavar="FILE")
    p.add_argument("--quick", action="store_true", help="one seed per row instead of two")
    args = p.parse_args(argv)
    answers = collect(args.quick)
    if args.save:
        with open(args.save, "wb") as fh:
            pickle.dump(answers, fh)
        print(f"{len(answers)} answers saved to {args.save}")
        return 0
    with open(args.compare, "rb") as fh:
        saved = pickle.load(fh)
    diff = [d for k in saved if k in answers for d in differences(saved[k], answers[k], k)]
    worst = max(((endpoint_shift(saved[k], answers[k]), k) for k in saved
                 if k in answers and isinstance(saved[k], dict) and "intervals" in saved[k]), default=(0.0, ""))
    print(f"largest alpha / beta* interval endpoint shift: {worst[0]:.2e} of the 68 % width ({worst[1]})")
    diff += [f"{k} (not computed now)" for k in saved if k not in answers]
    for d in diff:
        print("DIFFERS:", d)
    print(f"{len(saved)} answers compared: {'identical' if not diff else f'{len(diff)} differences'}")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
