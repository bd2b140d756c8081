"""Guards of the fracosc command line (`python3 -m fracosc`).

* The size of a record, decided from its row count before it is parsed (`count_rows`,
  `fit_cost`): the cost per row was measured on this project's machine (fracosc/README.md,
  "Command line"), and a record beyond `MAX_ROWS` rows is refused unless decimated.
* Progress on standard error for a fit (or solve) that runs longer than a few seconds.
* Outputs that appear complete or not at all (`Outputs`): each is written to a temporary
  name in its own folder and renamed onto its name only when every output of the command
  is complete; on an error or an interrupt the temporaries are removed. An existing output
  is overwritten only with --force.
* Plain numbers in messages (`plain`: no ``np.float64(0.31)``).
* The shape of a record the fit cannot see: cut off before the silo emptied without
  --partial (`ends_short`), emptied (`emptied`), stalls (`stalls`).
"""
import math
import os
import re
import secrets
import sys
import threading
import time
from pathlib import Path

from .scheme import available_memory

# ----------------------------------------------------------------------------- size
#: data rows above which `fit` refuses a record unless it is decimated (--decimate, --max-rows).
#: At the measured cost below, this many rows take about 40 s of CPU (complete record) to
#: 2 min (partial) and about 0.3 GB.
MAX_ROWS = 100_000
#: rows that --decimate auto keeps at most (a fit of 2-4 s CPU, measured)
AUTO_ROWS = 10_000
#: measured cost of `python3 -m fracosc fit` (read + fit with profile intervals), per record
#: and per data row, CPU seconds: complete record, partial record (fracosc/README.md). Not
#: linear in the rows (more rows, smaller se, a finer model grid): the per-row figure is the
#: one at 1e5 rows, so smaller records take less than this estimate
FIT_S_BASE = {False: 1.5, True: 5.0}
FIT_S_PER_ROW = {False: 3.5e-4, True: 1.1e-3}
#: peak memory (bytes): the interpreter with numpy/scipy loaded, and per data row
FIT_BYTES_BASE = 120e6
FIT_BYTES_PER_ROW = 1.6e3
#: a file larger than this is not counted line by line: its rows are estimated from its size
COUNT_EXACT_MAX_BYTES = 1 << 30
_SAMPLE_BYTES = 1 << 20


def count_rows(path):
    """(data rows, exact) of a CSV file without parsing it: the number of lines after the
    first (the header; comment and blank lines count too, so this is an upper bound).
    Files over COUNT_EXACT_MAX_BYTES are estimated from their size and the mean line length
    of their first MiB (exact=False). Not a regular file (a pipe): (None, False)."""
    st = os.stat(path)
    if not os.path.isfile(path):
        return None, False
    size = st.st_size
    with open(path, "rb") as fh:
        if size > COUNT_EXACT_MAX_BYTES:
            sample = fh.read(_SAMPLE_BYTES)
            lines = max(sample.count(b"\n"), 1)
            return max(int(size * lines / len(sample)) - 1, 0), False
        n, last = 0, b"\n"
        while True:
            block = fh.read(1 << 20)
            if not block:
                break
            n += block.count(b"\n")
            last = block[-1:]
    if size and last != b"\n":
        n += 1                                      # a last line without its line break
    return max(n - 1, 0), True


def fit_cost(rows, partial=False):
    """(CPU seconds, peak bytes) of a fit of `rows` data rows (measured, see the constants)."""
    partial = bool(partial)
    return (FIT_S_BASE[partial] + FIT_S_PER_ROW[partial] * rows,
            FIT_BYTES_BASE + FIT_BYTES_PER_ROW * rows)


def duration(seconds):
    """'40 s', '3.5 min', '2.1 h' (plain text for messages)."""
    seconds = float(seconds)
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.2g} min"
    return f"{seconds / 3600:.2g} h"


def size_text(nbytes):
    """'350 MB', '15 GB'."""
    nbytes = float(nbytes)
    return f"{nbytes / 1e9:.3g} GB" if nbytes >= 1e9 else f"{nbytes / 1e6:.0f} MB"


