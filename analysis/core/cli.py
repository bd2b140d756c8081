"""The command line every study entry shares: one parser shape (--results, --figures), one way to
name a bad argument (exit status 2) or a data problem (exit status 1), each message prefixed by
the program's name."""
import argparse
import sys
from pathlib import Path

EXIT_OK = 0
EXIT_DATA = 1      # a data problem: refused or missing records, a missing summary, no fits
EXIT_USAGE = 2     # a bad argument: a folder or file that does not exist


def parser(prog, doc, results="results", figures="figures"):
    """The argparse parser of a study: `prog`, the first line of `doc` as its description, and
    --results / --figures with these defaults (None: the study has no such option)."""
    p = argparse.ArgumentParser(prog=prog, description=(doc or "").strip().split("\n")[0])
    if results is not None:
        p.add_argument("--results", default=results, help="folder of the summaries and reports")
    if figures is not None:
        p.add_argument("--figures", default=figures, help="folder of the figures")
    return p


def missing(args, folders=(), files=()):
    """'--name value: no such folder' / '...: no such file' for each option named in `folders` /
    `files` whose value is given and is not a folder / a file (option names with '_')."""
    out = []
    for names, test, what in ((folders, Path.is_dir, "folder"), (files, Path.is_file, "file")):
        for name in names:
            value = getattr(args, name)
            if value is not None and not test(Path(value)):
                out.append(f"--{name.replace('_', '-')} {value}: no such {what}")
    return out


def complain(prog, messages, level="ERROR", tail=None):
    """Print every message as 'prog: LEVEL message' (and `tail` last) to stderr."""
    for message in messages:
        print(f"{prog}: {level} {message}", file=sys.stderr)
    if tail:
        print(f"{prog}: {tail}", file=sys.stderr)


def fail(prog, messages, code=EXIT_USAGE, tail=None):
    """complain() about `messages` as errors; return the exit status `code`."""
    complain(prog, messages, "ERROR", tail)
    return code
