"""Alpha against bridge strength per design (fracosc.fit on the paper's observable): per cell with its
95 % interval and the fit's rmse in % of h_bed; alpha announces blockage only with a fall towards blockage
and fits that describe the records (rmse <= DESCRIBES_RMSE x h_bed).
"""
import numpy as np
import scipy.stats

from ..alpha import fitting, observables
from ..core.stats import spread
from .cells import _range


#: eq. (8) describes a record when its fit's rmse is at most this fraction of h_bed
DESCRIBES_RMSE = 0.03
#: the designs whose alpha is fitted (results/bridge-model/README.md, "Alpha on the new designs"), each with
#: its family's dry controls; SD's alpha is the transition study's
ALPHA_DESIGNS = {"SW": "dry-S", "VD": "dry-V", "VW": "dry-V"}
ALPHA_P = observables.ALPHA_LEVEL     # the rank correlation's two-sided level
FLOWED = ("empty", "wall film")       # the outcomes whose fit is over the whole discharge


def alpha_cases(rows):
    """Cases the alpha study fits: every unvibrated record of ALPHA_DESIGNS and their dry controls."""
    families = set(ALPHA_DESIGNS) | set(ALPHA_DESIGNS.values())
    return sorted(r["case"] for r in rows if r["design"] in families and r["vib_gamma"] == 0.0)


def _paper_fit(fits, case):
    return ((fits.get(case) or {}).get("fits") or {}).get(observables.PAPER_OBSERVABLE, {}).get("whole", {})


def rmse_over_h_bed(fits, row):
    """rmse (m) of the paper-observable fit over the record's bed height h_bed (m); None without either."""
    f = _paper_fit(fits, row["case"])
    return f["rmse"] / row["h_bed_m"] if f.get("rmse") is not None and row.get("h_bed_m") else None


#: the DEM's own outcome of a record, in the order of fracosc's classes it should match
DEM_OUTCOMES = {"flowed": "mass flow", "irregular": "irregular flow", "arched": "blocked"}


def dem_outcome(row):
    """The DEM's outcome of a record under the classifier: arched, irregular, or flowed (anything else)."""
    return "arched" if row["outcome"] == "arched" else "irregular" if row["irregular"] else "flowed"


def _spearman(pairs):
    """(rho, p, n) of Spearman's rank correlation over (c*K, alpha) pairs; rho, p None when undefined."""
    xs, ys = [x for x, _ in pairs], [round(float(a), observables.RANK_DECIMALS) for _, a in pairs]
    if len(xs) < 3 or np.ptp(xs) == 0 or np.ptp(ys) == 0:
        return {"rho": None, "p": None, "n": len(xs)}
    res = scipy.stats.spearmanr(xs, ys)
    return {"rho": float(res[0]), "p": float(res[1]), "n": len(xs)}