def decimation(path, rows, exact, decimate, max_rows, partial):
    """The factor K (keep every K-th data row) for a record of `rows` rows, or ValueError
    (one line, naming the file, the estimated cost and what to pass instead).

    decimate: 1 (none), an integer K, or "auto" (the smallest K that leaves at most
    AUTO_ROWS rows, or max_rows if that is smaller)."""
    if rows is None:                                # a pipe: the reader stops at max_rows
        return 1 if decimate == "auto" else int(decimate)
    if decimate == "auto":
        target = min(AUTO_ROWS, max_rows)
        k = max(1, math.ceil(rows / target))
    else:
        k = int(decimate)
    kept = math.ceil(rows / k)
    seconds, nbytes = fit_cost(kept, partial)
    about = "" if exact else "about "
    if kept > max_rows:
        need = math.ceil(rows / max_rows)
        raise ValueError(
            f"{path}: {about}{rows:,} data rows{' (estimated from the file size)' if not exact else ''}"
            f"{f' ({kept:,} after --decimate {k})' if k > 1 else ''}: fitting them would take about "
            f"{duration(seconds)} of CPU and {size_text(nbytes)} of memory, beyond the limit of {max_rows:,} "
            f"rows; pass --decimate {need} (1 row in {need}) or --decimate auto (at most "
            f"{min(AUTO_ROWS, max_rows):,} rows), or raise the limit with --max-rows")
    avail = available_memory() if nbytes > 2 ** 28 else None     # below 256 MB: not worth reading /proc
    if avail is not None and nbytes > avail:
        fits = max((avail - FIT_BYTES_BASE) / FIT_BYTES_PER_ROW, 1.0)
        raise ValueError(
            f"{path}: {about}{kept:,} data rows would need about {size_text(nbytes)} of memory, more than the "
            f"{size_text(avail)} available; pass --decimate {math.ceil(rows / fits)} or --decimate auto")
    return k


# ----------------------------------------------------------------------------- progress
#: seconds before the first progress line (a shorter fit prints none) and between lines
PROGRESS_FIRST_S = 5.0
PROGRESS_EVERY_S = 15.0


