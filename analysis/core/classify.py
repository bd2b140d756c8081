"""The one classifier of a discharge record: how it ends (outcome) and how the mass leaves (shape).

Every study, verdict and FINDINGS sentence uses these definitions and no other. Each is read from the
mass record (`record.csv`: mass_in_silo(t), n_in_silo(t)) against the dry controls of the record's own
design (`DryReference`), and from the record's last snapshot slice for the wall share of a residue.
m0 is the initial mass; a fraction "has left" when 1 - m/m0 reaches it.

Outcome (the paper, Sect. 4: "mass flow ... blockage"):

* **empty**: the residue (m/m0 at the end) is at most EMPTY_RESIDUE (1 %);
* **wall film**: a residue above 1 % and no arch across the outlet. Its share on the walls is the
  fraction of the residue in the end slice whose surface lies within WALL_REACH_M of a wall;
* **arched** (the paper's "blockage"): an arch spans the outlet. The stop rule found sphere centres
  over the outlet's core (silo's `measures.arched`), and the residue is not a wall film, that is, less
  than WALL_FILM_SHARE of the residue in the end slice touches a wall. A record without a slice counts
  as arched when more than half the mass stayed. On the committed records, wall films hold 2-12 % of the
  mass with 81-100 % of it on the walls; arches hold 77-100 % of the mass with 14-19 % on the walls;
* **still flowing**: t_max was reached while spheres still left (a censored record).

Shape (for every outcome but arched; t90 is the time at which 90 % of the mass that leaves has left,
T_d the time of the last exit; "dry" is the median of the design's dry controls):

* **slowed body**: t90 >= SLOWED_T90 (3) x dry t90: the bulk of the bed leaves slowly;
* **tail**: T_d >= TAIL_T_D (3) x dry while t90 < TAIL_T90 (1.5) x dry: the bulk leaves at the dry pace
  and a few late spheres take the rest of the time;
* **intermittent** (the paper's "irregular outflow" with stops): at least MIN_STALLS (2) stalls of at
  least STALL_S (0.1 s; a dry flow lets about 300 spheres out in that time) before t90 (for a record still
  flowing: before 90 % of the mass that has left by its end), each followed by a restart. A stall is a gap between two successive exits (n_in_silo drops), so no window grid enters it;
* **S-shaped** (the paper's Fig. 7b/c: a fast start, a slow middle, re-acceleration at the end): with
  t20, t80 and t95 the times at which 20, 80 and 95 % of m0 has left, q_early = 0.20/t20,
  q_mid = 0.60/(t80 - t20), q_late = 0.15/(t95 - t80), S-shaped when q_mid <= S_MID q_early and
  q_late >= S_LATE q_mid (S_MID 0.5, S_LATE 1.5). Undecided (None) when 95 % never left;
* **mass flow**: none of these (the dry silo's shape: Fig. 7a).

**Irregular** (what the studies count as the irregular regime, never a tail or a wall film alone): an
outcome other than arched and a shape in IRREGULAR_SHAPES (S-shaped, intermittent, slowed body).

**A cell shows the irregular regime** (a design at one c*K and vibration) when at least CELL_MIN_IRREGULAR (3)
of its at least CELL_MIN_SEEDS (5) seeds are irregular (results/bridge-model/README.md, fixed before the runs).

A record's `shape` is the first class it meets in the order S-shaped, intermittent, slowed body, tail,
mass flow; the flags say which others it meets too. A still-flowing record meets a t-condition it has
not reached by its end only when its end is already past the threshold (else the flag is None).

**Paper-like irregular** (the paper's c* = 0.1 and 0.25 records, T = 28.8-35.6 x dry): a residue of at
most PAPER_RESIDUE (2 %), t90 >= PAPER_T90 (10) x dry t90, and S-shaped; a still-flowing record that
has not reached 90 % is undecided (None).

**A shorter stall window on the same record** (`replay_shorter_window`): the stop rule ends a run once no
sphere has left for its window and the bed is at rest. A record made with a long window (5 s) therefore
holds what a shorter one (1 s) would have done on the same trajectory: it could have stopped at the first
sample a window after an exit (`shorter_window_stop`; the rest test is not in the record, so the rule
stops there or later) and, when spheres still left after that sample, its label is the label of the
record cut there (outcome from the residue alone: the arch test at that time is not in the record either).
Reruns of a seed are not replays when their packings differ, so this is how a label's dependence on the
window is read on one trajectory (added 2026-12-25, after the reruns beside their 1 s twins were seen).

The thresholds of intermittent (STALL_S, MIN_STALLS) and of the wall share (WALL_REACH_M,
WALL_FILM_SHARE) were set after the committed records were seen (2026-12-25), from the gap between
their classes; the other thresholds were fixed in advance (results/bridge-model/README.md).
"""
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .records import last_crossing
from .stats import spread

