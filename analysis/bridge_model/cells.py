"""The bridge-model cells (design, c* K, vibration Gamma): counts under the classifier, P(arch) with its
Clopper-Pearson interval, the pre-registered rule per factor and the plain sentence of what it does, and the
calibrated bridge (K = 1) at the paper's c*.
"""
from ..core import classify, paper
from ..core.stats import clopper_pearson, spread
from .load import DESIGNS, FAST_ARCH_S, FAST_EMPTY


# the pre-registered rule of results/bridge-model/README.md (2026-12-17), its per-seed part now the classifier's
MIN_SEEDS = classify.CELL_MIN_SEEDS            # a cell is judged with at least this many seeds ...
MIN_IRREGULAR = classify.CELL_MIN_IRREGULAR    # ... of which at least this many are irregular (classify.cell_shows_regime)
HYPOTHESES = {"wall bridges": [("SW", "SD"), ("VW", "VD")],
              "bridge range (constant volume)": [("VD", "SD"), ("VW", "SW")]}
#: the claims table's short name of each factor
FACTOR_IDS = {"wall bridges": "wall_bridges", "bridge range (constant volume)": "bridge_range",
              "perturbation (vibration)": "vibration"}
OUTCOME_ORDER = classify.OUTCOMES
SHAPE_ORDER = classify.SHAPES


def _count(rs, field, order):
    """{value: count} of rows' `field`, in `order`, only values that occur."""
    return {v: sum(1 for r in rs if r[field] == v) for v in order if any(r[field] == v for r in rs)}


def cell_key(design, x, gamma):
    """The cells' key "design|c*K|Gamma"."""
    return f"{design}|{x:g}|{gamma:g}"


def cell_table(rows):
    """Cells keyed "design|c*K|Gamma": counts of the classifier's outcomes and shapes, P(arch) with its
    Clopper-Pearson interval, t90/dry and T_d/dry over the records that did not arch, residue (% of m0) and wall
    share of the wall films, irregular and paper-like seeds, and the pre-registered regime test."""
    cells = {}
    for r in rows:
        if not r["design"].startswith("dry"):
            cells.setdefault((r["design"], r["cstarK"], r["vib_gamma"]), []).append(r)
    out = {}
    for (design, x, g), rs in sorted(cells.items()):
        n, k_arch = len(rs), sum(1 for r in rs if r["outcome"] == "arched")
        p, lo, hi = clopper_pearson(k_arch, n)
        flowed = [r for r in rs if r["outcome"] != "arched"]
        films = [r for r in rs if r["outcome"] == "wall film"]
        irr = [r for r in rs if r["irregular"]]
        n_irr, n_paper = len(irr), sum(1 for r in rs if r["paper_like"])
        out[cell_key(design, x, g)] = {
            "design": design, "cstarK": x, "vib_gamma": g, "n": n, "seeds": sorted(r["seed"] for r in rs),
            "outcomes": _count(rs, "outcome", OUTCOME_ORDER), "shapes": _count(flowed, "shape", SHAPE_ORDER),
            "stop_rule_outcomes": _count(rs, "stop_outcome", sorted({r["stop_outcome"] for r in rs})),
            "n_arched": k_arch, "p_arch": p, "p_arch_lo": lo, "p_arch_hi": hi,
            "t90_over_dry": spread([r["t90_over_dry"] for r in flowed]),
            "T_d_over_dry": spread([r["T_d_over_dry"] for r in flowed]),
            "residue_pct": spread([100 * r["residue"] for r in films]),
            "wall_share": spread([r["wall_share"] for r in films]),
            "n_irregular_seeds": n_irr, "n_irregular": n_irr, "n_paper_like": n_paper, "judged": n >= MIN_SEEDS,
            "irregular": classify.cell_shows_regime(n, n_irr),
            "irregular_regime": classify.cell_shows_regime(n, n_irr),
            "paper_like": classify.cell_shows_regime(n, n_paper),
            "irregular_t90_over_dry": spread([r["t90_over_dry"] for r in irr]),
            "irregular_shapes": _count(irr, "shape", SHAPE_ORDER),
            "by_shape": {sh: {"n": sum(r["shape"] == sh for r in flowed),
                              "t90_over_dry": spread([r["t90_over_dry"] for r in flowed if r["shape"] == sh]),
                              "T_d_over_dry": spread([r["T_d_over_dry"] for r in flowed if r["shape"] == sh])}
                         for sh in SHAPE_ORDER if any(r["shape"] == sh for r in flowed)},
            "all_fast": all(r["fast_outcome"] for r in rs), "n_not_fast": sum(not r["fast_outcome"] for r in rs),
            "cpu_s": spread([r.get("cpu_s") for r in rs])["median"], "cases": [r["case"] for r in rs]}
    return out


