"""Reading a discharge record: the CSV reader of `python -m fracosc fit` (delimiter, comments and
bad rows handled, every error naming the file) and the observables of a silo record (the free
surface, the mass-equivalent height, the vertical section)."""
import csv
import itertools
import json
import math
import os
from array import array
from pathlib import Path
import sys

import numpy as np

from .cli_guards import num


def read_record(path, time_col="t_s", height_col=None, mass_col=None, loss_col=None):
    """(t, loss, unit) from a CSV record: loss = first value - value of the chosen column
    (or the column itself with loss_col)."""
    return read_record_full(path, time_col, height_col, mass_col, loss_col=loss_col)[:3]


class Record:
    """What `read_record_full` read, beyond the arrays: the loss column, its kind ("height",
    "mass" or "loss"), rows read and kept, decimation factor."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _sniff(path):
    """ValueError naming the file when it is not a text CSV (NUL bytes, not UTF-8, no line
    break in its first MiB); a folder or a missing file raise OSError (which names it)."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 20)
        more = bool(fh.read(1))
    nul = head.find(b"\x00")
    if nul >= 0:
        raise ValueError(f"{path}: a binary file (NUL byte at offset {nul}), not a CSV record")
    try:
        head.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        if not (more and err.start >= len(head) - 4):       # a character cut by the 1-MiB sample is fine
            raise ValueError(f"{path}: not UTF-8 text (byte 0x{head[err.start]:02x} at offset {err.start}), "
                             f"not a CSV record") from None
    if more and b"\n" not in head and b"\r" not in head:
        raise ValueError(f"{path}: no line break in its first MiB, not a CSV record")


