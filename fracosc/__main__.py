"""Command line of fracosc.

    python3 -m fracosc solve --alpha 0.9 --beta 2 --N 1000 --T 0.88 --h-end 0.215 --out h.csv
    python3 -m fracosc fit h.csv                         # a solve output: its hstar column is the loss
    python3 -m fracosc fit results/dem/<case>/record.csv [--time-col t_s]
        [--height-col h_m | --mass-col mass_in_silo_kg | --loss-col hstar | --observable surface|mass|section]
        [--h-hopper m] [--partial] [--T s] [--h-end loss] [--decimate K|auto] [--max-rows 100000]
        [--convention sect4|sect3] [--N 512] [--plot fit.png] [--json fit.json] [--force]

`solve` writes the CSV columns t_s, hstar (height loss h*(t), unit of --h-end).
`fit` reads a record (the project's DEM format: t_s, h_m, mass_in_silo_kg, n_in_silo),
forms the loss h*(t) = h(t0) - h(t) (or m(t0) - m(t) with --mass-col; --loss-col: the column
is the loss itself, as the hstar column of `solve`, taken by default when there is no h_m),
fits eq. (8) and prints alpha, beta, lambda with standard errors and the regime.
--observable names the loss from the silo record's columns h_m and mass_in_silo_kg
(h_bed = --h-bed or the first h_m):
  surface  the free-surface height loss h_bed - h (the default loss of h_m);
  mass     the mass-equivalent height loss h_bed (1 - m/m0);
  section  h_bed - h while the surface is in the vertical section (h >= --h-hopper, default the
           meta.json beside the record, inputs.geometry.h_hopper_m, else 0.1 m of Fig. 1); unless
           given, T = the time the surface reaches the hopper and h_end = h_bed - h_hopper.
Size: the data rows are counted before the record is parsed; more than --max-rows (default
100,000: about 25 s of CPU and 0.3 GB for a complete record, 2 min for a partial one) is
refused unless --decimate K (every K-th row) or --decimate auto (at most 10,000 rows).
Outputs (--out, --json, --plot) appear complete or not at all, and only with --force over an
existing file. Fits longer than 5 s report progress on standard error.
Exit status: 0 usable fit, 1 fit not usable (see its message), 2 bad input (one line on
standard error, no output file), 3 arrested record (the loss stops well short of h_bed;
verdict "arrested"), 130 interrupted (Ctrl-C; one line: what was kept, what was removed).
"""
import argparse
import json
import math
import os
from pathlib import Path
import sys

import numpy as np

from . import cli_guards as guards
from .cli_guards import num, plain
from .records import (H_HOPPER_DEFAULT_M, OBSERVABLES, Record, hopper_height, observable_loss,  # noqa: F401
                      read_record, read_record_full)
from .fitting import CONVENTIONS, STATUS_MESSAGES, fit
from .regime import Regime, classify
from .scheme import check_memory, solve

#: CPU seconds per grid interval of `solve --out` (the solve, about 1.2e-6 s, and writing the CSV)
SOLVE_S_PER_N = 3e-6


def _cmd_solve(args):
    outputs = args.outputs
    if args.out != "-":
        outputs.check(args.out, "--out")
    with guards.Progress("solve", SOLVE_S_PER_N * args.N, f" for N = {args.N:,}", enabled=args.progress):
        t, h = solve(args.alpha, args.beta, N=args.N, T=args.T, h_end=args.h_end, method=args.method)
        header = (f"# fracosc solve alpha={args.alpha} beta={args.beta} N={args.N} T={args.T} "
                  f"h_end={args.h_end} (eq. 16-18)\nt_s,hstar")

        def write(tmp):
            np.savetxt(tmp, np.column_stack([t, h]), delimiter=",", header=header, comments="", fmt="%.17g")
            if not hasattr(tmp, "write"):
                with open(tmp, "rb+") as fh:
                    os.fsync(fh.fileno())

        if args.out == "-":
            write(sys.stdout)
        else:
            outputs.stage(args.out, write)
            outputs.commit()
            print(f"wrote {args.out}: {t.size} rows (t_s, hstar)")
    return 0


