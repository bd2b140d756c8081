"""Flow regime from the order alpha of eq. (8) (Sect. 4, Fig. 8a of the paper).

The paper: "When alpha tends to 1, we observe a mass outflow. If the parameter alpha
decreases then we observed distortions in the operation of the silo. By contrast, when
alpha reaches a value of 0.60 we can say that there had been blocking the outflow".
So `blocked_max = 0.60` is the paper's number. The paper gives no number for the end of
mass flow; its mass-flow fit has alpha = 0.99 (Fig. 7a) and the irregular cases "lower
values", so `mass_flow_min = 0.95` is OUR choice, settable by the caller.

A record that emptied (its loss reached h_bed) was not blocked, whatever its alpha: with
`emptied=True` an alpha in the blocked range reads "intermittent" (the outflow stalled and
restarted, or was otherwise irregular; eq. (8) has no stall-and-restart, so alpha then
measures how far the record is from eq. (8), not a blockage).
"""
from enum import Enum

from .scheme import check_alpha

__all__ = ["Regime", "classify", "MASS_FLOW_MIN", "BLOCKED_MAX"]

#: alpha at or above which the outflow counts as mass flow (our choice, see module doc)
MASS_FLOW_MIN = 0.95
#: alpha at or below which the silo counts as blocked (Sect. 4: "alpha reaches 0.60")
BLOCKED_MAX = 0.60


class Regime(str, Enum):
    """A regime; compares equal to its text, e.g. Regime.BLOCKED == "blocked"."""
    MASS_FLOW = "mass flow"
    IRREGULAR = "irregular flow"
    BLOCKED = "blocked"
    ARRESTED = "arrested"       # the loss stopped well short of h_bed and stayed (fracosc.arrest_check)
    INTERMITTENT = "intermittent"   # alpha <= blocked_max, but the record emptied (classify(emptied=True))

    def __str__(self):
        return self.value


def classify(alpha, *, mass_flow_min=MASS_FLOW_MIN, blocked_max=BLOCKED_MAX, arrested=False, emptied=False):
    """Regime of a silo whose discharge record was fitted with order alpha.

    alpha: the order, or a `FitResult` (its alpha and its `arrested` flag are used).
    arrested=True (or an arrested FitResult) -> "arrested", whatever alpha: the outflow
    stopped short of h_bed, which eq. (8) cannot describe. Otherwise
    alpha >= mass_flow_min -> "mass flow"; alpha <= blocked_max -> "blocked";
    in between -> "irregular flow" (irregular or funnel outflow, Fig. 7b-c).
    emptied=True (the record's loss reached h_bed: the silo emptied) turns "blocked" into
    "intermittent": an emptied silo was not blocked, and eq. (8) has no stall-and-restart.
    Requires 0 < blocked_max < mass_flow_min <= 1.
    """
    if hasattr(alpha, "alpha") and hasattr(alpha, "arrested"):
        arrested, alpha = bool(arrested or alpha.arrested), alpha.alpha
    alpha = check_alpha(alpha)
    if not 0.0 < blocked_max < mass_flow_min <= 1.0:
        raise ValueError("thresholds must satisfy 0 < blocked_max < mass_flow_min <= 1; got "
                         f"blocked_max={blocked_max!r}, mass_flow_min={mass_flow_min!r}")
    if arrested:
        return Regime.ARRESTED
    if alpha >= mass_flow_min:
        return Regime.MASS_FLOW
    if alpha <= blocked_max:
        return Regime.INTERMITTENT if emptied else Regime.BLOCKED
    return Regime.IRREGULAR