def read_record_full(path, time_col="t_s", height_col=None, mass_col=None, *, loss_col=None, decimate=1,
                     max_rows=None, info=None):
    """(t, loss, unit, first value) from a CSV record: loss = first value - value of the column
    (--height-col, --mass-col), or the column itself (--loss-col; the default when the file has
    no h_m column but a hstar column, as `solve` writes).

    Accepts a UTF-8 byte-order mark and ',', ';' or tab as the delimiter (detected from
    the header line), '#' comment lines and blank lines. Rows without the two columns, or
    with non-numbers in them, are dropped with a note on standard error naming how many
    and why. decimate=K keeps every K-th line after the header (the first data row is
    always kept); max_rows: ValueError once more data rows than this are read (a pipe,
    whose rows are not counted beforehand). info: a dict that receives the column, its
    kind, the rows read and the rows kept. Every error names the file.
    """
    if sum(bool(c) for c in (height_col, mass_col, loss_col)) > 1:
        raise ValueError("give one of --height-col, --mass-col, --loss-col")
    if os.path.isfile(path):
        _sniff(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            delimiter, header = _read_header(fh, path)
            col, kind = _loss_column(path, header, time_col, height_col, mass_col, loss_col)
            it, ic = header.index(time_col), header.index(col)
            lines = fh if decimate == 1 else itertools.islice(fh, 0, None, decimate)
            ta, ya, n_rows, short, bad = _read_rows(lines, delimiter, it, ic, path, max_rows)
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not UTF-8 text (byte 0x{err.object[err.start]:02x}), not a CSV record") from None
    except csv.Error as err:
        raise ValueError(f"{path}: not a readable CSV ({err})") from None
    read = f"{n_rows} rows" + (f" read (1 line in {decimate})" if decimate > 1 else "")
    if short:
        print(f"note: dropped {short} of {read} that have no {time_col!r} or {col!r} "
              f"field (too few fields)", file=sys.stderr)
    if n_rows == 0:
        raise ValueError(f"{path}: no data rows (only the header {header})")
    if bad:
        print(f"note: dropped {bad} of {read} with missing or non-numeric "
              f"{time_col}/{col}", file=sys.stderr)
    if not ta:
        raise ValueError(f"{path}: no finite rows in {time_col}, {col}")
    t, y = np.frombuffer(ta, dtype=float).copy(), np.frombuffer(ya, dtype=float).copy()
    if info is not None:
        info.update(col=col, kind=kind, rows_read=n_rows, rows_kept=int(t.size))
    unit = {"mass": "kg", "height": "m", "loss": ""}[kind]
    if kind == "loss":
        return t, y, unit, float(y[0])
    return t, y[0] - y, unit, float(y[0])


def _read_header(fh, path):
    """(delimiter, column names) from the first line of `fh` that is neither blank nor a '#'
    comment; the delimiter is the most frequent of ',', ';' and tab in it (default ',')."""
    header_line = None
    for line in fh:
        if line.strip() and not line.lstrip().startswith("#"):
            header_line = line
            break
    if header_line is None:
        raise ValueError(f"{path}: empty file (no header line, no data)")
    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    delimiter = max(counts, key=counts.get) if max(counts.values()) > 0 else ","
    return delimiter, [h.strip() for h in next(csv.reader([header_line], delimiter=delimiter))]


def _loss_column(path, header, time_col, height_col, mass_col, loss_col):
    """(column, kind) of the loss: the given column, else h_m (a height), else hstar (a loss, as
    `solve` writes); ValueError naming the file when it or the time column is missing."""
    if loss_col:
        col, kind = loss_col, "loss"
    elif mass_col:
        col, kind = mass_col, "mass"
    elif height_col or "h_m" in header or "hstar" not in header:
        col, kind = height_col or "h_m", "height"
    else:
        col, kind = "hstar", "loss"             # a `fracosc solve` output
    for name in (time_col, col):
        if name not in header:
            raise ValueError(f"{path}: no column {name!r}; columns are {header}"
                             + ("; a loss column (as solve's hstar) needs --loss-col" if name == col
                                and kind == "height" and not height_col else ""))
    return col, kind


def _read_rows(lines, delimiter, it, ic, path, max_rows):
    """(times, values, rows read, rows too short, rows not finite numbers) of the data lines
    (blank and '#' lines skipped); ValueError once more than max_rows rows are kept."""
    need = max(it, ic)
    ta, ya = array("d"), array("d")
    n_rows = short = bad = 0
    isfinite = math.isfinite
    for r in csv.reader((ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")),
                        delimiter=delimiter):
        n_rows += 1
        if len(r) <= need:
            short += 1
            continue
        try:
            a, b = float(r[it]), float(r[ic])
        except ValueError:
            bad += 1
            continue
        if not (isfinite(a) and isfinite(b)):
            bad += 1
            continue
        ta.append(a)
        ya.append(b)
        if max_rows is not None and len(ta) > max_rows:
            raise ValueError(f"{path}: more than {max_rows:,} data rows (the limit, --max-rows); "
                             f"pass --decimate K or --decimate auto")
    return ta, ya, n_rows, short, bad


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


def observable_loss(path, name, time_col="t_s", h_bed=None, h_hopper=None, *, decimate=1, max_rows=None, info=None):
    """(t, loss in m, h_bed, T or None, h_end or None) of a silo record for observable `name`
    (module doc); T and h_end are the section's end when the surface reaches the hopper."""
    if name not in OBSERVABLES:
        raise ValueError(f"--observable {name!r}: allowed {', '.join(OBSERVABLES)}")
    t, dh, _, h0 = read_record_full(path, time_col, "h_m", None, decimate=decimate, max_rows=max_rows, info=info)
    h_bed = h0 if h_bed is None else float(h_bed)
    h = h0 - dh
    if name == "surface":
        return t, h_bed - h, h_bed, None, None
    if name == "mass":
        tm, dm, _, m0 = read_record_full(path, time_col, None, "mass_in_silo_kg", decimate=decimate,
                                         max_rows=max_rows)
        if m0 <= 0 or len(tm) != len(t) or np.any(tm != t):
            raise ValueError(f"{path}: mass_in_silo_kg must be given (> 0 at the start) on every row of h_m")
        return t, h_bed * dm / m0, h_bed, None, None
    top = hopper_height(path, h_hopper)
    if not 0 < top < h_bed:
        raise ValueError(f"--h-hopper {num(top, 6)} m: allowed 0 < h_hopper < h_bed = {num(h_bed, 6)} m")
    below = np.flatnonzero(h < top)
    if below.size and below[0] == 0:
        raise ValueError(f"{path}: the surface starts below the hopper top h_hopper = {num(top, 6)} m")
    if not below.size:
        return t, h_bed - h, h_bed, None, h_bed - top
    i = below[0]
    t_s = float(np.interp(top, [h[i], h[i - 1]], [t[i], t[i - 1]]))
    return t[:i], h_bed - h[:i], h_bed, t_s, h_bed - top