class Progress:
    """Progress lines on standard error while the main thread works (a context manager).

    Quiet for the first PROGRESS_FIRST_S seconds, then one line every PROGRESS_EVERY_S:
    elapsed time and, from `expected_s` (the estimate from the row count), the time left.
    The work stays in the main thread, so Ctrl-C interrupts it as usual."""

    def __init__(self, what, expected_s=None, detail="", enabled=True, stream=None):
        self.what, self.expected_s, self.detail, self.enabled = what, expected_s, detail, enabled
        self.stream = stream
        self.lines = 0
        self._stop = threading.Event()
        self._thread = None

    def __enter__(self):
        if self.enabled:
            self._t0, self._cpu0 = time.monotonic(), time.process_time()
            self._thread = threading.Thread(target=self._run, name="fracosc-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        return False

    def line(self, elapsed, cpu=None):
        """The progress line after `elapsed` s of wall time and `cpu` s of CPU (the estimate is
        of CPU: the time left is scaled by wall/CPU so far, which follows the machine's load)."""
        text = f"{self.what}: {duration(elapsed)} elapsed"
        if self.expected_s:
            cpu = elapsed if not cpu or cpu <= 0 else cpu
            left = (self.expected_s - cpu) * elapsed / cpu
            if left > 0:
                text += (f", about {duration(left)} left (estimated {duration(self.expected_s)} of CPU"
                         f"{self.detail})")
            else:
                text += f" (longer than the {duration(self.expected_s)} of CPU estimated{self.detail})"
        if self.lines == 0:
            text += "; Ctrl-C stops it and writes nothing"
        return text

    def _run(self):
        wait = PROGRESS_FIRST_S
        while not self._stop.wait(wait):
            stream = self.stream or sys.stderr
            print(self.line(time.monotonic() - self._t0, time.process_time() - self._cpu0), file=stream,
                  flush=True)
            self.lines += 1
            wait = PROGRESS_EVERY_S


# ----------------------------------------------------------------------------- outputs
class Outputs:
    """The output files of one command: checked before the work, written to temporaries in
    their folders, renamed onto their names together at `commit`; `abort` removes the
    temporaries (and any output this command had already renamed into place)."""

    def __init__(self, force=False, inputs=()):
        self.force = bool(force)
        self.inputs = [Path(p) for p in inputs if p]
        self.planned = []          # final paths, checked
        self.staged = []           # (tmp, final)
        self.committed = []        # finals renamed into place by this command
        self._existed = {}
        self._final = {}           # the name given -> the file written (a symlink's target)

    def check(self, path, what="output"):
        """ValueError (one line) unless `path` can be written: its folder exists, it is not a
        folder, not an input, not named twice, and it does not exist (unless force)."""
        if path is None or path == "-":
            return None
        p = Path(path)
        if p.is_dir():
            raise ValueError(f"{p}: is a folder; give a file name for the {what}")
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise ValueError(f"{p}: folder {parent} does not exist (for the {what})")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"{p}: folder {parent} is not writable (for the {what})")
        for q in self.inputs:
            same = q.resolve() == p.resolve() or (q.exists() and p.exists() and os.path.samefile(p, q))
            if same:
                raise ValueError(f"{p}: is the input record; the {what} must be another file")
        if p.is_symlink():
            p = Path(os.path.realpath(p))            # write the file the link points to, keep the link
        if p.exists() and not p.is_file():
            raise ValueError(f"{path}: not a regular file (a device or pipe); give a file name for the {what}")
        if any(p.resolve() == q.resolve() for q in self.planned):
            raise ValueError(f"{p}: named for two outputs")
        exists = p.exists()
        if exists and not self.force:
            raise ValueError(f"{p}: exists; pass --force to overwrite it")
        self._existed[p.resolve()] = exists
        self._final[str(path)] = p
        self.planned.append(p)
        return p

    def stage(self, path, write):
        """Write through write(tmp) to a temporary beside `path` (same suffix)."""
        p = self._final.get(str(path), Path(path))
        tmp = p.with_name(f".{p.name}.{os.getpid()}-{secrets.token_hex(3)}.tmp{p.suffix}")
        with open(tmp, "x"):                       # reserve the name (permissions follow the umask)
            pass
        self.staged.append((tmp, p))
        write(tmp)
        return tmp

    def commit(self):
        """Rename every staged output onto its name; the list of names written."""
        for tmp, p in self.staged:
            if not self.force and p.exists() and not self._existed.get(p.resolve(), False):
                raise ValueError(f"{p}: appeared while the command ran; pass --force to overwrite it")
        for tmp, p in list(self.staged):
            os.replace(tmp, p)
            self.staged.remove((tmp, p))
            self.committed.append(p)
        return list(self.committed)

    def abort(self, rollback=True):
        """Remove the temporaries; with rollback also the outputs this command had already
        renamed into place and that did not exist before (one it replaced is kept: it is
        complete). Returns (removed names, kept names)."""
        removed, kept = [], []
        for tmp, _ in self.staged:
            try:
                tmp.unlink()
                removed.append(tmp.name)
            except FileNotFoundError:
                pass
            except OSError:
                kept.append(str(tmp))
        self.staged = []
        for p in self.committed:
            if rollback and not self._existed.get(p.resolve(), False):
                try:
                    p.unlink()
                    removed.append(str(p))
                except OSError:
                    kept.append(str(p))
            else:
                kept.append(str(p))
        self.committed = []
        return removed, kept