def alpha_block(rows, fits, fracosc=None):
    """Per design of ALPHA_DESIGNS, on the paper's observable (mass, whole record): alpha against c* K per cell
    with the 95 % profile interval and the fit's rmse in % of h_bed; whether eq. (8) describes each record
    (rmse <= DESCRIBES_RMSE x h_bed); the rank correlation of alpha with c* K over the records that did not arch
    and their dry controls, over all of them and over the described ones. Alpha announces blockage only with
    a fall towards blockage (rho < 0 at p < ALPHA_P) over fits that describe their records; where eq. (8) does
    not describe a record, its alpha is no reading. fracosc's own verdict (the fit's `success`: a reading) is
    counted beside it."""
    out = {}
    for design, dry in ALPHA_DESIGNS.items():
        sel = [r for r in rows if r["design"] in (design, dry) and r["vib_gamma"] == 0.0 and r["case"] in fits]
        have = [r for r in sel if _paper_fit(fits, r["case"]).get("alpha") is not None]
        # a fit made partial to the stop rule's arch is not over the whole discharge of a classifier wall film
        partial = [r for r in have if r["outcome"] in FLOWED and _paper_fit(fits, r["case"]).get("partial")]
        flowed = [r for r in have if r["outcome"] in FLOWED and r not in partial]
        rm = {r["case"]: rmse_over_h_bed(fits, r) for r in have}
        described = [r for r in flowed if rm[r["case"]] is not None and rm[r["case"]] <= DESCRIBES_RMSE]
        missed = [r for r in flowed if r not in described]
        alpha = lambda r: _paper_fit(fits, r["case"])["alpha"]
        all_rank = _spearman([(r["cstarK"], alpha(r)) for r in flowed])
        rank = _spearman([(r["cstarK"], alpha(r)) for r in described])
        falls = None if rank["rho"] is None and len({r["cstarK"] for r in described}) < 2 else bool(
            rank["rho"] is not None and rank["rho"] < 0 and rank["p"] < ALPHA_P)
        cells = []
        for x in sorted({r["cstarK"] for r in sel}):
            rs = [r for r in sel if r["cstarK"] == x]
            fl = [r for r in rs if r in flowed]
            iv = [(_paper_fit(fits, r["case"]).get("intervals") or {}).get("alpha") or {} for r in fl]
            regimes = [fitting.classify(fracosc, alpha(r)) for r in fl] if fracosc is not None else []
            cells.append({"cstarK": x, "n": len(rs), "n_flowed": len(fl), "n_arched": sum(r["outcome"] == "arched" for r in rs),
                          "n_irregular": sum(bool(r["irregular"]) for r in fl),
                          "alpha": spread([alpha(r) for r in fl]),
                          "alpha_lo2": min([v["lo2"] for v in iv if v.get("lo2") is not None], default=None),
                          "alpha_hi2": max([v["hi2"] for v in iv if v.get("hi2") is not None], default=None),
                          "rmse_pct_h_bed": spread([100 * rm[r["case"]] for r in fl if rm[r["case"]] is not None]),
                          "n_described": sum(r in described for r in fl),
                          "n_reading": sum(bool(_paper_fit(fits, r["case"]).get("success")) for r in fl),
                          "n_at_bound": sum(bool(_paper_fit(fits, r["case"]).get("alpha_at_bound")) for r in fl),
                          "regimes": {g: regimes.count(g) for g in sorted(set(regimes))}})
        vs_dem = {}
        if fracosc is not None:
            for r in have:
                row = vs_dem.setdefault(dem_outcome(r), {})
                g = fitting.classify(fracosc, alpha(r))
                row[g] = row.get(g, 0) + 1
        out[design] = {"dry": dry, "n_fitted": len(have), "n_flowed": len(flowed), "n_described": len(described),
                       "partial_left_out": [r["case"] for r in partial],
                       "described_cstarK": sorted({r["cstarK"] for r in described}),
                       "not_described_cstarK": sorted({r["cstarK"] for r in missed}),
                       "not_described_rmse_pct": spread([100 * rm[r["case"]] for r in missed if rm[r["case"]] is not None]),
                       "not_described_alpha": spread([alpha(r) for r in missed]),
                       "described_rmse_pct": spread([100 * rm[r["case"]] for r in described]),
                       "described_alpha": spread([alpha(r) for r in described]),
                       "rank_alpha_cK": rank, "rank_alpha_cK_all_flowed": all_rank,
                       "falls_towards_blockage": falls, "announces_blockage": "yes" if falls else "no",
                       "n_reading": sum(bool(_paper_fit(fits, r["case"]).get("success")) for r in have),
                       "cells": cells, "vs_dem": vs_dem}
    return out


def alpha_sentence(block):
    """One clause per design: alpha where eq. (8) describes the records, where it does not, and the answer."""
    parts = []
    for d, b in block.items():
        r = b["rank_alpha_cK"]
        rho = "" if r["rho"] is None else f", rho {r['rho']:+.2f}, p {r['p']:.2g}"
        xs, miss = b["described_cstarK"], b["not_described_cstarK"]
        text = (f"{d}: eq. (8) describes {b['n_described']} of {b['n_flowed']} (rmse {_range(b['described_rmse_pct'])} % "
                f"of h_bed, c*K {xs[0]:g}-{xs[-1]:g}; alpha {_range(b['described_alpha'], '{:.2f}')}{rho})" if xs else
                f"{d}: eq. (8) describes none of its {b['n_flowed']} records")
        if miss:
            text += (f", misses {b['n_flowed'] - b['n_described']} by {_range(b['not_described_rmse_pct'])} % at c*K "
                     f"{', '.join(f'{x:g}' for x in miss)} (alpha {_range(b['not_described_alpha'], '{:.2f}')}: no reading)")
        parts.append(text + f"; announces blockage: {b['announces_blockage']}")
    return ("Over the records that did not arch: " + "; ".join(parts) + ".") if parts else ""