def _json_safe(value):
    """JSON-safe copy: numpy to Python, non-finite floats to None (JSON has no Infinity)."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_json_safe(v) for v in list(value)]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "value") and isinstance(getattr(value, "value"), str):   # an Enum (Regime)
        return value.value
    return value


def grid_N(text):
    """argparse type for N: an integer, also written like 1e5."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"N must be an integer; got {text!r}")
    if not (math.isfinite(x) and x.is_integer()):
        raise argparse.ArgumentTypeError(f"N must be an integer; got {text!r}")
    return int(x)


def _positive_int(text):
    """argparse type: an integer >= 1 (also written like 1e5)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1; got {text!r}")
    if not (math.isfinite(x) and x.is_integer() and x >= 1):
        raise argparse.ArgumentTypeError(f"must be an integer >= 1; got {text!r}")
    return int(x)


def _decimate(text):
    """argparse type of --decimate: an integer >= 1 or 'auto'."""
    return "auto" if text.strip().lower() == "auto" else _positive_int(text)


def _fmt(x, se, not_identified=False, interval=None):
    if interval and "widened" in interval.get("method", "") and not not_identified:
        return (f"{x:.6g}, 68 % interval [{interval['lo']:.6g}, {interval['hi']:.6g}] "
                f"(linearised se {se:.3g} too small: {interval['method'].split(', ', 1)[1].replace(', ', '; ')})")
    if x is None:
        return "undefined"
    if se is None:
        return f"{x:.6g} (fixed)"
    if not_identified:
        return f"not identified (best fit {x:.3g}, se {se:.2g})"
    return f"{x:.6g} +- {se:.3g}"


def _check_times(path, t, time_col):
    """The checks of fit's times, naming the file, in plain numbers."""
    d = np.diff(t)
    if d.size and not np.all(d > 0):
        i = int(np.argmax(~(d > 0)))
        raise ValueError(f"{path}: {time_col} must increase strictly; data row {i + 2} has t = {num(t[i + 1], 6)} "
                         f"after t = {num(t[i], 6)} (rows counted after the header, dropped rows not counted)")
    if t[0] < 0:
        raise ValueError(f"{path}: {time_col} must be >= 0 (seconds from opening the outlet); the first is "
                         f"{num(t[0], 6)}")


def _record_checks(args, t, hstar, res, h_bed, h_end_stated, unit, partial):
    """(warnings, emptied, stall intervals) of the record's shape (cli_guards: ends_short, emptied, stalls)."""
    if h_end_stated is not None:
        ref, ref_name = h_end_stated, "the stated h_end"
    else:
        ref, ref_name = h_bed, "h_bed"
    warnings = []
    if not partial and not res.arrested:
        warnings += guards.ends_short(t, hstar, ref, ref_name, None if h_end_stated is not None else res.h_end, unit)
    emptied = guards.emptied(hstar, ref)
    stalls = guards.stalls(t, hstar, ref) if emptied else []
    if stalls:
        spans = ", ".join(f"{num(a)}-{num(b)} s" for a, b in stalls)
        warnings.append(f"the loss stalls (t = {spans}) and restarts before the record empties: eq. (8) has no "
                        f"stall-and-restart, so the fit averages over it")
    return warnings, emptied, stalls


#: verdicts read from the record itself (it stopped short, or it emptied with stalls), not from alpha
RECORD_VERDICTS = (Regime.ARRESTED, Regime.INTERMITTENT)


def _reads_alpha(regime, res):
    """False when the regime would be read from the alpha of a fit that does not describe its data."""
    return res.describes_data or regime in RECORD_VERDICTS


