"""python -m analysis.findings: results/FINDINGS.md from the generated summaries (page.py).
Exit status: 0 written, 1 a summary is missing (nothing written), 2 bad arguments."""
import sys
from pathlib import Path

from ..core import cli
from ..core.output import write_atomic
from . import page
from .page import SUMMARY, build


PROG = "python -m analysis.findings"


def write(results="results", out=None):
    """Build and atomically write the page; its path."""
    text, _ = build(results)
    return write_atomic(Path(out) if out else Path(results) / "FINDINGS.md", text)


def main(argv=None):
    ap = cli.parser(PROG, page.__doc__, figures=None)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    bad = cli.missing(a, folders=("results",))
    if bad:
        return cli.fail(PROG, bad)
    if not (Path(a.results) / SUMMARY).is_file():
        return cli.fail(PROG, [f"{Path(a.results) / SUMMARY}: missing (run `make figures`); nothing written"],
                        cli.EXIT_DATA)
    print(f"{PROG}: wrote {write(a.results, a.out)}")
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