EMPTY_RESIDUE = 0.01     # empty: at most this fraction of m0 left
WALL_REACH_M = 1.0e-3    # a residue sphere touches a wall within this gap (m): the wall bridge's rupture, 1.01 mm
WALL_FILM_SHARE = 0.5    # a residue with at least this share on the walls is a wall film, not an arch
ARCHED_RESIDUE = 0.5     # without a snapshot slice: arched when more than this fraction of m0 stayed
SLOWED_T90 = 3.0         # slowed body: t90 >= this x dry t90
TAIL_T_D = 3.0           # tail: T_d >= this x dry T_d ...
TAIL_T90 = 1.5           # ... with t90 < this x dry t90
STALL_S = 0.1            # intermittent: a gap between exits of at least this (s) ...
MIN_STALLS = 2           # ... at least this many before t90, each followed by a restart
S_MID = 0.5              # S-shaped: q_mid <= S_MID q_early ...
S_LATE = 1.5             # ... and q_late >= S_LATE q_mid
PAPER_RESIDUE = 0.02     # paper-like irregular: residue <= 2 % ...
PAPER_T90 = 10.0         # ... t90 >= 10 x dry t90, and S-shaped
CELL_MIN_SEEDS = 5       # a cell shows the irregular regime with at least this many seeds ...
CELL_MIN_IRREGULAR = 3   # ... of which at least this many are irregular

OUTCOMES = ("empty", "wall film", "arched", "still flowing")
SHAPES = ("S-shaped", "intermittent", "slowed body", "tail", "mass flow")
IRREGULAR_SHAPES = SHAPES[:3]
#: the record's stop-rule outcome (meta.json `outcome`) -> what the stop rule saw
_STOP_ARCHED = ("arched", "blocked")
_CENSORED = "t_max reached while flowing"


def cell_shows_regime(n_seeds, n_irregular):
    """True when a cell of n_seeds records, n_irregular of them irregular, shows the irregular regime."""
    return n_seeds >= CELL_MIN_SEEDS and n_irregular >= CELL_MIN_IRREGULAR


def time_left(t, mass, fraction):
    """Time (s) at which `fraction` of the initial mass has left (linear between samples); None if never."""
    t, mass = np.asarray(t, float), np.asarray(mass, float)
    gone = 1.0 - mass / mass[0]
    i = np.flatnonzero(gone >= fraction - 1e-12)
    if not len(i):
        return None
    if i[0] == 0:
        return float(t[0])
    j = i[0]
    return float(np.interp(fraction, gone[j - 1:j + 1], t[j - 1:j + 1]))


def exit_times(t, n):
    """The record times (s) at which spheres left: the samples where n_in_silo drops."""
    t, n = np.asarray(t, float), np.asarray(n, float)
    return t[np.flatnonzero(np.diff(n) < 0) + 1]


def stalls_before(t, n, t_end, min_s=STALL_S):
    """Stalls of a discharge: gaps (s) of at least min_s between successive exits (n_in_silo drops) that
    start before t_end (s) and end in a restart (a later exit). No window grid: only exit times enter."""
    exits = exit_times(t, n)
    if len(exits) < 2:
        return []
    gaps, starts = np.diff(exits), exits[:-1]
    return [round(float(g), 4) for g, s in zip(gaps, starts) if g >= min_s - 1e-9 and s < t_end]


def s_shape(t, mass):
    """(q_early, q_mid, q_late) in fractions of m0 per s, or None when 95 % of m0 never left."""
    t20, t80, t95 = (time_left(t, mass, f) for f in (0.20, 0.80, 0.95))
    if t95 is None or not (0 < t20 < t80 < t95):
        return None
    return 0.20 / t20, 0.60 / (t80 - t20), 0.15 / (t95 - t80)