def _verdict_text(regime, res, args, emptied, stalls):
    if not _reads_alpha(regime, res):
        return "none: eq. (8) does not describe these data, so alpha is not a reading"
    if regime is Regime.INTERMITTENT:
        why = "stalls and restarts" if stalls else "alpha in the blocked range"
        return (f"{regime} (emptied, but {why}: alpha = {num(res.alpha)} <= {num(args.blocked_max, 2)}, which would "
                f"read blocked; eq. (8) has no stall-and-restart)")
    return str(regime)


def _cmd_fit(args):
    outputs = args.outputs
    _check_fit_options(args)
    rows, exact = guards.count_rows(args.record)
    k = guards.decimation(args.record, rows, exact, args.decimate, args.max_rows, args.partial)
    info = {}
    t, hstar, unit, h_bed, T, h_end, partial = _load_loss(args, k, info)
    if k > 1:
        print(f"note: decimated: kept 1 row in {k}, {t.size:,} of about {rows:,} data rows "
              f"(--decimate {args.decimate})", file=sys.stderr)
    _check_times(args.record, t, args.time_col)
    res = _run_fit(args, t, hstar, T, h_end, partial, h_bed, info)
    warnings, emptied, stalls = _record_checks(args, t, hstar, res, h_bed, h_end, unit, res.partial)
    regime = classify(res, mass_flow_min=args.mass_flow_min, blocked_max=args.blocked_max, emptied=emptied)
    _print_fit(args, res, unit, info, k, regime, emptied, stalls)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        out = {k_: getattr(res, k_) for k_ in res.__dataclass_fields__ if not k_.startswith("_")}
        regime_json = str(regime) if _reads_alpha(regime, res) else None       # no reading from a misfit
        out.update(x=res.x.tolist(), status_message=STATUS_MESSAGES[res.status], beta_T=res.beta_T, regime=regime_json, unit=unit, record=str(args.record),
                   cov=res.cov, verdict=regime_json, warnings=warnings, emptied=bool(emptied),
                   stalls=[list(s) for s in stalls], loss_column=info.get("col"),
                   rows_read=info.get("rows_read"), decimate=k, h_bed=h_bed)
        text = json.dumps(_json_safe(out), indent=2, allow_nan=False) + "\n"
        outputs.stage(args.json, lambda tmp: guards.fsync_write_text(tmp, text))
    if args.plot:
        _plot(outputs, args.plot, t, hstar, res, unit, regime)
    written = outputs.commit()
    for p in written:
        print(f"wrote {p}")
    if res.arrested:
        return 3
    return 0 if res.success else 1


def _check_fit_options(args):
    """The checks of `fit`'s outputs and grid before anything is read (ValueError, one line)."""
    args.outputs.check(args.json, "--json")
    args.outputs.check(args.plot, "--plot")
    if args.plot:
        _check_plot_format(args.plot)
    if args.N is not None:
        if args.N < 8:
            raise ValueError(f"--N must be an integer >= 8; got N={args.N}")
        check_memory(args.N)


def _load_loss(args, k, info):
    """(t in s, loss h*, unit, h_bed, T, h_end, partial) of the record: the --observable's loss
    (with the section's T and h_end) or the loss of the chosen column; h_bed: --h-bed, else the
    first value of a height or mass column (the loss of an empty silo), else None."""
    T, h_end, partial = args.T, args.h_end, args.partial
    if args.observable:
        if args.height_col or args.mass_col or args.loss_col:
            raise ValueError("give --observable or --height-col / --mass-col / --loss-col, not both")
        t, hstar, h_bed, T_obs, h_end_obs = observable_loss(args.record, args.observable, args.time_col,
                                                           args.h_bed, args.h_hopper, decimate=k,
                                                           max_rows=args.max_rows, info=info)
        if args.observable == "section":
            h_end = h_end_obs if h_end is None else h_end
            if T is None and T_obs is not None:
                T = T_obs
            elif T_obs is None and not partial:
                partial = True              # the surface never left the section: a partial record
        print(f"observable  {args.observable} (h_bed {h_bed:.6g} m"
              + (f", section ends at T = {T:.6g} s, h_end = {h_end:.6g} m" if args.observable == "section"
                 and T is not None else "") + ")")
        return t, hstar, "m", h_bed, T, h_end, partial
    if args.h_hopper is not None:
        raise ValueError("--h-hopper applies to --observable section only")
    t, hstar, unit, y0 = read_record_full(args.record, args.time_col, args.height_col, args.mass_col,
                                          loss_col=args.loss_col, decimate=k, max_rows=args.max_rows,
                                          info=info)
    # h_bed: the loss of an empty silo = the first value (height above the outlet, or mass);
    # a loss column does not say it
    if args.h_bed is not None:
        h_bed = args.h_bed
    else:
        h_bed = y0 if (y0 > 0 and info.get("kind") != "loss") else None
    return t, hstar, unit, h_bed, T, h_end, partial


