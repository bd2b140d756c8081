"""python -m analysis.paper_protocol --plan: where the K_b search of the paper's protocol stands (its records
under the classifier, kb.py) and, with --plan, the sweep table of the cases it asks for next (the 5 seeds of
the K_b search, or stage 1 at K_b) in --tables."""
import json
import sys
from pathlib import Path

from ..core import classify, cli
from ..core.output import write_atomic
from . import kb

PROG = "python -m analysis.paper_protocol"


def main(argv=None):
    p = cli.parser(PROG, __doc__, figures=None)
    p.add_argument("--records", default="results/paper-protocol", help="the protocol's records")
    p.add_argument("--plan", action="store_true", help="write the next cases' sweep table into --tables")
    p.add_argument("--tables", default="yade_scripts/tables", help="folder of the sweep tables")
    p.add_argument("--force", action="store_true", help="with --plan: replace an existing table")
    a = p.parse_args(argv)
    summary = Path(a.results) / "bridge_model_summary.json"
    bad = cli.missing(a, folders=("records", "tables")) + ([] if summary.is_file() else
                                                           [f"{summary}: missing (run `make figures`)"])
    if bad:
        return cli.fail(PROG, bad)
    dry = classify.DryReference(**{k: tuple(v) if isinstance(v, list) else v for k, v in
                                   json.loads(summary.read_text())["dry_classifier"]["dry-V"].items()})
    state = kb.kb_state(kb.read_labels(a.records, dry))
    print(f"{PROG}: {kb.sentence(state)}")
    if not a.plan:
        return cli.EXIT_OK
    nxt = kb.next_table(state)
    if nxt is None:
        print(f"{PROG}: no table to write (" + ("the coarse pass is still running" if state["next"] else
                                               "the search has its answer") + ")")
        return cli.EXIT_OK
    path = Path(a.tables) / nxt[0]
    if path.exists() and path.read_text() != nxt[1] and not a.force:
        return cli.fail(PROG, [f"{path}: exists with other cases (--force replaces it)"])
    write_atomic(path, nxt[1])
    n = sum(1 for line in nxt[1].splitlines() if line and not line.startswith("#")) - 1     # less the header
    print(f"{PROG}: wrote {path} ({n} cases)")
    return cli.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