def _wall_gap(frame, geometry, hopper):
    """Gap (m) between each sphere of a snapshot slice (rows x, y, z, r, ...) and the nearest x wall:
    the x walls converge from the section to the outlet over the hopper height, then stand vertical."""
    outlet, section, h_hopper = (float(v) for v in geometry[:3])
    x, z, r = np.abs(frame[:, 0]), frame[:, 2], frame[:, 3]
    w0, w1 = outlet / 2, section / 2
    cos = h_hopper / np.hypot(h_hopper, w1 - w0)
    w = w0 + (w1 - w0) * np.clip(z, 0.0, h_hopper) / h_hopper
    return np.where(z < h_hopper, (w - x) * cos, w1 - x) - r


def wall_share(case_dir):
    """(share of the residue in the end snapshot slice within WALL_REACH_M of a wall, spheres in the
    slice); (None, 0) without snapshots.npz or with an empty slice. The slice (|y| < d63/2) sees the two
    x walls; the y walls stand at least 17 mm from it."""
    path = Path(case_dir) / "snapshots.npz"
    if not path.is_file():
        return None, 0
    with np.load(path) as snap:
        names = list(snap["frame_names"])
        frame = snap[f"frame{len(names) - 1}"] if names else np.zeros((0, 6))
        if len(frame) == 0:
            return None, 0
        gap = _wall_gap(frame, snap["geometry_m"], str(snap["hopper"]))
    return float(np.mean(gap <= WALL_REACH_M)), int(len(frame))


@dataclass(frozen=True)
class DryReference:
    """Medians (and ranges) of a design's dry controls: T_d and t90 (s)."""
    T_d: float
    t90: float
    n: int
    T_d_range: tuple = ()
    cases: tuple = ()


def dry_reference(recs):
    """DryReference of dry control records (each emptied: T_d from meta.json, t90 of m0)."""
    T_d = [float(r.meta["T_d_s"]) for r in recs if r.meta.get("T_d_s")]
    t90 = [time_left(r.t, r.mass, 0.9) for r in recs]
    s = spread(T_d)
    return DryReference(T_d=s["median"], t90=spread(t90)["median"], n=len(recs),
                        T_d_range=(s["min"], s["max"]), cases=tuple(r.case for r in recs))


@dataclass(frozen=True)
class Label:
    """The classifier's reading of one record. Times in s, ratios to the design's dry medians."""
    case: str
    outcome: str
    residue: float                     # m/m0 at the end
    wall_share: float = None           # of the residue in the end slice (None: no slice)
    T_d: float = None                  # last exit (None: arched or still flowing)
    t90: float = None                  # 90 % of the mass that leaves (None: not reached)
    T_d_over_dry: float = None
    t90_over_dry: float = None
    stalls_s: tuple = ()
    q: tuple = None                    # (q_early, q_mid, q_late), 1/s
    slowed_body: bool = None
    tail: bool = None
    intermittent: bool = None
    s_shaped: bool = None
    paper_like: bool = None
    shape: str = None                  # None for an arched record
    flags: tuple = field(default=())

    @property
    def irregular(self):
        """True for an irregular discharge (module doc): not arched, shape S-shaped, intermittent or slowed body."""
        return self.shape in IRREGULAR_SHAPES

    def as_dict(self):
        """The label as a plain dict (JSON-ready), with `irregular`."""
        return asdict(self) | {"irregular": self.irregular}


def outcome_of(record, share=None):
    """The outcome of a Record (see the module's definitions); share: wall_share's first value."""
    if record.outcome == _CENSORED:
        return "still flowing"
    residue = float(record.mass[-1] / record.mass[0])
    if residue <= EMPTY_RESIDUE:
        return "empty"
    if record.outcome not in _STOP_ARCHED:
        return "wall film"
    if share is None:
        return "arched" if residue > ARCHED_RESIDUE else "wall film"
    return "wall film" if share >= WALL_FILM_SHARE else "arched"


def _at_least(value, reached, end, threshold):
    """value >= threshold for a reached time; for one not reached by the end: True when the end is past the
    threshold, else undecided (None)."""
    if threshold is None:
        return None
    if reached:
        return value >= threshold
    return True if end >= threshold else None


