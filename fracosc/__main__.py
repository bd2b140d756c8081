"""Command line of fracosc.

    python3 -m fracosc solve --alpha 0.9 --beta 2 --N 1000 --T 0.88 --h-end 0.215 --out h.csv
    python3 -m fracosc fit results/dem/<case>/record.csv [--time-col t_s]
        [--height-col h_m | --mass-col mass_in_silo_kg | --observable surface|mass|section]
        [--h-hopper m] [--partial] [--T s] [--h-end loss]
        [--convention sect4|sect3] [--N 512] [--plot fit.png] [--json fit.json]

`solve` writes the CSV columns t_s, hstar (height loss h*(t), unit of --h-end).
`fit` reads a record (the project's DEM format: t_s, h_m, mass_in_silo_kg, n_in_silo),
forms the loss h*(t) = h(t0) - h(t) (or m(t0) - m(t) with --mass-col), fits eq. (8)
and prints alpha, beta, lambda with standard errors and the regime. --observable names the
loss from the silo record's columns h_m and mass_in_silo_kg (h_bed = --h-bed or the first h_m):
  surface  the free-surface height loss h_bed - h (the default loss of h_m);
  mass     the mass-equivalent height loss h_bed (1 - m/m0);
  section  h_bed - h while the surface is in the vertical section (h >= --h-hopper, default the
           meta.json beside the record, inputs.geometry.h_hopper_m, else 0.1 m of Fig. 1); unless
           given, T = the time the surface reaches the hopper and h_end = h_bed - h_hopper.
Exit status: 0 usable fit, 1 fit not usable (see its message), 2 bad input,
3 arrested record (the loss stops well short of h_bed; verdict "arrested").
"""
import argparse
import csv
import json
import math
import os
from pathlib import Path
import sys

import numpy as np

from .fitting import CONVENTIONS, fit
from .regime import classify
from .scheme import check_memory, solve


