"""Checks of a record against eq. (8) beyond the least squares: an arrested record (the loss
stops short of h_bed), and a fit that does not describe its data (residuals far above the data's
own noise and structured: a runs test)."""
import math

import numpy as np


#: the record counts as arrested when its final loss is below this fraction of h_bed ...
ARREST_MAX_FRACTION = 0.9
#: ... and the loss over the last quarter of the record time changes by less than this x h_bed
ARREST_FLAT = 0.02


def arrest_check(t, hstar, h_bed):
    """(arrested, note): the loss stops well short of h_bed and stays.

    Arrested when the final loss (median of the last 10 % of the samples) is below
    ARREST_MAX_FRACTION h_bed and the loss in the last quarter of the record time moves by
    less than ARREST_FLAT h_bed (max - min). A loss still rising is a partial record, not
    an arrest. h_bed: the loss of an empty silo (initial height above the outlet).
    """
    t, hstar = np.asarray(t, float), np.asarray(hstar, float)
    if h_bed is None or not h_bed > 0 or t.size < 6:
        return False, ""
    final = float(np.median(hstar[-max(3, t.size // 10):]))
    tail = hstar[t >= t[0] + 0.75 * (t[-1] - t[0])]
    moves = float(np.ptp(tail)) if tail.size else math.inf
    if final < ARREST_MAX_FRACTION * h_bed and moves < ARREST_FLAT * h_bed:
        peak = float(np.max(hstar))
        note = (f"arrested: the loss stops at {final:.4g} ({100 * final / h_bed:.1f} % of h_bed = {h_bed:.4g}) "
                f"and stays from t = {tail.size and float(t[t >= t[0] + 0.75 * (t[-1] - t[0])][0]):.3g} on; "
                f"eq. (8) (which ends at h_bed) does not describe it")
        if peak > final + 0.1 * h_bed:
            note += (f"; the loss fell back from {peak:.4g}: the height may follow material left on the "
                     f"walls (try the mass column)")
        return True, note
    return False, ""



#: the fit does not describe its data when both: the residual signs have too few runs (Wald-
#: Wolfowitz z below -MISFIT_RUNS_Z; one-sided false-alarm rate 5e-4 for independent residuals) ...
MISFIT_RUNS_Z = 3.29
#: ... and the rmse exceeds this x the noise of the data themselves (from neighbouring samples),
#: or this x MISFIT_FLOOR x the range of the loss when the data are nearly noise-free
MISFIT_RATIO = 1.5
MISFIT_FLOOR = 1e-3


def runs_z(resid):
    """Wald-Wolfowitz runs test on the signs of the residuals: z = (runs - mean) / sd under
    independent signs (zeros dropped); strongly negative: residuals in long same-sign runs."""
    sgn = np.sign(np.asarray(resid, float))
    sgn = sgn[sgn != 0]
    n1, n2 = int(np.sum(sgn > 0)), int(np.sum(sgn < 0))
    n = n1 + n2
    if n1 == 0 or n2 == 0 or n < 3:
        return -math.inf if n >= 3 else 0.0
    runs = 1 + int(np.count_nonzero(sgn[1:] != sgn[:-1]))
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    return (runs - mu) / math.sqrt(var) if var > 0 else 0.0


def data_noise(t, y):
    """Noise sd of the data themselves (unit of y): each sample against the straight line through
    its neighbours, e_i = y_i - (w y_{i-1} + (1 - w) y_{i+1}), sd = 1.4826 median |e_i| /
    sqrt(1 + w**2 + (1 - w)**2) (robust to the few samples at a kink)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    w = (t[2:] - t[1:-1]) / (t[2:] - t[:-2])
    e = (y[1:-1] - (w * y[:-2] + (1.0 - w) * y[2:])) / np.sqrt(1.0 + w * w + (1.0 - w) ** 2)
    return 1.4826 * float(np.median(np.abs(e)))


def describes_data(t, hstar, resid, p=4):
    """(describes, note, stats): False when the residuals of the fit are much larger than the
    noise of the data (rmse > MISFIT_RATIO x `data_noise`, floor MISFIT_FLOOR x the loss range)
    and structured (runs test z < -MISFIT_RUNS_Z); both, so that a correct model with
    noise is flagged at a rate of at most 5e-4 (the runs test alone), a noise-free one not at all."""
    resid = np.asarray(resid, float)
    rmse = math.sqrt(float(np.einsum("i,i->", resid, resid)) / max(resid.size - p, 1))
    noise = data_noise(t, hstar)
    ref = max(noise, MISFIT_FLOOR * float(np.ptp(hstar)))
    z = runs_z(resid)
    ratio = rmse / ref if ref > 0 else math.inf
    stats = {"runs_z": float(z), "noise": float(noise), "rmse_over_noise": float(rmse / noise) if noise > 0 else None}
    if ratio > MISFIT_RATIO and z < -MISFIT_RUNS_Z:
        return False, (f"eq. (8) does not describe these data: the residuals are {ratio:.1f} x the noise of the "
                       f"data ({noise:.3g}) and structured (runs test z = {z:.1f}); alpha is not a reading"), stats
    return True, "", stats
