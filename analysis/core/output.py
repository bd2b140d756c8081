"""Writing outputs whole or not at all: a hidden temporary name beside the target, then a rename
(yade_scripts/case_io.write_atomic, the one implementation the scene scripts share)."""
import json
import math
from pathlib import Path

import numpy as np

from .records import case_io


def write_atomic(path, text):
    """Write `text` to `path` atomically (through .<name>.tmp); the parent folder is made. Returns path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return case_io.write_atomic(path, text, tmp=path.with_name(f".{path.name}.tmp"))


#: significant digits of every float a summary commits: the fits converge to about 1e-8 and summation
#: order (another machine, another BLAS) moves the 13th digit, so 6 digits are the same on every rerun
JSON_DIGITS = 6


def rounded(value, digits=JSON_DIGITS):
    """A copy of JSON-like data with every float rounded to `digits` significant digits."""
    if isinstance(value, dict):
        return {k: rounded(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [rounded(v, digits) for v in value]
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.{digits}g}")
    return value


def write_json(path, data, **kw):
    """Strict-key-order JSON (indent 1, a final newline), floats to JSON_DIGITS significant digits, written
    atomically; `kw` to json.dumps."""
    return write_atomic(path, json.dumps(rounded(data), indent=1, sort_keys=True, **kw) + "\n")


def clean(value):
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None, tuples to lists."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def read_cache(path):
    """The 'fits' of an existing summary, or None."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        fits = json.loads(path.read_text()).get("fits")
    except (json.JSONDecodeError, AttributeError, UnicodeDecodeError):
        return None
    return fits if isinstance(fits, dict) else None