def _write_atomic(path, write):
    """Write through `write(tmp_path)` to a temporary name, then rename onto path."""
    path = Path(path)
    tmp = path.with_name(f"{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _cmd_solve(args):
    t, h = solve(args.alpha, args.beta, N=args.N, T=args.T, h_end=args.h_end, method=args.method)
    header = (f"# fracosc solve alpha={args.alpha} beta={args.beta} N={args.N} T={args.T} "
              f"h_end={args.h_end} (eq. 16-18)\nt_s,hstar")

    def write(tmp):
        np.savetxt(tmp, np.column_stack([t, h]), delimiter=",", header=header, comments="", fmt="%.17g")

    if args.out == "-":
        write(sys.stdout)
    else:
        _write_atomic(args.out, write)
        print(f"wrote {args.out}: {t.size} rows (t_s, hstar)")
    return 0


def read_record(path, time_col="t_s", height_col=None, mass_col=None):
    """(t, loss, unit) from a CSV record: loss = first value - value of the chosen column."""
    return read_record_full(path, time_col, height_col, mass_col)[:3]


def read_record_full(path, time_col="t_s", height_col=None, mass_col=None):
    """(t, loss, unit, first value) from a CSV record: loss = first value - value of the column.

    Accepts a UTF-8 byte-order mark and ',', ';' or tab as the delimiter (detected from
    the header line). Rows without the two columns, or with non-numbers in them, are
    dropped with a note on standard error naming how many and why.
    """
    if height_col and mass_col:
        raise ValueError("give either --height-col or --mass-col, not both")
    col = mass_col or height_col or "h_m"
    unit = "kg" if mass_col else "m"
    with open(path, newline="", encoding="utf-8-sig") as fh:
        lines = [ln for ln in fh.read().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: empty file")
    counts = {d: lines[0].count(d) for d in (",", ";", "\t")}
    delimiter = max(counts, key=counts.get) if max(counts.values()) > 0 else ","
    rows = list(csv.reader(lines, delimiter=delimiter))
    header = [h.strip() for h in rows[0]]
    for name in (time_col, col):
        if name not in header:
            raise ValueError(f"{path}: no column {name!r}; columns are {header}")
    it, ic = header.index(time_col), header.index(col)

    def number(s):
        try:
            return float(s)
        except ValueError:
            return math.nan

    short = sum(1 for r in rows[1:] if len(r) <= max(it, ic))
    data = np.array([[number(r[it]), number(r[ic])] for r in rows[1:] if len(r) > max(it, ic)]).reshape(-1, 2)
    if short:
        print(f"note: dropped {short} of {len(rows) - 1} rows that have no {time_col!r} or {col!r} "
              f"field (too few fields)", file=sys.stderr)
    if data.size == 0:
        raise ValueError(f"{path}: no data rows")
    finite = np.all(np.isfinite(data), axis=1)
    if not finite.all():
        print(f"note: dropped {int((~finite).sum())} of {len(rows) - 1} rows with missing or non-numeric "
              f"{time_col}/{col}", file=sys.stderr)
    t, y = data[finite, 0], data[finite, 1]
    if t.size == 0:
        raise ValueError(f"{path}: no finite rows in {time_col}, {col}")
    return t, y[0] - y, unit, float(y[0])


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


OBSERVABLES = ("surface", "mass", "section")
#: height of the hopper top above the outlet when neither --h-hopper nor a meta.json gives it (m):
#: Fig. 1, H32 - H31 = 0.399 - 0.299
H_HOPPER_DEFAULT_M = 0.1


def hopper_height(record_path, given=None):
    """--h-hopper, else inputs.geometry.h_hopper_m of the meta.json beside the record, else 0.1 m."""
    if given is not None:
        return float(given)
    meta = Path(record_path).with_name("meta.json")
    try:
        h = json.loads(meta.read_text())["inputs"]["geometry"]["h_hopper_m"]
        return float(h) if h and h > 0 else H_HOPPER_DEFAULT_M
    except (OSError, ValueError, KeyError, TypeError):
        return H_HOPPER_DEFAULT_M


def observable_loss(path, name, time_col="t_s", h_bed=None, h_hopper=None):
    """(t, loss in m, h_bed, T or None, h_end or None) of a silo record for observable `name`
    (module doc); T and h_end are the section's end when the surface reaches the hopper."""
    if name not in OBSERVABLES:
        raise ValueError(f"--observable {name!r}: allowed {', '.join(OBSERVABLES)}")
    t, dh, _, h0 = read_record_full(path, time_col, "h_m", None)
    h_bed = h0 if h_bed is None else float(h_bed)
    h = h0 - dh
    if name == "surface":
        return t, h_bed - h, h_bed, None, None
    if name == "mass":
        tm, dm, _, m0 = read_record_full(path, time_col, None, "mass_in_silo_kg")
        if m0 <= 0 or len(tm) != len(t) or np.any(tm != t):
            raise ValueError(f"{path}: mass_in_silo_kg must be given (> 0 at the start) on every row of h_m")
        return t, h_bed * dm / m0, h_bed, None, None
    top = hopper_height(path, h_hopper)
    if not 0 < top < h_bed:
        raise ValueError(f"--h-hopper {top!r} m: allowed 0 < h_hopper < h_bed = {h_bed!r} m")
    below = np.flatnonzero(h < top)
    if below.size and below[0] == 0:
        raise ValueError(f"{path}: the surface starts below the hopper top h_hopper = {top!r} m")
    if not below.size:
        return t, h_bed - h, h_bed, None, h_bed - top
    i = below[0]
    t_s = float(np.interp(top, [h[i], h[i - 1]], [t[i], t[i - 1]]))
    return t[:i], h_bed - h[:i], h_bed, t_s, h_bed - top


def _cmd_fit(args):
    if args.N is not None:
        if args.N < 8:
            raise ValueError(f"--N must be an integer >= 8; got N={args.N}")
        check_memory(args.N)
    T, h_end, partial = args.T, args.h_end, args.partial
    if args.observable:
        if args.height_col or args.mass_col:
            raise ValueError("give --observable or --height-col / --mass-col, not both")
        t, hstar, h_bed, T_obs, h_end_obs = observable_loss(args.record, args.observable, args.time_col,
                                                           args.h_bed, args.h_hopper)
        unit = "m"
        if args.observable == "section":
            h_end = h_end_obs if h_end is None else h_end
            if T is None and T_obs is not None:
                T = T_obs
            elif T_obs is None and not partial:
                partial = True              # the surface never left the section: a partial record
        print(f"observable  {args.observable} (h_bed {h_bed:.6g} m"
              + (f", section ends at T = {T:.6g} s, h_end = {h_end:.6g} m" if args.observable == "section"
                 and T is not None else "") + ")")
    else:
        if args.h_hopper is not None:
            raise ValueError("--h-hopper applies to --observable section only")
        t, hstar, unit, y0 = read_record_full(args.record, args.time_col, args.height_col, args.mass_col)
        # h_bed: the loss of an empty silo = the first value (height above the outlet, or mass)
        h_bed = args.h_bed if args.h_bed is not None else (y0 if y0 > 0 else None)
    res = fit(t, hstar, T=T, h_end=h_end, partial=partial,
              convention=args.convention, N=args.N, h_bed=h_bed)
    regime = classify(res, mass_flow_min=args.mass_flow_min, blocked_max=args.blocked_max)
    print(f"record      {args.record} ({res.n_points} points, loss in {unit}{', partial' if res.partial else ''})")
    print(f"alpha       {_fmt(res.alpha, res.alpha_se, 'alpha' in res.not_identified)}")
    print(f"beta*       {_fmt(res.beta, res.beta_se, 'beta' in res.not_identified)}   (dimensionless, on t* = t/T)")
    print(f"beta_T      {res.beta_T:.6g} s^(-2 alpha)   (= beta*/T^(2 alpha), t in s)")
    print(f"lambda      {_fmt(res.lam, res.lam_se, 'beta' in res.not_identified or 'alpha' in res.not_identified)}   (convention {res.convention})")
    print(f"T           {_fmt(res.T, res.T_se, 'T' in res.not_identified, res.intervals.get('T'))} s")
    print(f"h_end       {_fmt(res.h_end, res.h_end_se, 'h_end' in res.not_identified, res.intervals.get('h_end'))} {unit}")
    print(f"rmse        {res.rmse:.4g} {unit}")
    print(f"at bound    {', '.join(res.at_bound) or 'none'}")
    print(f"grid        {res.grid}; se from {res.intervals.get('alpha', {}).get('method', 'n/a')}")
    print(f"regime      {regime}")
    print(f"success     {res.success}: {res.message}")
    if args.json:
        out = {k: getattr(res, k) for k in res.__dataclass_fields__ if not k.startswith("_")}
        out.update(beta_T=res.beta_T, regime=str(regime), unit=unit, record=str(args.record),
                   cov=res.cov, verdict=str(regime))
        text = json.dumps(_json_safe(out), indent=2, allow_nan=False) + "\n"
        _write_atomic(args.json, lambda tmp: Path(tmp).write_text(text))
    if args.plot:
        _plot(args.plot, t, hstar, res, unit, regime)
    if res.arrested:
        return 3
    return 0 if res.success else 1


def _plot(path, t, hstar, res, unit, regime):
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
    ax.set_ylabel(f"height loss h* ({unit})")
    ax.set_title(f"{regime}", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fmt = Path(path).suffix.lstrip(".") or "png"
    _write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=120, format=fmt))
    plt.close(fig)
    print(f"wrote {path}")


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
    s.add_argument("--out", default="-", help="output CSV (default: standard output)")
    s.set_defaults(func=_cmd_solve)
    f = sub.add_parser("fit", help="fit eq. (8) to a CSV record and print alpha, beta, lambda, regime")
    f.add_argument("record", help="CSV with a time column and a height or mass column")
    f.add_argument("--time-col", default="t_s", help="time column in s (default t_s)")
    g = f.add_mutually_exclusive_group()
    g.add_argument("--height-col", default=None, help="bed height column in m (default h_m)")
    g.add_argument("--mass-col", default=None, help="mass-in-silo column (e.g. mass_in_silo_kg)")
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
                   help="loss of an empty silo (default: the first value of the column) for the arrest check")
    f.add_argument("--mass-flow-min", type=float, default=0.95, help="alpha >= this: mass flow")
    f.add_argument("--blocked-max", type=float, default=0.60, help="alpha <= this: blocked (Sect. 4)")
    f.add_argument("--plot", default=None, help="write a PNG of data and fit (needs matplotlib)")
    f.add_argument("--json", default=None, help="write the fit result as JSON")
    f.set_defaults(func=_cmd_fit)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError) as err:
        print(f"fracosc {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