def fsync_write_text(path, text):
    """Write `text` to path and flush it to the disk (a full disk fails here, not later)."""
    with open(path, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


# ----------------------------------------------------------------------------- messages
_NP_SCALAR = re.compile(r"\bnp\.(?:float|int|uint|bool_?)\d*\(([^()]*)\)")


def num(x, digits=3):
    """A plain number for a message: 0.31, 1.5e+04, never np.float64(...)."""
    try:
        return f"{float(x):.{digits}g}"
    except (TypeError, ValueError):
        return str(x)


def plain(text):
    """`text` with numpy scalar reprs (np.float64(0.31)) replaced by plain numbers."""
    def repl(m):
        inner = m.group(1).strip()
        try:
            return f"{float(inner):.6g}"
        except ValueError:
            return inner
    return _NP_SCALAR.sub(repl, str(text))


# ----------------------------------------------------------------------------- record shape
#: a record (not --partial) whose final loss (`final_loss`) is below this fraction of h_bed (or of the stated
#: h_end) ends short: the warning of `ends_short` (the arrest check's 0.9 of fracosc.fitting)
SHORT_FRACTION = 0.9
#: ... or whose fitted h_end is above this factor x the largest loss observed
H_END_ABOVE = 1.1
#: the record emptied: its final loss (`final_loss`) reaches this fraction of h_bed (or of the stated h_end)
EMPTIED_FRACTION = 0.98
#: a stall: over a window of at least STALL_MIN_TIME of the record's duration (and at least 6
#: samples) the loss moves by less than STALL_FLAT h_bed (median of the window's last third
#: minus median of its first third: 10 % of the mean rate, robust to noise), inside STALL_RANGE
#: of h_bed (neither the start nor the emptied end)
STALL_FLAT = 0.01
STALL_MIN_TIME = 0.1
STALL_RANGE = (0.05, 0.95)


def final_loss(hstar):
    """The record's final loss: the largest of its last 3 samples (a record may end at the very
    sample the silo empties, so the samples before it are still lower)."""
    return float(max(hstar[-3:]))


def ends_short(t, hstar, h_ref, ref_name, fitted_h_end, unit):
    """Warnings (list of str) for a record fitted as complete (no --partial) that looks cut
    off: its final loss is below SHORT_FRACTION h_ref, or the fitted h_end is above
    H_END_ABOVE x the largest loss observed."""
    out = []
    final = final_loss(hstar)
    u = f" {unit}" if unit else ""
    if h_ref is not None and h_ref > 0 and final < SHORT_FRACTION * h_ref:
        out.append(f"the record ends at a loss of {num(final)}{u}, {100 * final / h_ref:.0f} % of {ref_name} = "
                   f"{num(h_ref)}{u}, at t = {num(t[-1])} s, and was fitted as complete (no --partial): if "
                   f"the silo had not emptied by then, T and h_end are wrong; refit with --partial")
    peak = float(max(hstar))
    if fitted_h_end is not None and peak > 0 and fitted_h_end > H_END_ABOVE * peak:
        out.append(f"the fitted h_end = {num(fitted_h_end)}{u} is {100 * (fitted_h_end / peak - 1):.0f} % above the "
                   f"largest loss observed ({num(peak)}{u}), yet the record was fitted as complete (no --partial)")
    return out


def emptied(hstar, h_ref):
    """True when the record's final loss (`final_loss`) reaches EMPTIED_FRACTION of h_ref."""
    return h_ref is not None and h_ref > 0 and final_loss(hstar) >= EMPTIED_FRACTION * h_ref


def stalls(t, hstar, h_ref):
    """[(t_start, t_end)] of the stalls of a record (see STALL_FLAT), merged where they overlap."""
    import numpy as np
    if h_ref is None or not h_ref > 0 or len(t) < 6:
        return []
    t, hstar = np.asarray(t, float), np.asarray(hstar, float)
    t0, t1 = float(t[0]), float(t[-1])
    width = STALL_MIN_TIME * (t1 - t0)
    if not width > 0:
        return []
    lo_lvl, hi_lvl = STALL_RANGE[0] * h_ref, STALL_RANGE[1] * h_ref
    found = []
    for start in np.arange(t0, t1 - width + 1e-12 * (t1 - t0), width / 4):
        sel = (t >= start) & (t <= start + width)
        if sel.sum() < 6:
            continue
        seg = hstar[sel]
        third = max(seg.size // 3, 1)
        moves = abs(float(np.median(seg[-third:]) - np.median(seg[:third])))
        if moves < STALL_FLAT * h_ref and seg.min() > lo_lvl and seg.max() < hi_lvl:
            a, b = float(t[sel][0]), float(t[sel][-1])
            if found and a <= found[-1][1]:
                found[-1] = (found[-1][0], b)
            else:
                found.append((a, b))
    return found
