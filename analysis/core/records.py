"""Reading and validating DEM case records (the data contract of DESIGN.md).

A case is a directory `results/dem/<case>/` holding

* `record.csv`: one row per sample, time from the opening of the outlet lock;
  columns at least `t_s` (s), `h_m` (m, free-surface height above the outlet
  plane), `mass_in_silo_kg` (kg), `n_in_silo` (-);
* `meta.json`: inputs and outcomes, at least `cstar`, `seed`, `h_bed_m`,
  `T_d_s` (null when blocked or still flowing at t_max), `blocked`, `sim_end_s`,
  `yade_version`, `git_commit`, `status` ("complete" when the case is whole), and
  normally `outcome`, one of OUTCOMES:

  - "empty": emptied to the last sphere at T_d;
  - "empty-with-residue": emptied at T_d, spheres left stuck on the walls;
  - "arched": the outlet arched with the bed above it (T_d null; silo.py's stop rule finds
    sphere centres over the outlet's core, away from the walls);
  - "blocked": older records' name for any stall with more than 1 % left (arch or residue);
  - "t_max reached while flowing": still flowing at the end of the simulated
    time, a censored record, T_d > sim_end_s (T_d null). Kept and fitted as a
    partial record, never dropped.

  A meta without `outcome` (older records) gets "blocked" or "empty" from
  `blocked` and `T_d_s`; an outcome string not in OUTCOMES is refused;
* optionally `wall_stress.csv`: the wall normal stress binned by height,
  columns `z_m` (m above the outlet) and `sigma_n_Pa` (Pa).

`read_case` refuses (raises `RecordError`, a ValueError) anything malformed,
incomplete or not marked complete, with the file and the problem in the message.
"""
import csv
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: the folder of the scene scripts, whose plain-Python modules (case_io, params) the analysis shares
YADE_SCRIPTS = Path(__file__).resolve().parents[2] / "yade_scripts"
if str(YADE_SCRIPTS) not in sys.path:
    sys.path.append(str(YADE_SCRIPTS))
import case_io  # noqa: E402  (yade_scripts/, put on the path just above)

RECORD_COLUMNS = ("t_s", "h_m", "mass_in_silo_kg", "n_in_silo")
META_REQUIRED = ("cstar", "seed", "h_bed_m", "T_d_s", "blocked", "sim_end_s",
                 "yade_version", "git_commit", "status")
MIN_ROWS = 5
CENSORED = "t_max reached while flowing"
#: known outcomes: (blocked, has a T_d)
OUTCOMES = {"empty": (False, True), "empty-with-residue": (False, True),
            "arched": (True, False), "blocked": (True, False), CENSORED: (False, False)}
EMPTY_FRACTION = 0.01   # at most 1 % of the spheres left: a residue case counts as empty for t*
EMPTIED = ("empty", "empty-with-residue")     # the outcomes with a T_d
ARCHED = ("arched", "blocked")                 # the outcomes of an outlet that stopped the flow
OUTCOME_ORDER = ("empty", "empty-with-residue", CENSORED, "arched", "blocked")


STALL_MIN_S = 0.05      # a stall: no sphere leaves the silo for at least this long (5 samples)


def stalls(t, n, min_s=STALL_MIN_S):
    """Intermittency of a discharge from n_in_silo(t): the stalls (no sphere leaves for at least
    min_s, s) that are followed by a restart (spheres leave again), their durations (s), and
    the fraction of the flowing time (first exit to last exit) spent in them. The wait before
    the first sphere leaves is the start-up delay (`startup_s`), not a stall; a final stall with
    no restart (an arch, a residue, the end of the record) is not counted. Dict of numbers."""
    t, n = np.asarray(t, float), np.asarray(n, float)
    exits = np.flatnonzero(np.diff(n) < 0) + 1           # samples at which spheres have left
    if len(exits) == 0:
        return {"min_s": min_s, "n": 0, "durations_s": [], "fraction": 0.0, "longest_s": 0.0, "startup_s": None}
    times = t[exits]
    gaps = np.diff(times)
    durations = [round(float(g), 4) for g in gaps if g >= min_s - 1e-9]
    flowing = float(times[-1] - times[0])
    return {"min_s": min_s, "n": len(durations), "durations_s": durations,
            "fraction": round(sum(durations) / flowing, 4) if flowing > 0 else 0.0,
            "longest_s": max(durations, default=0.0), "startup_s": round(float(times[0] - t[0]), 4)}


