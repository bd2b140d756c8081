"""Loading the transition study: the records of the transition and dry-sensitivity folders with
their coordinates (K, c*, seed, stall window: the Record's), checked against the campaign tables
(what is planned, what is missing) and for consistency. Never raises on data: every problem goes
to Study.problems. Used by compute.py (which re-exports these names).
"""
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..core import records

REPO = Path(__file__).resolve().parents[2]
TABLES_DIR = REPO / "yade_scripts" / "tables"
TRANSITION_TABLES = "transition*.table"
DRY_TABLES = "dry-sensitivity*.table"


def _cell_key(K, cstar):
    return ("dry" if K is None else f"K{K:g}") + f"-c{cstar:.2f}"


def _parse_cell_key(key):
    """(K or None, c*) of a `_cell_key`."""
    k, c = key.rsplit("-c", 1)
    return (None if k == "dry" else float(k[1:])), float(c)


@dataclass
class Case:
    """One record in its study folder; its coordinates (K, c*, seed, stall window, overrides,
    calibration) are the Record's, read from meta.json."""
    record: records.Record
    folder: str                  # "transition" or "dry-sensitivity"

    @property
    def key(self):
        return f"{self.folder}/{self.record.case}"

    K = property(lambda self: self.record.K, doc="bridge force factor; None for a dry record")
    cstar = property(lambda self: float(self.record.cstar))
    seed = property(lambda self: self.record.seed)
    stall_t = property(lambda self: self.record.stall_t, doc="stop-rule window (s)")
    overrides = property(lambda self: self.record.overrides)
    calibration = property(lambda self: self.record.calibration)


@dataclass
class Study:
    """What `load` found: the study cases, the stop-rule reruns, the dry-sensitivity cases,
    every data problem as (case, reason) (refused, inconsistent), and the campaign status:
    planned cases without a record yet (`missing`, per table in `tables`: a campaign that
    has not finished is not a data problem, it is reported as such)."""
    transition_dir: "Path | None"
    dry_dir: "Path | None"
    cases: list = field(default_factory=list)       # the study (primary stall window)
    reruns: list = field(default_factory=list)      # other stall windows (stop-rule check)
    dry_variants: list = field(default_factory=list)
    refused: dict = field(default_factory=dict)
    missing: list = field(default_factory=list)
    tables: list = field(default_factory=list)        # (table, planned, with a record) per campaign table
    problems: list = field(default_factory=list)
    stall_t: "float | None" = None
    planned_cells: set = field(default_factory=set)   # cell keys the tables plan (empty: no plan)
    cpu_s: float = 0.0                                # CPU time of reading and checking (s)


def coordinates(record, folder="transition"):
    """`Case` of a record; raises records.RecordError when its meta is inconsistent (a wet record
    without a force factor, K != 1 without '+override' in the calibration name or K = 1 with it)."""
    meta, where = record.meta, record.path / "meta.json"
    cap = (meta.get("inputs") or {}).get("capillary")
    seed = record.seed
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise records.RecordError(f"{where}: seed={seed!r}, allowed an integer")
    calibration = record.calibration
    if record.cstar > 0:
        K = record.K
        if K is None:
            raise records.RecordError(f"{where}: c* = {record.cstar:g} but inputs.capillary.force_factor "
                                      f"is missing (a wet record names its bridge force factor K)")
        if not math.isfinite(K) or K < 0:
            raise records.RecordError(f"{where}: inputs.capillary.force_factor={K!r}, allowed a finite "
                                      "number >= 0")
        cal_K = (cap.get("calibration") or {}).get("bridge_force_factor")
        if isinstance(cal_K, (int, float)) and abs(cal_K - K) > 1e-12 * max(1, K):
            raise records.RecordError(f"{where}: force_factor {K:g} but calibration bridge_force_factor "
                                      f"{cal_K:g}")
        if calibration is not None:
            if K != 1.0 and not calibration.endswith("+override"):
                raise records.RecordError(f"{where}: K = {K:g} but calibration {calibration!r} has no "
                                          "'+override' (K != 1 is an override of the calibration)")
            if K == 1.0 and calibration.endswith("+override") and not record.overrides:
                raise records.RecordError(f"{where}: K = 1 but calibration {calibration!r} says override")
    return Case(record=record, folder=folder)


def planned_cases(tables_dir, pattern):
    """Case names of the tables in `tables_dir` matching `pattern` (sorted, unique)."""
    tables_dir = Path(tables_dir) if tables_dir else None
    if tables_dir is None or not tables_dir.is_dir():
        return []
    names = []
    for table in sorted(tables_dir.glob(pattern)):
        names += records.sweep_cases(table)
    return sorted(set(names))


