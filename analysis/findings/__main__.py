"""python -m analysis.findings [--results results] [--figures figures] [--readme README.md]: results/FINDINGS.md,
results/claims.csv, figures/fig_answer.png (figure.py) and the README's summary line from the claims table (claims.py, page.py). Exit status: 0 written, 1 a summary is missing (nothing written), 2 bad
arguments. Each file is written atomically."""
import sys
from pathlib import Path

from ..core import cli
from ..core.output import write_atomic
from . import claims as claims_mod, figure, page

PROG = "python -m analysis.findings"


def write(results="results", readme=None, out=None, figures=None):
    """Build the claims and write FINDINGS.md, claims.csv, the README's summary block (with `readme`) and
    fig_answer (with `figures`); the paths written."""
    findings, table, claims = page.build(results)
    targets = [(Path(out) if out else Path(results) / "FINDINGS.md", findings),
               (Path(results) / "claims.csv", table)]
    if readme:
        targets.append((Path(readme), page.with_readme_summary(Path(readme).read_text(), claims)))
    written = [write_atomic(path, text) for path, text in targets]
    if figures:
        written += figure.draw(claims_mod.load_bridge(results), figures)
    return written


def main(argv=None):
    ap = cli.parser(PROG, page.__doc__)
    ap.add_argument("--out", default=None, help="FINDINGS path (default <results>/FINDINGS.md)")
    ap.add_argument("--readme", default=None, help="README whose summary block to regenerate")
    a = ap.parse_args(argv)
    bad = cli.missing(a, folders=("results",))
    if bad:
        return cli.fail(PROG, bad)
    try:
        written = write(a.results, a.readme, a.out, a.figures)
    except FileNotFoundError as err:
        return cli.fail(PROG, [f"{err}; nothing written"], cli.EXIT_DATA)
    print(f"{PROG}: wrote {', '.join(map(str, written))}")
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