def band(cells, design, gamma=0.0):
    """c*K values of a design's band: where the arch fraction differs from a neighbour's, plus one
    value each side (sorted); [] with fewer than 3 values."""
    xs = sorted((c["cstarK"], c["p_arch"]) for c in cells.values() if c["design"] == design and c["vib_gamma"] == gamma)
    if len(xs) < 3:
        return [x for x, _ in xs]
    core = {i for i in range(len(xs)) for j in (i - 1, i + 1)
            if 0 <= j < len(xs) and (xs[j][1] != xs[i][1] or 0 < xs[i][1] < 1)}
    wide = {j for i in core for j in (i - 1, i, i + 1) if 0 <= j < len(xs)}
    return [xs[i][0] for i in sorted(wide)]


def _range(s, fmt="{:.1f}", unit=""):
    """'a-b' (or 'a') of a spread's min and max."""
    if not s or not s.get("n"):
        return "-"
    lo, hi = fmt.format(s["min"]), fmt.format(s["max"])
    return (lo if lo == hi else f"{lo}-{hi}") + unit


def _where(c):
    """'VW c*K 10.5' (with ' Gamma g' when vibrated)."""
    return f"{c['design']} c*K {c['cstarK']:g}" + (f" Gamma {c['vib_gamma']:g}" if c["vib_gamma"] else "")


def support_line(c, m):
    """How strong a supporting cell is: its irregular seeds, their shapes and t90 / dry, against the matched cell m."""
    shapes = ", ".join(f"{k} {v}" for k, v in c["irregular_shapes"].items())
    return (f"{_where(c)}: {c['n_irregular_seeds']} of {c['n']} seeds irregular ({shapes}; t90 "
            f"{_range(c['irregular_t90_over_dry'], '{:.2f}')} x dry), against {m['n_irregular_seeds']} of {m['n']} in "
            + (_where(m) if m["vib_gamma"] or not c["vib_gamma"] else f"{m['design']} without vibration"))


def verdict(cells, name, pairs):
    """One hypothesis under the pre-registered rule, its per-seed part the classifier's `irregular` (which never
    counts a tail or a wall film alone): supported / refuted / open, with the cells behind it.
    pairs: (design with it, design without it), or (design, Gamma with, design, Gamma without)."""
    supported, supported_cells, band_cells, evidence, unjudged_twins, both_irregular = [], [], [], [], [], []
    for pair in pairs:
        with_h, gamma_with, without, gamma_without = pair if len(pair) == 4 else (pair[0], 0.0, pair[1], 0.0)
        for x in band(cells, with_h, gamma_with):
            c, m = cells.get(cell_key(with_h, x, gamma_with)), cells.get(cell_key(without, x, gamma_without))
            band_cells.append(c)
            if c["irregular"] and m is not None and m["judged"] and not m["irregular"]:
                supported.append(f"{with_h} c*K {x:g}")
                supported_cells.append((c, m))
            if c["irregular"] and m is not None and m["judged"] and m["irregular"]:
                both_irregular.append(f"{_where(c)} irregular ({c['n_irregular_seeds']} of {c['n']}), and so is "
                                      f"{without} without it ({m['n_irregular_seeds']} of {m['n']}): no test of it")
            if c["irregular"] and (m is None or not m["judged"]):     # support waits on the matched cell
                unjudged_twins.append(f"{without} c*K {x:g} ({0 if m is None else m['n']}/{MIN_SEEDS} seeds, "
                                      f"the matched cell of irregular {with_h})")
            evidence.append(f"{with_h} c*K {x:g}: {c['n']} seed(s), {c['n_irregular_seeds']} irregular, "
                            f"outcomes {c['outcomes']}" + ("" if m is None else f"; {without}: {m['n']} seed(s), "
                                                          f"{m['n_irregular_seeds']} irregular"))
    judged = bool(band_cells) and all(c["judged"] for c in band_cells)
    v = "supported" if supported else "refuted" if judged and all(c["all_fast"] for c in band_cells) else "open"
    missing = [f"{c['design']} c*K {c['cstarK']:g} ({c['n']}/{MIN_SEEDS} seeds)" for c in band_cells if not c["judged"]]
    missing += [] if supported else unjudged_twins
    if v == "open":     # judged cells that neither support (too few irregular seeds) nor refute (a seed not fast)
        missing += both_irregular
        missing += [f"{_where(c)} undecided: {c['n_irregular_seeds']} of {c['n']} seeds irregular ({MIN_IRREGULAR} "
                    f"support), {c['n_not_fast']} neither arched within {FAST_ARCH_S:g} s nor emptied within "
                    f"{FAST_EMPTY:g}x dry (0 refute)" + ("" if not c["cpu_s"] else
                                                         f"; {MIN_SEEDS} more seeds: about {MIN_SEEDS * c['cpu_s'] / 3600:.1f} CPU-h")
                    for c in band_cells if c["judged"] and not c["irregular"] and not c["all_fast"]]
    if not band_cells:
        missing = [f"no {p[0]} records yet" for p in pairs]
    return {"hypothesis": name, "verdict": v, "supported_by": supported,
            "support": [support_line(c, m) for c, m in supported_cells],
            "supported_cells": [[c["design"], c["cstarK"], c["vib_gamma"]] for c, _ in supported_cells],
            "band_cells": len(band_cells), "judged": judged, "cells_short_of_seeds": missing, "evidence": evidence}


