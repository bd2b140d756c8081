"""The perturbation (vibration) question: the verdict of the seeds fixed in advance (1-5), the exploratory
extension (seeds 6-10) labelled as decided after seeing them, and the difference in proportions with an exact
interval.
"""
import math

import scipy.stats

from ..core.stats import LEVEL, clopper_pearson
from .cells import _answer, cell_key, cell_table, verdict


#: the perturbation's verdict rests on these seeds, fixed in advance (README, plan 4); seeds 6-10 of SD
#: c*K 11.25 Gamma 0.2 were added on 2026-12-22, after seeds 1-5 had given their result: an exploratory extension
PRE_REGISTERED_SEEDS = (1, 2, 3, 4, 5)
EXTENSION_NOTE = "decided after seeing seeds 1-5; table written 2026-12-22"


def diff_interval(k1, n1, k0, n0, level=LEVEL):
    """Difference in proportions k1/n1 - k0/n0 with an exact conservative interval: the two Clopper-Pearson
    intervals at level sqrt(level) combined as [lo1 - hi0, hi1 - lo0] (independent samples: both cover with
    probability >= level). (difference, lo, hi)."""
    one = math.sqrt(level)
    p1, lo1, hi1 = clopper_pearson(k1, n1, one)
    p0, lo0, hi0 = clopper_pearson(k0, n0, one)
    if p1 is None or p0 is None:
        return None, None, None
    return p1 - p0, lo1 - hi0, hi1 - lo0


def _subset_cell(rows, design, x, gamma, seeds=None):
    """The cell table entry of one cell, restricted to `seeds` (None: all)."""
    rs = [r for r in rows if (r["design"], r["cstarK"], r["vib_gamma"]) == (design, x, gamma)
          and (seeds is None or r["seed"] in seeds)]
    return cell_table(rs).get(cell_key(design, x, gamma))


def vibration_comparison(rows, cells):
    """Each vibrated cell beside the same cell without vibration: irregular seeds of each on the pre-registered
    seeds (1-5) and on all seeds, the difference in proportions with diff_interval's exact 95 % interval, and the
    two-sided Fisher exact p. Reported beside the verdict, not a criterion; seeds beyond 1-5 are the exploratory
    extension (EXTENSION_NOTE)."""
    out = []
    for c in cells.values():
        if c["vib_gamma"] <= 0 or cell_key(c["design"], c["cstarK"], 0.0) not in cells:
            continue
        for which, seeds in (("seeds 1-5", PRE_REGISTERED_SEEDS), ("all seeds", None)):
            v = _subset_cell(rows, c["design"], c["cstarK"], c["vib_gamma"], seeds)
            m = _subset_cell(rows, c["design"], c["cstarK"], 0.0, seeds)
            if v is None or m is None or (seeds is None and v["seeds"] == list(PRE_REGISTERED_SEEDS)
                                          and m["seeds"] == list(PRE_REGISTERED_SEEDS)):
                continue
            k1, n1, k0, n0 = v["n_irregular_seeds"], v["n"], m["n_irregular_seeds"], m["n"]
            d, lo, hi = diff_interval(k1, n1, k0, n0)
            out.append({"design": c["design"], "cstarK": c["cstarK"], "vib_gamma": c["vib_gamma"], "seeds": which,
                        "seeds_with": v["seeds"], "seeds_without": m["seeds"],
                        "exploratory": seeds is None and (v["seeds"] != list(PRE_REGISTERED_SEEDS)
                                                          or m["seeds"] != list(PRE_REGISTERED_SEEDS)),
                        "irregular_with": k1, "n_with": n1, "irregular_without": k0, "n_without": n0,
                        "paper_like_with": v["n_paper_like"], "paper_like_without": m["n_paper_like"],
                        "difference": d, "difference_lo": lo, "difference_hi": hi,
                        "fisher_p": float(scipy.stats.fisher_exact([[k1, n1 - k1], [k0, n0 - k0]])[1])})
    return out


def pre_registered_cells(rows, cells):
    """Each vibrated cell and its matched cell without vibration, on the seeds fixed in advance (1-5) only."""
    pre = {}
    for c in cells.values():
        if c["vib_gamma"] > 0:
            for g in (c["vib_gamma"], 0.0):
                sub = _subset_cell(rows, c["design"], c["cstarK"], g, PRE_REGISTERED_SEEDS)
                if sub is not None:
                    pre[cell_key(c["design"], c["cstarK"], g)] = sub
    return pre


def perturbation_verdict(pre):
    """The perturbation's verdict from the seeds fixed in advance: the pre-registered rule on seeds 1-5 of each
    vibrated cell against seeds 1-5 of its matched cell without vibration (pre_registered_cells). Seeds 6-10
    do not enter it."""
    vib = sorted({(c["design"], c["vib_gamma"]) for c in pre.values() if c["vib_gamma"] > 0})
    if not vib:
        return {"hypothesis": "perturbation (vibration)", "verdict": "open", "supported_by": [], "support": [],
                "supported_cells": [], "band_cells": 0, "judged": False,
                "cells_short_of_seeds": ["no vibrated case yet"], "evidence": [], "seeds": list(PRE_REGISTERED_SEEDS)}
    v = verdict(pre, "perturbation (vibration)", [(d, g, d, 0.0) for d, g in vib])
    return v | {"seeds": list(PRE_REGISTERED_SEEDS)}


def _pp(x):
    return "-" if x is None else f"{100 * x:+.0f}"


def perturbation_claim(v, comparison):
    """The perturbation's answer (the pre-registered seeds 1-5) and its sentence, the extension labelled."""
    pre = [x for x in comparison if not x["exploratory"]]
    ext = [x for x in comparison if x["exploratory"]]
    one = lambda x: (f"{x['design']} c*K {x['cstarK']:g} Gamma {x['vib_gamma']:g}: {x['irregular_with']} of {x['n_with']} "
                     f"irregular against {x['irregular_without']} of {x['n_without']} without (difference "
                     f"{_pp(x['difference'])} % [{_pp(x['difference_lo'])}, {_pp(x['difference_hi'])}])")
    sentence = (f"On the seeds fixed in advance (1-5): " + "; ".join(one(x) for x in pre) + f", so the pre-registered "
                f"rule says {v['verdict']}" + (f"; exploratory ({EXTENSION_NOTE}): " + "; ".join(one(x) for x in ext)
                                              if ext else "") + ".")
    return {"answer": _answer(v["verdict"]), "verdict": v["verdict"], "sentence": sentence}
