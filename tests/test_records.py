"""The DEM record reader: valid synthetic records pass, malformed ones are refused clearly."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from analysis.core import records

DATA = Path(__file__).resolve().parent / "data" / "synthetic"


def test_synthetic_records_are_read():
    recs, refused = records.read_all(DATA)
    assert refused == {}
    by_case = {r.case: r for r in recs}
    assert [r.cstar for r in recs] == sorted(r.cstar for r in recs)
    dry = by_case["synthetic-cstar-0"]
    assert dry.T_d == pytest.approx(0.90) and dry.T == dry.T_d and not dry.blocked
    assert dry.h_bed == pytest.approx(0.215)
    assert dry.wall_stress is not None and np.all(np.diff(dry.wall_stress.z) > 0)
    blocked = by_case["synthetic-cstar-1"]
    assert blocked.blocked and blocked.T_d is None and blocked.T == pytest.approx(2.0)
    assert all(r.meta["synthetic"] for r in recs)


def _copy(tmp_path, case="synthetic-cstar-0"):
    dest = tmp_path / case
    shutil.copytree(DATA / case, dest)
    return dest


def _edit_meta(**changes):
    def mutate(case_dir):
        meta = json.loads((case_dir / "meta.json").read_text())
        for key, value in changes.items():
            if value is KeyError:
                del meta[key]
            else:
                meta[key] = value
        (case_dir / "meta.json").write_text(json.dumps(meta))
    return mutate


def _edit_csv(fn):
    def mutate(case_dir):
        lines = (case_dir / "record.csv").read_text().splitlines()
        (case_dir / "record.csv").write_text("\n".join(fn(lines)) + "\n")
    return mutate


MALFORMED = {
    "no meta": (lambda d: (d / "meta.json").unlink(), "meta.json", "missing"),
    "no record": (lambda d: (d / "record.csv").unlink(), "record.csv", "missing"),
    "bad json": (lambda d: (d / "meta.json").write_text("{cstar: 0"), "meta.json", "not valid JSON"),
    "status running": (_edit_meta(status="running"), "meta.json", "status is 'running'"),
    "no status": (_edit_meta(status=KeyError), "meta.json", "missing keys ['status']"),
    "cstar out of range": (_edit_meta(cstar=1.5), "meta.json", "cstar=1.5"),
    "T_d null not blocked": (_edit_meta(T_d_s=None), "meta.json", "T_d_s=None"),
    "blocked with T_d": (_edit_meta(blocked=True), "meta.json", "must be null"),
    "missing column": (_edit_csv(lambda ls: [ls[0].replace("h_m", "height")] + ls[1:]),
                       "record.csv", "missing columns ['h_m']"),
    "not a number": (_edit_csv(lambda ls: ls[:3] + [ls[3].replace(ls[3].split(",")[1], "abc")] + ls[4:]),
                     "record.csv", "line 4, column 'h_m': 'abc' is not a number"),
    "nan": (_edit_csv(lambda ls: ls[:3] + [ls[3].replace(ls[3].split(",")[2], "nan")] + ls[4:]),
            "record.csv", "not finite"),
    "truncated row": (_edit_csv(lambda ls: ls[:-1] + [ls[-1].rsplit(",", 1)[0]]),
                      "record.csv", "truncated file"),
    "time goes back": (_edit_csv(lambda ls: ls[:5] + [ls[3]] + ls[6:]), "record.csv", "not strictly increasing"),
    "ends before T_d": (_edit_csv(lambda ls: ls[:40]), "record.csv", "incomplete record"),
    "too few rows": (_edit_csv(lambda ls: ls[:3]), "record.csv", "need at least"),
    "negative height": (_edit_csv(lambda ls: ls[:2] + ["0.0100,-0.1,2.9,2900"] + ls[3:]), "record.csv",
                        "h_m=-0.1"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_record_is_refused_naming_file_and_problem(tmp_path, name):
    mutate, filename, phrase = MALFORMED[name]
    case_dir = _copy(tmp_path)
    mutate(case_dir)
    with pytest.raises(records.RecordError) as info:
        records.read_case(case_dir)
    message = str(info.value)
    assert str(case_dir / filename) in message
    assert phrase in message
    assert isinstance(info.value, ValueError)


def test_read_all_refuses_bad_case_and_keeps_the_others(tmp_path):
    good = _copy(tmp_path, "synthetic-cstar-0.25")
    bad = _copy(tmp_path, "synthetic-cstar-0")
    _edit_meta(status="crashed")(bad)
    (tmp_path / "logs").mkdir()                       # not a case: ignored
    recs, refused = records.read_all(tmp_path)
    assert [r.case for r in recs] == [good.name]
    assert list(refused) == [bad.name] and "crashed" in refused[bad.name]


def test_bad_wall_stress_keeps_the_record_and_says_why(tmp_path):
    case_dir = _copy(tmp_path)
    (case_dir / "wall_stress.csv").write_text("z_m,sigma_n_Pa\n0.1,oops\n")
    rec = records.read_case(case_dir)
    assert rec.wall_stress is None
    assert "wall_stress.csv" in rec.wall_stress_problem and "'oops' is not a number" in rec.wall_stress_problem


def test_missing_wall_stress_is_fine(tmp_path):
    rec = records.read_case(_copy(tmp_path, "synthetic-cstar-0.25"))
    assert rec.wall_stress is None and rec.wall_stress_problem is None


def test_sweep_table_cases(tmp_path):
    table = tmp_path / "sweep.table"
    table.write_text("# c* sweep\ndescription cstar seed\ncstar-0 0 1\n\ncstar-0.25 0.25 1\n")
    assert records.sweep_cases(table) == ["cstar-0", "cstar-0.25"]
    assert records.sweep_cases(tmp_path / "absent.table") == []


def test_time_scale_stops_where_the_silo_is_nearly_empty(tmp_path):
    # a few stuck spheres after the bulk has left (an 'empty-with-residue' case): t* ends
    # at the first sample with <= 1 % of the spheres, and later samples are not fitted
    case_dir = _copy(tmp_path, "synthetic-cstar-0.25")
    lines = (case_dir / "record.csv").read_text().splitlines()
    k = 100                                             # line index: t = 1.98 s
    t_k = float(lines[k].split(",")[0])
    lines = lines[:k] + [f"{t:.4f},0.1037,0.001,5" for t in np.arange(t_k, 3.06, 0.02)]
    (case_dir / "record.csv").write_text("\n".join(lines) + "\n")
    rec = records.read_case(case_dir)
    assert rec.residue and rec.T_d == pytest.approx(3.0) and rec.T == pytest.approx(t_k)
    assert rec.t[rec.window].max() < t_k and rec.n[rec.window].min() > 30
    clean = records.read_case(DATA / "synthetic-cstar-0.25")       # emptied to the last sphere
    assert not clean.residue and clean.T == clean.T_d and clean.t[clean.window].max() == pytest.approx(clean.T_d)
    blocked = records.read_case(DATA / "synthetic-cstar-1")
    assert blocked.window.all() and not blocked.residue


def test_stalls_count_restarts_not_the_final_arrest():
    """Intermittency: a stall is >= 0.05 s without an exit followed by a restart."""
    from analysis.core.records import stalls
    t = np.round(np.arange(0, 3.0, 0.01), 2)
    n = np.full(len(t), 100.0)
    flow = (t < 0.5) | ((t >= 0.8) & (t < 1.0)) | ((t >= 1.03) & (t < 1.5))
    n = 100 - np.cumsum(flow)                              # one sphere per sample while flowing
    s = stalls(t, n)
    assert s["n"] == 1 and s["durations_s"] == [pytest.approx(0.31)]   # 0.49 -> 0.80; 0.03 s gap ignored
    # flowing from the first exit (0.01) to the last (1.49); the wait before the first exit is the start-up
    assert s["fraction"] == pytest.approx(0.31 / 1.48, rel=1e-3) and s["startup_s"] == pytest.approx(0.01)
    assert stalls(t, np.full(len(t), 5.0))["n"] == 0                  # no exit at all: arched from t = 0
