"""bench/dem_stiffness.py: the stiffness trade's verdicts under the criteria fixed before its runs
(the tables' headers), on committed records copied under the trade's case names."""
import json
import shutil

import pytest

from conftest import REPO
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


def test_the_vw_criterion_needs_the_counts_and_the_t90_range():
    ref = ["wall film"] * 5
    assert ds.vw_verdict(ref, ["wall film"] * 3 + ["arched"] * 2, [3.1, 3.2, 3.3, 3.4, 3.5], [3.3] * 3 + [None] * 2)[0]
    ok, why = ds.vw_verdict(ref, ["wall film"] * 2 + ["arched"] * 3, [3.1, 3.5], [3.3])
    assert not ok and why == ["arched 3/5 outside 0/5's interval", "wall film 2/5 outside 5/5's interval"]
    ok, why = ds.vw_verdict(ref, ref, [3.1, 3.5], [3.6, 3.6, 3.7])
    assert not ok and why[0].startswith("median t90 3.6 outside")


@pytest.fixture
def folders(tmp_path):
    """The trade's folders made of committed records: every scale a copy of the reference."""
    stiff, bm = tmp_path / "stiffness", tmp_path / "bridge-model"
    for s in ds.SEEDS:
        shutil.copytree(BM / f"VD-dry-s{s}", bm / f"VD-dry-s{s}")
        shutil.copytree(BM / f"VW-K14-c0.75-s{s}" if s == 5 else BM / f"VW-K14-c0.75-s{s}-x",
                        bm / f"VW-K14-c0.75-s{s}-e5")
        for e in ds.SCALES:
            shutil.copytree(DRY / f"K1-c0.00-s{s}", stiff / f"DRY-e{e:g}-s{s}")
            if e != 1.0:
                shutil.copytree(bm / f"VW-K14-c0.75-s{s}-e5", stiff / f"VW-K14-c0.75-e{e:g}-s{s}")
    return {"stiffness": str(stiff), "bridge-model": str(bm)}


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