def planned_cells(tables_dir, pattern=TRANSITION_TABLES):
    """Cell keys (see `_cell_key`) of the (K, c*) the tables plan: columns `cstar` and
    `force_factor` (absent: K = 1, the calibration); c* = 0 is the dry cell."""
    tables_dir = Path(tables_dir) if tables_dir else None
    keys = set()
    if tables_dir is None or not tables_dir.is_dir():
        return keys
    for table in sorted(tables_dir.glob(pattern)):
        try:
            _, head, rows = records.case_io.read_rows(table)
        except records.case_io.TableError:
            continue
        if "cstar" not in head:
            continue
        for _, row in rows:
            try:
                cstar = float(row["cstar"])
                K = float(row["force_factor"]) if "force_factor" in head else 1.0
            except ValueError:
                continue
            keys.add(_cell_key(None if cstar == 0 else K, cstar))
    return keys


def _read_folder(folder_dir, folder, study):
    recs, refused = records.read_all(folder_dir)
    for case, why in refused.items():
        study.refused[f"{folder}/{case}"] = why
    out = []
    for r in recs:
        try:
            out.append(coordinates(r, folder))
        except records.RecordError as err:
            study.refused[f"{folder}/{r.case}"] = str(err)
    return out


def load(transition_dir, dry_dir=None, tables_dir=TABLES_DIR):
    """Read the transition and dry-sensitivity folders (either may be None or absent) and
    check them against the campaign tables in `tables_dir` (None: no plan, nothing missing).
    Never raises on data: every problem goes to Study.problems."""
    transition_dir = Path(transition_dir) if transition_dir else None
    dry_dir = Path(dry_dir) if dry_dir else None
    cpu0 = time.process_time()
    study = Study(transition_dir=transition_dir, dry_dir=dry_dir)
    found = _read_folder(transition_dir, "transition", study) if transition_dir and transition_dir.is_dir() else []
    windows = [c.stall_t for c in found]
    if windows:
        counts = {w: windows.count(w) for w in set(windows)}
        study.stall_t = min(counts, key=lambda w: (-counts[w], math.inf if w is None else w))
    for c in found:
        (study.cases if c.stall_t == study.stall_t else study.reruns).append(c)
    if dry_dir and dry_dir.is_dir():
        study.dry_variants = _read_folder(dry_dir, "dry-sensitivity", study)
    # what the plan names and nothing holds
    have_t = {c.record.case for c in found} | {k.split("/", 1)[1] for k in study.refused if k.startswith("transition/")}
    have_d = {c.record.case for c in study.dry_variants} | {k.split("/", 1)[1] for k in study.refused
                                                           if k.startswith("dry-sensitivity/")}
    study.planned_cells = planned_cells(tables_dir)
    for name in planned_cases(tables_dir, TRANSITION_TABLES):
        if name not in have_t:
            study.missing.append(f"transition/{name}")
    if dry_dir is not None:
        for name in planned_cases(tables_dir, DRY_TABLES):
            if name not in have_d:
                study.missing.append(f"dry-sensitivity/{name}")
    study.problems += [(case, f"record refused: {why}") for case, why in sorted(study.refused.items())]
    missing = set(study.missing)
    for pattern, folder in ((TRANSITION_TABLES, "transition"), (DRY_TABLES, "dry-sensitivity")):
        if folder == "dry-sensitivity" and dry_dir is None:
            continue
        for table in sorted(Path(tables_dir).glob(pattern)) if tables_dir and Path(tables_dir).is_dir() else []:
            names = records.sweep_cases(table)
            study.tables.append((table.name, len(names), sum(f"{folder}/{n}" not in missing for n in names)))
    # consistency: one record per coordinate, one base calibration, one wet law, no friction overrides
    seen = {}
    for c in study.cases + study.reruns:
        seen.setdefault((c.K, c.cstar, c.seed, c.stall_t), []).append(c.key)
    for coords, keys in sorted(seen.items(), key=str):
        if len(keys) > 1:
            study.problems.append((", ".join(keys), f"same K, c*, seed and stall window {coords}: "
                                                    "one record per seed is allowed"))
    bases = {}
    for c in study.cases + study.reruns:
        if c.cstar > 0:
            bases.setdefault(((c.calibration or "").replace("+override", ""),
                              c.record.law), []).append(c.key)
    if len(bases) > 1:
        study.problems.append(("calibration", "transition records of different calibrations or wet laws: "
                               + "; ".join(f"{name} / {law}: {len(keys)} record(s), e.g. {keys[0]}"
                                           for (name, law), keys in sorted(bases.items(), key=str))))
    for c in study.cases + study.reruns:
        if c.overrides:
            study.problems.append((c.key, f"transition record with contact overrides {list(c.overrides)} "
                                          "(those belong in the dry-sensitivity folder)"))
    for c in study.dry_variants:
        if c.cstar != 0:
            study.problems.append((c.key, f"dry-sensitivity record at c* = {c.cstar:g} (allowed c* = 0)"))
    study.cpu_s = time.process_time() - cpu0
    return study