def classify(record, dry):
    """Label one Record against its design's DryReference `dry`."""
    share, _ = wall_share(record.path) if record.path is not None else (None, 0)
    outcome = outcome_of(record, share)
    residue = float(record.mass[-1] / record.mass[0])
    t, mass, end = record.t, record.mass, float(record.t[-1])
    flowing = outcome == "still flowing"
    last_exit = last_crossing(t, record.n)          # a wall film the stop rule called arched has no meta T_d
    T_d = None if outcome in ("arched", "still flowing") else float(record.meta.get("T_d_s") or last_exit or end)
    left = 1.0 - residue
    t90 = time_left(t, mass, 0.9) if flowing else time_left(t, mass, 0.9 * left)
    body_end = time_left(t, mass, 0.9 * left) if left > 0 else None      # 90 % of what has left so far
    stalls = tuple(stalls_before(record.t, record.n, body_end if body_end is not None else end))
    q = s_shape(t, mass)
    label = dict(case=record.case, outcome=outcome, residue=residue,
                 wall_share=share if outcome in ("wall film", "arched") else None,
                 T_d=T_d, t90=t90, stalls_s=stalls, q=q,
                 T_d_over_dry=T_d / dry.T_d if T_d and dry.T_d else None,
                 t90_over_dry=t90 / dry.t90 if t90 and dry.t90 else None)
    if outcome == "arched":
        return Label(**label)
    slowed = _at_least(t90, t90 is not None, end, SLOWED_T90 * dry.t90 if dry.t90 else None)
    long_T = _at_least(T_d, T_d is not None, end, TAIL_T_D * dry.T_d if dry.T_d else None)
    tail = None if long_T is None or t90 is None else bool(long_T and t90 < TAIL_T90 * dry.t90)
    intermittent = len(stalls) >= MIN_STALLS
    s_shaped = None if q is None else bool(q[1] <= S_MID * q[0] and q[2] >= S_LATE * q[1])
    paper_t90 = _at_least(t90, t90 is not None, end, PAPER_T90 * dry.t90 if dry.t90 else None)
    if flowing and t90 is None:
        paper_like = None
    else:
        paper_like = bool(residue <= PAPER_RESIDUE and paper_t90 and s_shaped)
    flags = {"S-shaped": s_shaped, "intermittent": intermittent, "slowed body": slowed, "tail": tail}
    shape = next((name for name in SHAPES[:-1] if flags[name]), "mass flow")
    return Label(**label, slowed_body=slowed, tail=tail, intermittent=intermittent, s_shaped=s_shaped,
                 paper_like=paper_like, shape=shape, flags=tuple(n for n in SHAPES[:-1] if flags[n]))


def shorter_window_stop(t, n, window):
    """The first sample time (s) at least `window` s after the last exit before it (the opening at t = 0
    counts as one) that has a later exit: where a stall window of `window` s could have ended this
    record earlier. None when every gap between exits is shorter: that window ends the run after the same
    last exit, with the same T_d and shape."""
    t, exits = np.asarray(t, float), exit_times(t, n)
    if not len(exits):
        return None
    last = 0.0
    for e in exits:
        if e - last >= window - 1e-9:
            i = np.flatnonzero(t >= last + window - 1e-9)
            return float(t[i[0]])
        last = e
    return None


def replay_shorter_window(record, dry, window):
    """What a stall window of `window` s would have made of this record's own trajectory: {"stop_s": the
    earliest such stop (shorter_window_stop) or None, "spheres_after": spheres that left after it,
    "label": the Label of the record cut there (None when the stop is None: the label is this record's)}.
    The cut record's outcome is read from its residue alone (empty, or wall film / arched by
    ARCHED_RESIDUE): the arch test at the stop is not in the record."""
    stop = shorter_window_stop(record.t, record.n, window)
    if stop is None:
        return {"stop_s": None, "spheres_after": 0, "label": None}
    k = int(np.flatnonzero(np.asarray(record.t) >= stop - 1e-9)[0]) + 1
    last_exit = last_crossing(record.t[:k], record.n[:k])
    residue = float(record.mass[k - 1] / record.mass[0])
    meta = dict(record.meta, T_d_s=last_exit)
    cut = replace(record, t=record.t[:k], h=record.h[:k], mass=record.mass[:k], n=record.n[:k], meta=meta,
                  path=None, outcome="arched" if residue > ARCHED_RESIDUE else "empty-with-residue")
    return {"stop_s": stop, "spheres_after": int(record.n[k - 1] - record.n[-1]), "label": classify(cut, dry)}