def arrest_time(record):
    """Time of the last sphere exit (s): the end of the flowing discharge of an arched record."""
    exits = np.flatnonzero(np.diff(record.n) < 0)
    return float(record.t[exits[-1] + 1]) if exits.size else float(record.t[0])


def last_crossing(t, n):
    """When the last sphere left the silo (s): the first sample at which n_in_silo(t) reached its lowest
    value (silo.LeavingClock's t_crossed_s, also for records made before it was recorded); None when no
    sphere ever left."""
    t, n = np.asarray(t, float), np.asarray(n, float)
    if len(n) == 0 or n.min() >= n[0]:
        return None
    return float(t[np.flatnonzero(n == n.min())[0]])


def startup_and_steady(t, mass, first=0.1, last=0.9):
    """Start-up delay and steady rate of a discharge from mass_in_silo(t) (kg): the time (s) until
    `first` of the initial mass has left, and the mean rate (kg/s) between `first` and `last` of it
    (None when the record does not reach that fraction)."""
    t, mass = np.asarray(t, float), np.asarray(mass, float)
    gone = 1.0 - mass / mass[0]

    def reach(f):
        i = np.flatnonzero(gone >= f)
        return float(np.interp(f, gone[i[0] - 1:i[0] + 1], t[i[0] - 1:i[0] + 1])) if len(i) and i[0] > 0 else None
    t_first, t_last = reach(first), reach(last)
    rate = (last - first) * mass[0] / (t_last - t_first) if t_first is not None and t_last is not None else None
    return {"t_first_s": None if t_first is None else round(t_first, 4),
            "steady_rate_kg_s": None if rate is None else round(float(rate), 5), "first": first, "last": last}


def force_factor(meta):
    """The bridge force factor K of a wet case (meta inputs.capillary.force_factor, a number), None
    when dry (c* = 0) or not given."""
    if not meta.get("cstar"):
        return None
    k = ((meta.get("inputs") or {}).get("capillary") or {}).get("force_factor")
    return float(k) if isinstance(k, (int, float)) and not isinstance(k, bool) else None


class RecordError(ValueError):
    """A DEM record that does not satisfy the data contract."""


@dataclass(frozen=True)
class WallStress:
    """Wall normal stress profile: `z` (m above the outlet), `sigma_n` (Pa)."""
    z: np.ndarray
    sigma_n: np.ndarray
    source: str


