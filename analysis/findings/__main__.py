"""python -m analysis.findings: results/FINDINGS.md from the generated summaries (page.py).
Exit status: 0 written, 1 a summary is missing (nothing written), 2 bad arguments."""
import argparse
import sys
from pathlib import Path

from ..core.output import write_atomic
from . import page
from .page import SUMMARY, build


def write(results="results", out=None):
    """Build and atomically write the page; its path."""
    text, _ = build(results)
    return write_atomic(Path(out) if out else Path(results) / "FINDINGS.md", text)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m analysis.findings", description=page.__doc__.split("\n")[0])
    ap.add_argument("--results", default="results")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    if not Path(a.results).is_dir():
        print(f"analysis.findings: ERROR --results {a.results}: no such directory", file=sys.stderr)
        return 2
    if not (Path(a.results) / SUMMARY).is_file():
        print(f"analysis.findings: ERROR {Path(a.results) / SUMMARY}: missing (run `make figures`); nothing written",
              file=sys.stderr)
        return 1
    print(f"analysis.findings: wrote {write(a.results, a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
