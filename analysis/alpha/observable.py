"""The observables eq. (8) can be fitted to, each a height loss computed from record.csv +
meta.json, and the one the paper's Fig. 7 curves are (PAPER_OBSERVABLE).

What the fitted alpha says depends on what is fitted (the free surface of this silo lags at
the opening and falls faster in the hopper, whose section is smaller, while the mass leaves
at a nearly constant rate). Three observables, all height losses in m (h_bed from meta.json,
h the free-surface height above the outlet, m the mass in the silo, m0 = m at t = 0):

* "surface": the free-surface height loss h* = h_bed - h(t) (Fig. 7 as the text reads it; what
  the study fitted first). Ends at h_bed when the silo is empty.
* "mass": the mass-equivalent height loss h_bed (1 - m/m0): the height the discharged mass
  would take off a bed of constant section. Ends at h_bed, or at h_bed (1 - m_end/m0) when more
  than records.EMPTY_FRACTION of the mass stays stuck on the walls (wet walls).
* "section": the free-surface loss h_bed - h(t) only while the surface is in the vertical
  section (h >= h_hopper, meta inputs.geometry.h_hopper_m; Fig. 1: H32 - H31 = 0.1 m): the
  part of the record the hopper's section change does not shape. Ends at h_bed - h_hopper
  when the surface reaches the top of the hopper at t_s.
"""
from ..core import paper
from ..core.records import arrest_time

OBSERVABLES = ("surface", "mass", "section")
OBSERVABLE_TEXT = {
    "surface": "free-surface height loss h_bed - h",
    "mass": "mass-equivalent height loss h_bed (1 - m/m0)",
    "section": "free-surface loss while the surface is in the vertical section (h >= h_hopper)",
}
#: the observable whose shape matches the paper's Fig. 7a curve best (see `paper_match`:
#: smallest rmse against the paper's alpha = 0.99, lambda = 5, and it spans the whole emptying
#: time with h*(T) = h_bed as eq. (15) requires); Fig. 7 and Fig. 8 fit this one
PAPER_OBSERVABLE = "mass"
#: the observables that reach h_bed at the total emptying time T, as the paper's curve does (eq. 15)
SPANS_EMPTYING = ("surface", "mass")


def hopper_height(record):
    """Height of the hopper top above the outlet (m): meta inputs.geometry.h_hopper_m, else Fig. 1's
    H32 - H31."""
    geom = (record.meta.get("inputs") or {}).get("geometry") or {}
    h = geom.get("h_hopper_m")
    return float(h) if isinstance(h, (int, float)) and not isinstance(h, bool) and h > 0 \
        else paper.H32_M - paper.H31_M


def flow_mask(record):
    """Samples of the flowing discharge: record.window for an emptied record, up to the arrest
    for an arched one, every sample for a censored one."""
    if record.emptied:
        return record.window.copy()
    end = arrest_time(record) if record.blocked else float(record.t[-1])
    return record.t <= end + 1e-9


def loss(record, name):
    """The loss curve of observable `name` at every sample (m)."""
    if name in ("surface", "section"):
        return record.h_bed - record.h
    if name == "mass":
        m0 = record.mass[0]
        return record.h_bed * (1.0 - record.mass / m0)
    raise ValueError(f"observable={name!r}: allowed {OBSERVABLES}")