@dataclass(frozen=True)
class Record:
    """One validated DEM case. Arrays in SI units, `t` strictly increasing."""
    case: str
    path: Path
    cstar: float
    t: np.ndarray
    h: np.ndarray
    mass: np.ndarray
    n: np.ndarray
    meta: dict = field(repr=False)
    wall_stress: WallStress = None
    wall_stress_problem: str = None
    outcome: str = None

    @property
    def seed(self):
        """The packing seed (meta `seed`)."""
        return self.meta.get("seed")

    @property
    def K(self):
        """Bridge force factor K (meta inputs.capillary.force_factor; K = 1 is the calibration);
        None for a dry record (c* = 0: no bridge, K is irrelevant) or one that names none."""
        return force_factor(self.meta)

    @property
    def stall_t(self):
        """The stop rule's stall window (s, meta inputs.record.stall_t_s), None when not recorded."""
        stall = ((self.meta.get("inputs") or {}).get("record") or {}).get("stall_t_s")
        return float(stall) if isinstance(stall, (int, float)) and not isinstance(stall, bool) else None

    @property
    def law(self):
        """The contact law of the wet scene (meta `contact_law`), None when not recorded."""
        return self.meta.get("contact_law")

    @property
    def overrides(self):
        """Names of the contact parameters the run overrode (meta inputs.overrides), a tuple."""
        return tuple((self.meta.get("inputs") or {}).get("overrides") or ())

    @property
    def calibration(self):
        """Name of the capillary calibration (meta `calibration`, a name or a dict with one)."""
        cal = self.meta.get("calibration")
        cal = cal.get("name") if isinstance(cal, dict) else cal
        return cal if isinstance(cal, str) else None

    @property
    def censored(self):
        """True for a record still flowing at the end of the simulated time: T_d > sim_end_s."""
        return self.outcome == CENSORED

    @property
    def emptied(self):
        """True when the silo emptied within the record (a T_d is known)."""
        return not self.blocked and not self.censored

    @property
    def sim_end(self):
        """End of the simulated time sim_end_s (s), from meta.json."""
        return float(self.meta["sim_end_s"])

    @property
    def intermittency(self):
        """Stalls followed by restarts (see `stalls`): number, durations (s), fraction of time."""
        return stalls(self.t, self.n)

    @property
    def h_bed(self):
        """Initial bed height h_bed (m), from meta.json."""
        return float(self.meta["h_bed_m"])

    @property
    def blocked(self):
        return bool(self.meta["blocked"])

    @property
    def T_d(self):
        """Emptying time T_d (s) from meta.json; None when blocked or censored (then
        T_d > sim_end, `T_d_text` says so)."""
        return float(self.meta["T_d_s"]) if self.emptied else None

    @property
    def T_d_text(self):
        """T_d for a reader: '0.98 s', '> 8.0 s' (censored) or 'blocked'."""
        if self.blocked:
            return "blocked"
        if self.censored:
            return f"> {self.sim_end:.1f} s"
        return f"{self.T_d:.3g} s"

    @property
    def residue(self):
        """True when the silo emptied but spheres stayed stuck (n_in_silo never reaches 0)."""
        return self.emptied and self.n.min() > 0

    @property
    def discharged_fraction(self):
        """Fraction of the initial mass that left the silo by the end of the record."""
        m0 = self.mass[0]
        return float((m0 - self.mass[-1]) / m0) if m0 > 0 else float("nan")

    @property
    def T(self):
        """Time scale of t* = t/T (s). Blocked or censored: the simulated time. Emptied to the last
        sphere: T_d. Emptied with a residue (a few spheres stuck on the walls, whose free
        surface is meaningless and whose T_d is the exit of the last straggler): the first
        sample with at most EMPTY_FRACTION of the initial spheres left."""
        if not self.emptied:
            return self.sim_end
        if self.residue:
            nearly_empty = np.flatnonzero(self.n <= EMPTY_FRACTION * self.n[0])
            if nearly_empty.size:
                return float(min(self.t[nearly_empty[0]], self.T_d))
        return self.T_d

    @property
    def window(self):
        """Samples the fits use (boolean mask): t <= T, except t < T for a residue case
        (there h*(T) = h_bed is imposed instead of the stuck spheres' height)."""
        if self.residue:
            return self.t < self.T * (1 - 1e-12)
        return self.t <= self.T * (1 + 1e-9)


def _number(text, where):
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise RecordError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise RecordError(f"{where}: {text!r} is not finite")
    return value