def _run_fit(args, t, hstar, T, h_end, partial, h_bed, info):
    """`fit` with progress lines on a long fit; its ValueError naming the file and, for a loss that
    falls, the column option that would make it rise."""
    seconds, _ = guards.fit_cost(t.size, partial)
    detail = f" for {t.size:,} rows{', partial' if partial else ''}"
    try:
        with guards.Progress("fit", seconds, detail, enabled=args.progress):
            return fit(t, hstar, T=T, h_end=h_end, partial=partial,
                       convention=args.convention, N=args.N, h_bed=h_bed)
    except ValueError as err:
        text = str(err)
        if "height LOSS" in text:               # the column falls: a height given as a loss, or the reverse
            col = info.get("col")
            if info.get("kind") != "loss":
                text = (f"the loss formed from column {col!r} (first value - value) falls overall: is {col!r} "
                        f"a loss already? then pass --loss-col {col}")
            else:
                text = (f"the loss column {col!r} falls overall: is it a height or a mass? then pass "
                        f"--height-col {col} or --mass-col {col}")
        raise ValueError(text if str(args.record) in text else f"{args.record}: {text}") from None


def _print_fit(args, res, unit, info, k, regime, emptied, stalls):
    """The fit's summary on standard output, one quantity a line."""
    u = f" {unit}" if unit else ""
    loss_name = {"m": "loss in m", "kg": "loss in kg", "": f"loss column {info.get('col', 'hstar')}"}[unit]
    print(f"record      {args.record} ({res.n_points} points{f', 1 row in {k}' if k > 1 else ''}, "
          f"{loss_name}{', partial' if res.partial else ''})")
    print(f"alpha       {_fmt(res.alpha, res.alpha_se, 'alpha' in res.not_identified)}")
    print(f"beta*       {_fmt(res.beta, res.beta_se, 'beta' in res.not_identified)}   (dimensionless, on t* = t/T)")
    print(f"beta_T      {res.beta_T:.6g} s^(-2 alpha)   (= beta*/T^(2 alpha), t in s)")
    print(f"lambda      {_fmt(res.lam, res.lam_se, 'beta' in res.not_identified or 'alpha' in res.not_identified)}   (convention {res.convention})")
    print(f"T           {_fmt(res.T, res.T_se, 'T' in res.not_identified, res.intervals.get('T'))} s")
    print(f"h_end       {_fmt(res.h_end, res.h_end_se, 'h_end' in res.not_identified, res.intervals.get('h_end'))}{u}")
    print(f"rmse        {res.rmse:.4g}{u}")
    print(f"at bound    {', '.join(res.at_bound) or 'none'}")
    print(f"grid        {res.grid}; se from {res.intervals.get('alpha', {}).get('method', 'n/a')}")
    print(f"regime      {_verdict_text(regime, res, args, emptied, stalls)}")
    print(f"success     {res.success}: {plain(res.message)}")


