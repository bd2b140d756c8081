"""The campaign's next cases: band_plan places the seeds the pre-registered rule still needs, plan_table
writes them as a sweep table (yade_scripts/tables format).
"""
from pathlib import Path

from .cells import HYPOTHESES, MIN_SEEDS, band
from .load import DESIGNS, STUDY_STALL_S


LAW_OF = {"S": "scholtes", "V": "viscel-cap"}
WALLS_OF = {"D": "dry", "W": "wet"}
PLAN_T_MAX, PLAN_STALL_S = 40.0, STUDY_STALL_S       # the campaign's t_max and stop-rule window (s)


def band_plan(rows, cells, planned=()):
    """The cases the criteria still need, as (design, c*, K, seed): MIN_SEEDS seeds in every band
    cell of each hypothesis's design with it and in the matched cell without it (vibration: its own
    tables). A cell's new seeds take the (c*, K) of its records, else of the matched cell's; seeds are
    the lowest not yet used; case names in `planned` (other tables, not yet run) are left out."""
    need = set()
    for pairs in HYPOTHESES.values():
        for with_h, without in pairs:
            for x in band(cells, with_h):
                need |= {(with_h, x), (without, x)}
    out = []
    for design, x in sorted(need):
        here = [r for r in rows if r["design"] == design and r["cstarK"] == x and r["vib_gamma"] == 0.0]
        like = here or [r for r in rows if r["design"] in DESIGNS and r["cstarK"] == x and r["vib_gamma"] == 0.0]
        pairs = sorted((r["cstar"], r["K"]) for r in like)
        cstar, K = max(pairs, key=pairs.count)
        used, seed = {r["seed"] for r in here}, 0
        while len(used) < MIN_SEEDS:
            seed += 1
            if seed not in used:
                used.add(seed)
                if plan_case_name(design, cstar, K, seed) not in planned:
                    out.append((design, cstar, K, seed))
    return out


def plan_case_name(design, cstar, K, seed):
    """The campaign's case name, e.g. VW-K14-c0.75-s2."""
    return f"{design}-K{K:g}-c{cstar:.2f}-s{seed}"


def plan_table(plan, cost):
    """The sweep table (yade_scripts/tables format) of band_plan's cases, with a header saying where
    they come from and their CPU estimate (cost: the summary's cost per design)."""
    cpu = sum((cost.get(d) or {}).get("cpu_s", {}).get("median") or 0.0 for d, *_ in plan)
    lines = ["# Bridge-model study, stage 2: the band seeds the criteria still need (results/bridge-model/README.md),",
             "# placed from the records by `python -m analysis.bridge_model --plan` (band_plan): 5 seeds in every band",
             f"# cell and in its matched cell. {len(plan)} cases, about {cpu / 3600:.1f} CPU-h at each design's median cost.",
             "description          cstar  seed  law           walls  force_factor  t_max  stall_t"]
    for design, cstar, K, seed in plan:
        lines.append(f"{plan_case_name(design, cstar, K, seed):<20} {cstar:<6.2f} {seed:<5d} "
                     f"{repr(LAW_OF[design[0]]):<13} {repr(WALLS_OF[design[1]]):<6} {K:<13.1f} {PLAN_T_MAX:<6.1f} "
                     f"{PLAN_STALL_S:.1f}")
    return "\n".join(lines) + "\n", cpu


#: the stop-rule sample fixed before its runs: every VW c*K 7.5 and 10.5 seed and the late-arching SD band seeds,
#: rerun with a 5 s stall window; the stop-rule answer stays open until all of them are in
STOP_RULE_TABLE = Path(__file__).resolve().parents[2] / "yade_scripts" / "tables" / "bridge-model-10-stoprule-5s.table"
#: the default stall window's rule, written on 2026-12-25 when 7 of that table's 13 reruns were in: the study's 1 s
#: window stays the default when, read on their own trajectories (classify.replay_shorter_window), it changes no
#: decided label of the longer-window reruns; otherwise the campaigns' default becomes the longer window (5 s).
#: A twin difference between runs that part before any window acts is a realisation's spread, not the rule's.
DEFAULT_WINDOW_RULE = ("the rule, written on 2026-12-25 with 7 of the 13 planned reruns in: the 1 s window stays the "
                       "default when it changes no decided label of the longer-window reruns on their own trajectories")


def planned_cases(tables_dir, skip=None):
    """Case names of the campaign's tables (bridge-model-*.table) other than `skip`."""
    names = set()
    for t in sorted(Path(tables_dir).glob("bridge-model-*.table")):
        if skip is not None and t.resolve() == Path(skip).resolve():
            continue
        body = [ln.split()[0] for ln in t.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
        names |= set(body[1:])
    return names
