"""The sweep table of sweep.py: the yade-batch format ('#' comments, a `description` column plus silo.py options,
'=' repeats the cell above) read into cases, each checked against silo.py's own OPTIONS and resolved to its inputs.
The errors the runner refuses a sweep with (one line, before any case runs) are defined here.
"""
import ast
import collections
import contextlib
import importlib.util
import io
import json
import os
from pathlib import Path

import case_io


HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SILO = HERE / "silo.py"
RESERVED = {"out": "the runner gives --out DIR/<description>",
            "threads": "the runner runs every case single-threaded (yade -j1)",
            "force": "give the runner's --force instead"}
Case = collections.namedtuple("Case", "line desc argv inputs")


class UsageError(ValueError):
    """A table, record folder or cluster the runner refuses before any case runs (exit status 2)."""
    status = 2


class EnvironmentProblem(Exception):
    """An --out that cannot be written (read-only, full): one line, exit status 1."""


# ----------------------------------------------------------------------------- the table
def _silo_module(silo=SILO):
    """A private copy of silo.py imported in plain Python (its YADE imports are lazy)."""
    spec = importlib.util.spec_from_file_location("_silo_for_sweep", silo)
    module = importlib.util.module_from_spec(spec)   # a private copy: patching it touches nothing else
    spec.loader.exec_module(module)
    return module


def silo_options(silo=SILO):
    """{'--option': 'flag' | 'value'} of silo.py's command line: its OPTIONS table (the one
    option set of a case, shared with yade-batch tables) and the --out / --force options."""
    opts = {"--" + name.replace("_", "-"): "value" for name, *_ in _silo_module(silo).OPTIONS}
    opts.update({"--out": "value", "--force": "flag"})
    return opts


def read_table(path, options):
    """[(line, description, silo argv)] from a sweep table; UsageError names column/row/value."""
    path = Path(path)

    def check_header(hline, header):
        if "description" not in header or len(set(header)) != len(header):
            raise UsageError(f"{path}:{hline}: the header needs one 'description' column and unique names, "
                             f"got {header}")
        for col in header:
            if col in RESERVED:
                raise UsageError(f"{path}:{hline}: column {col!r} is not allowed: {RESERVED[col]}")
            if col != "description" and "--" + col.replace("_", "-") not in options:
                allowed = sorted(o[2:].replace("-", "_") for o in options if o[2:] not in RESERVED)
                raise UsageError(f"{path}:{hline}: column {col!r} is not a silo.py option "
                                 f"(allowed: {', '.join(allowed)})")
    try:
        _, header, rows = case_io.read_rows(path, check_header)
    except case_io.TableError as err:
        raise UsageError(str(err)) from None
    cases = []
    for line, row in rows:
        desc = row["description"]
        if desc.startswith(".") or "/" in desc or desc == "logs" or desc == "=":
            raise UsageError(f"{path}:{line}: description {desc!r} is not a usable folder name")
        if desc in (c[1] for c in cases):
            raise UsageError(f"{path}:{line}: description {desc!r} is given twice")
        argv = []
        for col in header:
            if col == "description":
                continue
            opt, cell = "--" + col.replace("_", "-"), row[col]
            try:
                value = ast.literal_eval(cell)
            except (ValueError, SyntaxError):
                raise UsageError(f"{path}:{line}: case {desc!r} column {col!r}: {cell!r} is neither a number "
                                 f"nor a quoted string (write '{cell}')") from None
            if options[opt] == "flag":
                if not isinstance(value, bool):
                    raise UsageError(f"{path}:{line}: case {desc!r} column {col!r}: {cell!r} must be True or False")
                argv += [opt] if value else []
            elif isinstance(value, (int, float, str)) and not isinstance(value, bool):
                argv += [opt, str(value)]
            else:
                raise UsageError(f"{path}:{line}: case {desc!r} column {col!r}: {cell!r} must be a number or a string")
        cases.append((line, desc, argv))
    if not cases:
        raise UsageError(f"{path}: no case under the header")
    return cases


def with_inputs(path, cases, silo=SILO):
    """Cases with the inputs dict silo.py would record, from silo.py's own parser, validate()
    and run_inputs() in plain Python (validate imports yade only for its last checks)."""
    module = _silo_module(silo)
    validate, module.validate = module.validate, lambda opts, out=True: None
    out = []
    for line, desc, argv in cases:
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                opts = module.parse_options(["--out", os.devnull, *argv])
            validate(opts, out=False)
        except SystemExit:
            msg = (err.getvalue().strip().splitlines() or ["rejected by silo.py"])[-1].split("error: ", 1)[-1]
            raise UsageError(f"{path}:{line}: case {desc!r}: {msg}") from None
        except ValueError as exc:
            raise UsageError(f"{path}:{line}: case {desc!r}: {exc}") from None
        except ImportError as exc:
            if exc.name != "yade":
                raise
        out.append(Case(line, desc, argv, json.loads(json.dumps(module.run_inputs(opts)))))
    return out


def load(path, silo=SILO):
    """The validated cases of a table (UsageError otherwise)."""
    return with_inputs(path, read_table(path, silo_options(silo)), silo)