def read_meta(path):
    """Parse and check `meta.json`; return the dict."""
    path = Path(path)
    if not path.is_file():
        raise RecordError(f"{path}: missing (every case needs meta.json)")
    try:
        meta = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RecordError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(meta, dict):
        raise RecordError(f"{path}: top level must be a JSON object, got {type(meta).__name__}")
    missing = [k for k in META_REQUIRED if k not in meta]
    if missing:
        raise RecordError(f"{path}: missing keys {missing}")
    if meta["status"] != "complete":
        raise RecordError(f"{path}: status is {meta['status']!r}, not 'complete' "
                          "(an unfinished or crashed run is not used)")
    cstar = meta["cstar"]
    if isinstance(cstar, bool) or not isinstance(cstar, (int, float)) or not 0 <= cstar <= 1:
        raise RecordError(f"{path}: cstar={cstar!r}, allowed a number in [0, 1]")
    if not isinstance(meta["blocked"], bool):
        raise RecordError(f"{path}: blocked={meta['blocked']!r}, allowed true or false")
    for key in ("h_bed_m", "sim_end_s"):
        value = meta[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value <= 0:
            raise RecordError(f"{path}: {key}={value!r}, allowed a finite number > 0")
    outcome = meta_outcome(path, meta)
    T_d = meta["T_d_s"]
    if meta["blocked"]:
        if T_d is not None:
            raise RecordError(f"{path}: blocked is true but T_d_s={T_d!r} (must be null)")
    expect_blocked, has_T_d = OUTCOMES[outcome]
    if meta["blocked"] != expect_blocked:
        raise RecordError(f"{path}: outcome {outcome!r} with blocked={meta['blocked']!r} "
                          f"(outcome {outcome!r} means blocked={expect_blocked!r})")
    if has_T_d:
        if isinstance(T_d, bool) or not isinstance(T_d, (int, float)) \
                or not math.isfinite(T_d) or T_d <= 0:
            raise RecordError(f"{path}: T_d_s={T_d!r} for a case that is not blocked "
                              f"(outcome {outcome!r}), allowed a finite number > 0")
    elif T_d is not None:
        raise RecordError(f"{path}: outcome {outcome!r} but T_d_s={T_d!r} (must be null: "
                          "the silo did not empty within the simulated time)")
    return meta


def meta_outcome(path, meta):
    """The record's outcome (one of OUTCOMES): meta's `outcome`, or for a meta without
    one (older records) "blocked" when blocked is true, "empty" when T_d_s is given."""
    if "outcome" in meta:
        outcome = meta["outcome"]
        if not isinstance(outcome, str) or outcome not in OUTCOMES:
            raise RecordError(f"{path}: unknown outcome {outcome!r}; known outcomes: "
                              + ", ".join(repr(k) for k in OUTCOMES))
        return outcome
    if meta["blocked"]:
        return "blocked"
    if meta["T_d_s"] is None:
        raise RecordError(f"{path}: T_d_s=None for a case that is not blocked and has no "
                          f"`outcome` (a case still flowing at t_max says outcome {CENSORED!r})")
    return "empty"


def read_columns(path, required):
    """Read a CSV file with a header; return {column: float array} for `required`."""
    path = Path(path)
    if not path.is_file():
        raise RecordError(f"{path}: missing")
    with open(path, newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        if header is None:
            raise RecordError(f"{path}: empty file")
        header = [name.strip() for name in header]
        missing = [c for c in required if c not in header]
        if missing:
            raise RecordError(f"{path}: missing columns {missing} (header: {header})")
        index = {c: header.index(c) for c in required}
        columns = {c: [] for c in required}
        for line_no, row in enumerate(reader, start=2):
            if not row or all(not cell.strip() for cell in row):
                continue
            if len(row) != len(header):
                raise RecordError(f"{path}: line {line_no} has {len(row)} fields, "
                                  f"header has {len(header)} (truncated file?)")
            for c in required:
                columns[c].append(_number(row[index[c]], f"{path}: line {line_no}, column {c!r}"))
    return {c: np.asarray(v, dtype=float) for c, v in columns.items()}


def _check_record(path, cols, meta):
    t, h, mass, n = (cols[c] for c in RECORD_COLUMNS)
    if len(t) < MIN_ROWS:
        raise RecordError(f"{path}: {len(t)} data rows, need at least {MIN_ROWS}")
    if t[0] < 0:
        raise RecordError(f"{path}: first t_s={float(t[0])!r}, allowed >= 0 (time from opening)")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise RecordError(f"{path}: t_s not strictly increasing at line {bad[0] + 3} "
                          f"({float(t[bad[0]])!r} then {float(t[bad[0] + 1])!r})")
    for name, values in (("h_m", h), ("mass_in_silo_kg", mass), ("n_in_silo", n)):
        if np.any(values < 0):
            i = int(np.flatnonzero(values < 0)[0])
            raise RecordError(f"{path}: {name}={float(values[i])!r} at line {i + 2}, allowed >= 0")
    if np.any(n != np.round(n)):
        raise RecordError(f"{path}: n_in_silo holds non-integer counts")
    if h[0] > 2 * meta["h_bed_m"] or h[0] < 0.5 * meta["h_bed_m"]:
        raise RecordError(f"{path}: first h_m={float(h[0])!r} m is far from meta h_bed_m="
                          f"{meta['h_bed_m']!r} m (allowed within a factor 2)")
    if t[-1] > meta["sim_end_s"] * (1 + 1e-6) + 1e-9:
        raise RecordError(f"{path}: last t_s={float(t[-1])!r} s is after meta sim_end_s="
                          f"{meta['sim_end_s']!r} s")
    if meta["T_d_s"] is not None and t[-1] < meta["T_d_s"] * (1 - 0.05) - 0.02:
        raise RecordError(f"{path}: record ends at t_s={float(t[-1])!r} s, before T_d_s="
                          f"{meta['T_d_s']!r} s (incomplete record)")
    if meta["T_d_s"] is None and t[-1] < meta["sim_end_s"] * (1 - 0.05) - 0.02:
        raise RecordError(f"{path}: record ends at t_s={float(t[-1])!r} s, before sim_end_s="
                          f"{meta['sim_end_s']!r} s (incomplete record)")


def read_wall_stress(path):
    """Read `wall_stress.csv` (`z_m`, `sigma_n_Pa`), sorted by height. RecordError if bad."""
    cols = read_columns(path, ("z_m", "sigma_n_Pa"))
    if len(cols["z_m"]) < 2:
        raise RecordError(f"{path}: fewer than 2 height bins")
    order = np.argsort(cols["z_m"])
    return WallStress(z=cols["z_m"][order], sigma_n=cols["sigma_n_Pa"][order], source=str(path))


def read_case(case_dir):
    """Read and validate one case directory; return a `Record` or raise `RecordError`."""
    case_dir = Path(case_dir)
    if not case_dir.is_dir():
        raise RecordError(f"{case_dir}: not a directory")
    meta = read_meta(case_dir / "meta.json")
    record_path = case_dir / "record.csv"
    cols = read_columns(record_path, RECORD_COLUMNS)
    _check_record(record_path, cols, meta)
    wall, problem = None, None
    wall_path = case_dir / "wall_stress.csv"
    if wall_path.exists():
        try:
            wall = read_wall_stress(wall_path)
        except RecordError as err:   # the discharge record stays usable without it
            problem = str(err)
    return Record(case=case_dir.name, path=case_dir, cstar=float(meta["cstar"]),
                  t=cols["t_s"], h=cols["h_m"], mass=cols["mass_in_silo_kg"],
                  n=cols["n_in_silo"], meta=meta, wall_stress=wall,
                  wall_stress_problem=problem, outcome=meta_outcome(case_dir / "meta.json", meta))


def read_all(dem_dir):
    """Every case under `dem_dir`: (records sorted by c*, {case: problem} refused)."""
    dem_dir = Path(dem_dir)
    records, refused = [], {}
    if not dem_dir.is_dir():
        return records, refused
    for case_dir in sorted(p for p in dem_dir.iterdir() if p.is_dir()):
        if not (case_dir / "meta.json").exists() and not (case_dir / "record.csv").exists():
            continue   # not a case (e.g. logs/)
        try:
            records.append(read_case(case_dir))
        except RecordError as err:
            refused[case_dir.name] = str(err)
    records.sort(key=lambda r: (r.cstar, r.case))
    return records, refused


def sweep_cases(table_path):
    """Case names (`description` column) of a yade-batch table; [] when absent (case_io.table_cases:
    the one table reader, '=' repeat cells included)."""
    return case_io.table_cases(table_path)


def stale_records(recs, history=None):
    """[(case, why, known)] of the records not made under today's scene-physics version
    (case_io.PHYSICS_VERSION; why: case_io.staleness's one line; known: the version that made it is known,
    recorded or found by replaying its code, so the record is stale for a stated reason)."""
    history = case_io.physics_history() if history is None else history
    out = []
    for r in recs:
        why = None if r.meta.get("synthetic") else case_io.staleness(r.meta, history)
        if why:
            out.append((r.case, why, case_io.physics_known(r.meta, history)))
    return out
