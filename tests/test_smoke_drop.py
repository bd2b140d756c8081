"""The YADE path itself: a tiny real scene through `yade -n -x` writes what it should."""
import csv

import pytest

from conftest import REPO, requires_yade


@requires_yade
@pytest.mark.yade
def test_spheres_come_to_rest_on_the_floor(run_yade, tmp_path):
    run_yade(REPO / "yade_scripts" / "smoke_drop.py", "--out", tmp_path, "--n", 5, timeout=120)
    rows = list(csv.DictReader(open(tmp_path / "smoke.csv")))
    assert len(rows) == 5
    for row in rows:
        z, r = float(row["z_m"]), float(row["r_m"])
        # resting on the facet at z = 0: centre one radius up, within the overlap
        assert r * 0.9 < z < r * 1.01, row


@requires_yade
@pytest.mark.yade
def test_bad_option_is_refused(run_yade, tmp_path):
    proc = run_yade(REPO / "yade_scripts" / "smoke_drop.py", "--out", tmp_path, "--n", 0,
                    timeout=60, check=False)
    assert proc.returncode != 0
    assert "--n must be in [1, 100], got 0" in proc.stdout + proc.stderr
    assert not (tmp_path / "smoke.csv").exists()