def _xs(cs):
    """'c*K 7.5, 10.5' of cells."""
    return "c*K " + ", ".join(f"{c['cstarK']:g}" for c in cs)


def factor_clauses(cells, with_h, without):
    """What design `with_h` shows that `without` (the same c* K, no vibration) does not, as clauses from the
    classifier's counts: wall film (residue % and wall share), tail, slowed body (t90 / dry), intermittent,
    S-shaped, and from which c* K every seed arches."""
    mine = [c for c in cells.values() if c["design"] == with_h and c["vib_gamma"] == 0]
    twin = lambda c: cells.get(cell_key(without, c["cstarK"], 0.0))
    out = []
    films = [c for c in mine if c["outcomes"].get("wall film")]
    if films:
        res = spread([v for c in films for v in (c["residue_pct"]["min"], c["residue_pct"]["max"]) if v is not None])
        share = spread([100 * v for c in films for v in (c["wall_share"]["min"], c["wall_share"]["max"]) if v is not None])
        k, n = sum(c["outcomes"]["wall film"] for c in films), sum(c["n"] for c in films)
        k0 = sum((twin(c) or {}).get("outcomes", {}).get("wall film", 0) for c in films)
        out.append(f"a wall film of {_range(res, '{:.0f}')} % of the mass"
                   + (f" ({_range(share, '{:.0f}')} % of it on the walls)"
                      if share["n"] else "") + f" at {_xs(films)} ({k} of {n} seeds; {without}: {k0})")
    for shape, what in (("tail", "a tail"), ("slowed body", "a slowed body"), ("intermittent", "intermittent stalls"),
                        ("S-shaped", "an S-shaped discharge")):
        hit = [c for c in mine if c["shapes"].get(shape)]
        if not hit:
            continue
        k, n = sum(c["shapes"][shape] for c in hit), sum(c["n"] for c in hit)
        k0 = sum((twin(c) or {}).get("shapes", {}).get(shape, 0) for c in hit)
        t90 = spread([v for c in hit for v in (c["by_shape"][shape]["t90_over_dry"]["min"],
                                               c["by_shape"][shape]["t90_over_dry"]["max"]) if v is not None])
        td = spread([v for c in hit for v in (c["by_shape"][shape]["T_d_over_dry"]["min"],
                                              c["by_shape"][shape]["T_d_over_dry"]["max"]) if v is not None])
        how = (f" (T_d {_range(td)}x dry with t90 {_range(t90)}x)" if shape == "tail" else
               f" (t90 {_range(t90)}x dry)" if shape == "slowed body" else "")
        out.append(f"{what}{how} at {_xs(hit)} ({k} of {n} seeds; {without}: {k0})")
    def first_all_arched(design):
        cs = sorted((c for c in cells.values() if c["design"] == design and c["vib_gamma"] == 0), key=lambda c: c["cstarK"])
        xs = [c["cstarK"] for i, c in enumerate(cs) if all(d["n_arched"] == d["n"] for d in cs[i:])]
        return xs[0] if xs else None
    a1, a0 = first_all_arched(with_h), first_all_arched(without)
    if a1 != a0:
        out.append(f"every seed arches from c*K {a1:g} on ({without}: " + ("never" if a0 is None else f"{a0:g}") + ")"
                   if a1 is not None else f"no c*K where every seed arches ({without}: from {a0:g})")
    return out


def factor_sentence(cells, name, pairs):
    """A plain sentence of what a factor does, from the classifier's counts, per pair of designs."""
    parts = []
    for with_h, without in pairs:
        clauses = factor_clauses(cells, with_h, without)
        parts.append(f"{with_h} against {without}: " + ("; ".join(clauses) if clauses else "no difference in outcome or shape"))
    return f"{name[0].upper()}{name[1:]}: " + "; ".join(parts) + "."


def _answer(verdict_word):
    return {"supported": "yes", "refuted": "no"}.get(verdict_word, "open")


