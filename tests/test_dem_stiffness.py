"""bench/dem_stiffness.py: the stiffness trade's verdicts under the criteria fixed before its runs
(the tables' headers), on committed records copied under the trade's case names."""
import json
import shutil

import pytest

from conftest import REPO
from analysis.core.classify import Label
from bench import dem_stiffness as ds

BM = REPO / "results" / "bridge-model"
DRY = REPO / "results" / "transition"


def test_counts_within_the_reference_interval():
    # 5 of 5 -> [0.478, 1]: 3, 4, 5 of 5 agree, 2 does not; 0 of 5 -> [0, 0.522]: at most 2
    assert [ds.counts_within(k, 5, 5) for k in range(6)] == [False, False, False, True, True, True]
    assert [ds.counts_within(k, 0, 5) for k in range(6)] == [True, True, True, False, False, False]


def test_the_dry_criterion_is_three_percent_of_the_median():
    ok, change = ds.dry_verdict([1.0, 0.98, 0.97, 0.99, 0.97], [1.0, 1.01, 1.0, 1.02, 1.0])
    assert ok and change == pytest.approx(1.0 / 0.98 - 1)
    assert not ds.dry_verdict([1.0] * 5, [1.031] * 5)[0]


def labels(outcomes, t90):
    return [Label(case="c", outcome=o, residue=0.1, t90=t) for o, t in zip(outcomes, t90)]


def test_the_cell_criterion_needs_the_counts_and_the_t90_range():
    ref = labels(["wall film"] * 5, [3.1, 3.2, 3.3, 3.4, 3.5])
    assert ds.cell_verdict(ref, labels(["wall film"] * 3 + ["arched"] * 2, [3.3] * 3 + [None] * 2))[0]
    ok, why = ds.cell_verdict(ref, labels(["wall film"] * 2 + ["arched"] * 3, [3.3] * 2 + [None] * 3))
    assert not ok and why == ["arched 3/5 outside 0/5's interval", "wall film 2/5 outside 5/5's interval"]
    ok, why = ds.cell_verdict(ref, labels(["wall film"] * 5, [3.6, 3.6, 3.7, 3.6, 3.6]))
    assert not ok and why == ["median t90 3.6 outside the reference's 3.1-3.5 s"]


@pytest.fixture
def folders(tmp_path):
    """The trade's folders made of committed records: every scale a copy of the reference."""
    stiff, bm, k5 = tmp_path / "stiffness", tmp_path / "bridge-model", tmp_path / "wall-bridge-every"
    for s in ds.SEEDS:
        shutil.copytree(BM / f"VD-dry-s{s}", bm / f"VD-dry-s{s}")
        shutil.copytree(BM / f"VW-K14-c0.75-s{s}" if s == 5 else BM / f"VW-K14-c0.75-s{s}-x",
                        k5 / f"VW-K14-c0.75-s{s}-e5")
        for e in ds.SCALES:
            shutil.copytree(DRY / f"K1-c0.00-s{s}", stiff / f"DRY-e{e:g}-s{s}")
            if e != 1.0:
                shutil.copytree(k5 / f"VW-K14-c0.75-s{s}-e5", stiff / f"VW-K14-c0.75-e{e:g}-s{s}")
    return {"stiffness": str(stiff), "bridge-model": str(bm), "wall-bridge-every": str(k5)}


def test_a_scale_equal_to_the_reference_is_usable_and_a_slower_dry_one_is_not(folders, tmp_path):
    table, verdicts = ds.rows(folders)
    assert len(table) == 6 and all(r[3] == "5" for r in table)
    assert verdicts[0].startswith("- e_scale 0.25: usable by the campaigns; dry T_d +0.0 % (pass")
    for s in ds.SEEDS:                       # e_scale 1/16: every dry T_d 5 % longer
        path = tmp_path / "stiffness" / f"DRY-e0.0625-s{s}" / "meta.json"
        meta = json.loads(path.read_text())
        meta["T_d_s"] = round(1.05 * meta["T_d_s"], 6)
        path.write_text(json.dumps(meta))
    _, verdicts = ds.rows(folders)
    assert verdicts[1].startswith("- e_scale 0.0625: an option only") and "dry T_d +5.0 % (fail" in verdicts[1]


def test_missing_records_leave_the_verdict_open(folders, tmp_path):
    shutil.rmtree(tmp_path / "stiffness" / "VW-K14-c0.75-e0.25-s3")
    table, verdicts = ds.rows(folders)
    assert table[4][3] == "4 (1 missing)" and verdicts[0].startswith("- e_scale 0.25: open;")


def test_the_k5_check_passes_on_copies_of_its_reference_and_is_open_without_records(tmp_path):
    from bench import dem_wall_bridge_every as wb
    k5 = tmp_path / "k5"
    for x in (1.5, 10.5):
        for ref, new in zip(wb.REFERENCE[x], wb.K5[x]):
            shutil.copytree(BM / ref, k5 / new)
    table, verdicts = wb.rows(k5, BM)
    assert [r[1] for r in table] == ["5"] * 4 and table[0][3:] == table[1][3:]
    assert verdicts == ["- c*K 1.5: the same physics (pass)", "- c*K 10.5: the same physics (pass)"]
    shutil.rmtree(k5 / wb.K5[10.5][0])
    assert wb.rows(k5, BM)[1][1] == "- c*K 10.5: open (1 of 5 records missing)"
