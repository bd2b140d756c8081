"""Statistics over seeds: binomial rates with exact intervals, medians with spreads."""
import numpy as np
import scipy.stats

LEVEL = 0.95                 # confidence level of the Clopper-Pearson intervals


def clopper_pearson(k, n, level=LEVEL):
    """(estimate k/n, lower, upper) with the exact Clopper-Pearson interval; (None,)*3 when n = 0."""
    if n <= 0:
        return None, None, None
    ci = scipy.stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="exact")
    return k / n, float(ci.low), float(ci.high)


def rate_dict(k, n, what):
    """{'k', 'n', 'p', 'lo', 'hi', 'text'}; p is None with text 'undefined (...)' when n = 0."""
    p, lo, hi = clopper_pearson(k, n)
    text = (f"undefined (no {what})" if p is None else
            f"{k}/{n} = {p:.2f} [{lo:.2f}, {hi:.2f}]")
    return {"k": int(k), "n": int(n), "p": p, "lo": lo, "hi": hi, "text": text}


def spread(values):
    """{'n', 'median', 'min', 'max', 'q25', 'q75'} of a list (None entries when it is empty)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"n": 0, "median": None, "min": None, "max": None, "q25": None, "q75": None}
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    return {"n": int(v.size), "median": float(med), "min": float(v.min()), "max": float(v.max()),
            "q25": float(q25), "q75": float(q75)}