def _check_plot_format(path):
    """ValueError (before the fit) when matplotlib cannot write the --plot file's format."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        from matplotlib.backend_bases import FigureCanvasBase
    except ImportError:
        return
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    if fmt not in FigureCanvasBase.get_supported_filetypes():
        raise ValueError(f"{path}: matplotlib cannot write .{fmt} files; use one of "
                         f"{', '.join(sorted(FigureCanvasBase.get_supported_filetypes()))}")


def _plot(outputs, path, t, hstar, res, unit, regime):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("note: matplotlib is not installed; no plot written", file=sys.stderr)
        return
    tm = np.linspace(0.0, max(res.T, t[-1]), 400)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(t, hstar, ".", ms=3, label="record")
    ax.plot(tm, res.model(tm), "-", label=f"eq. (8): alpha={res.alpha:.3f}, beta*={res.beta:.3g}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"height loss h* ({unit or 'unit of the loss column'})")
    ax.set_title(f"{regime}", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fmt = Path(path).suffix.lstrip(".").lower() or "png"

    def write(tmp):
        fig.savefig(tmp, dpi=120, format=fmt)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())

    try:
        outputs.stage(path, write)
    finally:
        plt.close(fig)


def build_parser():
    p = argparse.ArgumentParser(prog="fracosc", description="Fractional oscillator eq. (8): solve eq. (16)-(18), fit records.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve eq. (16)-(18) and write t_s,hstar as CSV")
    s.add_argument("--alpha", type=float, required=True, help="order alpha in (0, 1]")
    s.add_argument("--beta", type=float, required=True, help="beta >= 0 on the time scale of [0, T]")
    s.add_argument("--N", type=grid_N, default=1000, help="grid intervals (default 1000)")
    s.add_argument("--T", type=float, default=1.0, help="total time T in s (default 1)")
    s.add_argument("--h-end", type=float, default=1.0, help="final loss h*(T) (default 1)")
    s.add_argument("--method", choices=("auto", "dense", "fast"), default="auto")
    s.add_argument("--out", default="-", help="output CSV (default: standard output); `fit` reads it as it is "
                                              "(its hstar column is the loss)")
    s.add_argument("--force", action="store_true", help="overwrite an existing --out")
    s.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress lines on standard error (default: after 5 s)")
    s.set_defaults(func=_cmd_solve)
    f = sub.add_parser(
        "fit", help="fit eq. (8) to a CSV record and print alpha, beta, lambda, regime",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=(f"size limit: the data rows are counted before the record is parsed. The fit of a record costs\n"
                f"about {guards.FIT_S_BASE[False]:.2g} s + {guards.FIT_S_PER_ROW[False] * 1e6:.0f} us of CPU per row "
                f"(partial: {guards.FIT_S_BASE[True]:.2g} s + {guards.FIT_S_PER_ROW[True] * 1e6:.0f} us per row) and "
                f"{guards.FIT_BYTES_BASE / 1e6:.0f} MB + {guards.FIT_BYTES_PER_ROW / 1e3:.2g} kB\n"
                f"of memory per row (measured at 100,000 rows; fracosc/README.md, Command line). A record of more\n"
                f"than --max-rows rows (default {guards.MAX_ROWS:,}: about 40 s of CPU, 2 min partial, 0.3 GB) is "
                f"refused\nwith one line (exit status 2) unless --decimate is given.\n"
                f"exit status: 0 usable fit, 1 fit not usable, 2 bad input (one line, no output file),\n"
                f"3 arrested record, 130 interrupted (Ctrl-C: one line, no output file)."))
    f.add_argument("record", help="CSV with a time column and a height, mass or loss column")
    f.add_argument("--time-col", default="t_s", help="time column in s (default t_s)")
    g = f.add_mutually_exclusive_group()
    g.add_argument("--height-col", default=None, help="bed height column in m (default h_m): loss = first - value")
    g.add_argument("--mass-col", default=None, help="mass-in-silo column (e.g. mass_in_silo_kg): loss = first - value")
    g.add_argument("--loss-col", default=None,
                   help="a column that is the loss h*(t) itself, e.g. hstar of `fracosc solve` (the default "
                        "when the file has hstar and no h_m)")
    f.add_argument("--observable", choices=OBSERVABLES, default=None,
                   help="loss from a silo record: surface = h_bed - h, mass = h_bed (1 - m/m0), section = "
                        "h_bed - h while h >= --h-hopper (see the module help)")
    f.add_argument("--h-hopper", type=float, default=None,
                   help="hopper top above the outlet (m) for --observable section (default: meta.json, else 0.1)")
    f.add_argument("--partial", action="store_true", help="record ends before the silo is empty (fit T >= t_last)")
    f.add_argument("--T", type=float, default=None, help="fix the total emptying time T (s)")
    f.add_argument("--h-end", type=float, default=None, help="fix the final loss h*(T)")
    f.add_argument("--convention", choices=CONVENTIONS, default="sect4",
                   help="sect4: beta = lam^(1-alpha) (default); sect3: beta = lam^alpha")
    f.add_argument("--N", type=grid_N, default=None,
                   help="plain model grid on t* in [0,1] (default: Richardson-extrapolated, refined by the data)")
    f.add_argument("--h-bed", type=float, default=None,
                   help="loss of an empty silo (default: the first value of a height or mass column) for the "
                        "arrest, emptied and cut-off checks")
    f.add_argument("--mass-flow-min", type=float, default=0.95, help="alpha >= this: mass flow")
    f.add_argument("--blocked-max", type=float, default=0.60,
                   help="alpha <= this: blocked (Sect. 4), or intermittent when the record emptied")
    f.add_argument("--decimate", type=_decimate, default=1, metavar="K|auto",
                   help=f"fit every K-th row; auto: the smallest K that leaves at most {guards.AUTO_ROWS:,} rows")
    f.add_argument("--max-rows", type=_positive_int, default=guards.MAX_ROWS,
                   help=f"refuse a record of more data rows than this (after --decimate; default {guards.MAX_ROWS:,})")
    f.add_argument("--plot", default=None, help="write a PNG of data and fit (needs matplotlib)")
    f.add_argument("--json", default=None, help="write the fit result as JSON")
    f.add_argument("--force", action="store_true", help="overwrite existing --json / --plot files")
    f.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress lines on standard error (default: after 5 s of fitting)")
    f.set_defaults(func=_cmd_fit)
    return p


def _interrupted(outputs):
    """The one line of an interrupt: what was kept, what was removed."""
    existed = {p: p.exists() for p in outputs.planned}
    removed, kept = outputs.abort(rollback=False)      # outputs already complete stay
    if kept:
        first = f"kept {', '.join(kept)} (complete)"
    elif outputs.planned:
        first = "no output written (" + "; ".join(
            f"{p} {'left as it was' if existed[p] else 'not created'}" for p in outputs.planned) + ")"
    else:
        first = "no output written"
    second = f"removed the temporar{'y' if len(removed) == 1 else 'ies'} {', '.join(removed)}" if removed \
        else "no temporary file to remove"
    return f"interrupted; {first}; {second}"


def main(argv=None):
    args = build_parser().parse_args(argv)
    args.outputs = outputs = guards.Outputs(force=args.force, inputs=[getattr(args, "record", None)])
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"fracosc {args.command}: {_interrupted(outputs)}", file=sys.stderr)
        return 130
    except (ValueError, OSError) as err:
        outputs.abort()
        print(f"fracosc {args.command}: error: {plain(err)}", file=sys.stderr)
        return 2
    except MemoryError:
        outputs.abort()
        print(f"fracosc {args.command}: error: out of memory"
              + (f" on {args.record}; pass --decimate auto" if getattr(args, "record", None) else ""),
              file=sys.stderr)
        return 2
    except BaseException:
        outputs.abort()
        raise


if __name__ == "__main__":
    sys.exit(main())
