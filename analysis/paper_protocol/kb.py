"""K_b, the paper's calibration (results/paper-protocol/README.md, fixed before the runs): the smallest K of
K_GRID at which c* = 1 arches in at least ARCH_SEEDS of SEEDS seeds, "arches" being the outcome "arched" of
the one classifier (analysis.core.classify). The search:

1. coarse pass: seed 1 at every K of K_GRID (yade_scripts/tables/paper-protocol-1-kb-coarse.table);
2. SEEDS seeds at the first K whose seed 1 arched and at the K below it;
3. K_b is the smaller of the two with at least ARCH_SEEDS arched. Neither: SEEDS seeds at the next K up, and so
   on until one has them or the grid ends (then K_b is not in the grid). Step 3's continuation upward was written
   on 2026-12-25, before any of step 2's runs.

Stage 1 then runs the design VW at K_b: c* in STAGE1_CSTAR, SEEDS seeds each, t_max T_MAX_S, stall window
STALL_S (the coarse pass's window, so its c* = 1 records are stage 1's).
"""
from pathlib import Path

from ..bridge_model.load import force_factor
from ..core import classify, records

K_GRID = (4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0)
SEEDS = 5
ARCH_SEEDS = 4
STAGE1_CSTAR = (0.0, 0.1, 0.25, 0.5, 1.0)
T_MAX_S, STALL_S = 60.0, 5.0
DESIGN = "VW"                      # constant-volume bridges (viscel-cap) with wall bridges


def case_name(cstar, K, seed):
    """The protocol's case name: PP-VW-K12-c1.00-s3; the dry control (c* = 0) PP-VW-dry-s3."""
    return f"PP-{DESIGN}-dry-s{seed}" if cstar == 0 else f"PP-{DESIGN}-K{K:g}-c{cstar:.2f}-s{seed}"


def read_labels(folder, dry):
    """{(c*, K, seed): Label} of the protocol's records under `folder` (the classifier against `dry`, the
    design's DryReference); K is None for c* = 0."""
    recs, _ = records.read_all(folder)
    return {(r.cstar, force_factor(r.meta) if r.cstar > 0 else None, r.seed): classify.classify(r, dry) for r in recs}


def kb_state(labels):
    """Where the K_b search stands: {"coarse": [(K, outcome)] of seed 1 at c* = 1 in K order, "first_arched":
    K or None, "confirm": {K: (arched, of n)} of the K asked for with SEEDS seeds, "K_b": K or None, "done":
    the search has its answer (K_b, or the grid exhausted), "next": the (K, seed) still to run at c* = 1}."""
    at = {(K, s): lab for (c, K, s), lab in labels.items() if c == 1.0}
    coarse = [(K, at[K, 1].outcome) for K in K_GRID if (K, 1) in at]
    first = next((K for K, outcome in coarse if outcome == "arched"), None)
    state = {"coarse": coarse, "first_arched": first, "confirm": {}, "K_b": None, "done": False, "next": []}
    if first is None:
        state["next"] = [(K, 1) for K in K_GRID if (K, 1) not in at]
        state["done"] = not state["next"]              # the grid ran out without an arch
        return state
    k = K_GRID.index(first)
    rungs = [K_GRID[k - 1:k + 1] if k > 0 else K_GRID[k:k + 1]] + [(K,) for K in K_GRID[k + 1:]]
    for rung in rungs:                                 # (the K below, the first K), then one K at a time upwards
        for K in rung:
            runs = [at[K, s] for s in range(1, SEEDS + 1) if (K, s) in at]
            state["confirm"][K] = (sum(lab.outcome == "arched" for lab in runs), len(runs))
            state["next"] += [(K, s) for s in range(1, SEEDS + 1) if (K, s) not in at]
        if state["next"]:
            return state
        passing = [K for K in rung if state["confirm"][K][0] >= ARCH_SEEDS]
        if passing:
            state["K_b"], state["done"] = min(passing), True
            return state
    state["done"] = True                               # the grid ran out: K_b is beyond it
    return state


def table(cases, header):
    """A sweep table (yade_scripts/tables format) of (c*, K, seed) cases with comment lines `header`."""
    lines = [f"# {h}" for h in header] + [
        "description            cstar  seed  law           walls  force_factor  t_max  stall_t"]
    for cstar, K, seed in cases:
        wet = cstar > 0
        lines.append(f"{case_name(cstar, K, seed):<22} {cstar:<6.2f} {seed:<5d} {repr('viscel-cap'):<13} "
                     f"{repr('wet' if wet else 'dry'):<6} {K if wet else 1.0:<13.1f} {T_MAX_S:<6.1f} {STALL_S:.1f}")
    return "\n".join(lines) + "\n"


def next_table(state):
    """(file name, text) of the sweep table of the cases the search or stage 1 asks for next, or None."""
    if state["K_b"] is not None:
        Kb = state["K_b"]
        cases = [(c, Kb, s) for c in STAGE1_CSTAR for s in range(1, SEEDS + 1)]
        return "paper-protocol-1-stage1.table", table(cases, [
            f"Paper-protocol study, stage 1 (results/paper-protocol/README.md): the design VW at K_b = {Kb:g}, c* in",
            f"{', '.join(f'{c:g}' for c in STAGE1_CSTAR)}, {SEEDS} seeds each, t_max {T_MAX_S:g} s, stall window "
            f"{STALL_S:g} s; the c* = 1 cases are the K_b search's. Made from the records",
            "by `python -m analysis.paper_protocol --plan` (analysis/paper_protocol/kb.py).",
            ".venv/bin/python yade_scripts/sweep.py run yade_scripts/tables/paper-protocol-1-stage1.table "
            "--out results/paper-protocol"])
    if not state["next"] or state["first_arched"] is None:
        return None
    cases = [(1.0, K, s) for K, s in state["next"]]
    rungs = sorted({K for K, _ in state["next"]})
    return "paper-protocol-1b-kb-seeds.table", table(cases, [
        f"Paper-protocol study, stage 1b: {SEEDS} seeds at c* = 1 for the K_b search (analysis/paper_protocol/kb.py): "
        f"K {', '.join(f'{K:g}' for K in rungs)}",
        f"(the first K whose seed 1 arched in the coarse pass is {state['first_arched']:g}). Made from the records by",
        "`python -m analysis.paper_protocol --plan`.",
        ".venv/bin/python yade_scripts/sweep.py run yade_scripts/tables/paper-protocol-1b-kb-seeds.table "
        "--out results/paper-protocol"])


def sentence(state):
    """The search's state in one sentence."""
    runs = ", ".join(f"K {K:g} {o}" for K, o in state["coarse"])
    conf = "; ".join(f"K {K:g}: {a} of {n} arched" for K, (a, n) in sorted(state["confirm"].items()) if n)
    if state["K_b"] is not None:
        end = f"K_b = {state['K_b']:g}"
    elif state["done"]:
        end = f"no K up to {K_GRID[-1]:g} arches in {ARCH_SEEDS} of {SEEDS} seeds: K_b is beyond the grid"
    else:
        end = f"K_b open ({len(state['next'])} runs at c* = 1 still to make)"
    return f"coarse pass (seed 1 at c* = 1): {runs or 'none yet'}" + (f"; {conf}" if conf else "") + f"; {end}"