def paper_like_answer(cells, pairs):
    """yes / no / open: does a design with the factor show the paper's irregular regime (paper_like in >= 3 of
    >= 5 seeds of a cell) where its matched design does not; open while a cell short of seeds has a paper-like
    seed and could still reach MIN_IRREGULAR; else no."""
    hits, short = [], []
    for pair in pairs:
        with_h, gw, without, g0 = pair if len(pair) == 4 else (pair[0], 0.0, pair[1], 0.0)
        for c in cells.values():
            if c["design"] != with_h or c["vib_gamma"] != gw:
                continue
            m = cells.get(cell_key(without, c["cstarK"], g0))
            if c["paper_like"] and m is not None and m["judged"] and not m["paper_like"]:
                hits.append(_where(c))
            if not c["judged"] and c["n_paper_like"] and c["n_paper_like"] + MIN_SEEDS - c["n"] >= MIN_IRREGULAR:
                short.append(_where(c))
    return ("yes" if hits else "open" if short else "no"), hits, short


def design_answers(cells, design, field="irregular"):
    """yes / no / open: does the design (no vibration) show the regime `field` (irregular or paper_like) in
    some judged cell (yes); open while a cell short of seeds has such a seed and could still reach
    MIN_IRREGULAR; else no. With the cells that do and the ones that still could."""
    count = "n_irregular_seeds" if field == "irregular" else "n_paper_like"
    cs = [c for c in cells.values() if c["design"] == design and c["vib_gamma"] == 0]
    hits = [c for c in cs if c[field]]
    could = [c for c in cs if not c["judged"] and c[count] and c[count] + MIN_SEEDS - c["n"] >= MIN_IRREGULAR]
    return ("yes" if hits else "open" if could else "no"), hits, could


#: the c* of the physical row (K = 1), the paper's Fig. 7 values and the stage-3 table's 0.5
PHYSICAL_CSTARS = (0.1, 0.25, 0.5, 1.0)


def physical_extremes(phys):
    """(slowest K = 1 record of any design that did not arch, as (T_d/dry, design, c*), or None; the paper's
    T/dry range (lo, hi) at c* < 1 (c* = 1 is its blockage) or None) of a physical_row dict."""
    k1 = [(e[d]["T_d_over_dry"]["max"], d, c) for c, e in phys.items() for d in DESIGNS
          if e.get(d) and e[d]["T_d_over_dry"]["n"]]
    paper_ = [e["paper_over_dry"] for c, e in phys.items() if e["paper_over_dry"] and float(c) < 1.0]
    return (max(k1) if k1 else None), ((min(paper_), max(paper_)) if paper_ else None)


def physical_row(rows):
    """The calibrated bridge (K = 1, no vibration) at the paper's c*, per design, beside the paper's
    emptying time T (Sect. 4) and its ratio to the dry T (0.88 s): {c*: {"paper_T_s", "paper_over_dry",
    design: {"n", "outcomes", "shapes", "T_d_s", "T_d_over_dry"} (spreads over the seeds)}}."""
    dry_T = paper.T_TOTAL_S[0.0]
    out = {}
    for c in PHYSICAL_CSTARS:
        T = paper.T_TOTAL_S.get(c)
        entry = {"paper_T_s": T, "paper_over_dry": None if T is None else T / dry_T}
        for d in DESIGNS:
            rs = [r for r in rows if r["design"] == d and r["K"] == 1.0 and r["vib_gamma"] == 0
                  and abs(r["cstar"] - c) < 1e-9]
            if rs:
                entry[d] = {"n": len(rs), "outcomes": _count(rs, "outcome", OUTCOME_ORDER),
                            "shapes": _count([r for r in rs if r["outcome"] != "arched"], "shape", SHAPE_ORDER),
                            "T_d_s": spread([r["T_d"] for r in rs]),
                            "T_d_over_dry": spread([r["T_d_over_dry"] for r in rs])}
        out[f"{c:g}"] = entry
    return out


def labels_old_new(cells, old_cells):
    """Per cell, the classifier's counts beside the old summary's (`old_cells`: its cells; None when it is
    not at hand): irregular seeds and outcomes, old and new."""
    old_cells = old_cells or {}
    out = []
    for key in sorted(set(cells) | set(old_cells), key=lambda k: (k.split("|")[0], float(k.split("|")[1]),
                                                                    float(k.split("|")[2]))):
        c, o = cells.get(key) or {}, old_cells.get(key) or {}
        design, x, g = key.split("|")
        out.append({"design": design, "cstarK": float(x), "vib_gamma": float(g), "n_new": c.get("n"),
                    "n_old": o.get("n"), "irregular_old": o.get("n_irregular_seeds"),
                    "irregular_new": c.get("n_irregular_seeds"), "paper_like_new": c.get("n_paper_like"),
                    "outcomes_old": o.get("outcomes") or {}, "outcomes_new": c.get("outcomes") or {},
                    "shapes_new": c.get("shapes") or {}})
    return out
