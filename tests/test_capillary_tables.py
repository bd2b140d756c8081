"""Our Laplace-Young generator and the committed M(r=...) tables (pure Python, no YADE)."""
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, DEBIAN_PYTHON

import capillary_tables as ct

TABLES = REPO / "yade_scripts" / "capillary_tables"


def test_committed_tables_match_their_checksums():
    assert ct.check(str(TABLES)) == []


@pytest.mark.parametrize("gap_index,uc_index", [(0, 10), (0, 60), (0, 100), (7, 40), (20, 60), (40, 5)])
def test_regenerated_rows_match_committed_table(gap_index, uc_index):
    """A few suctions of M(r=1) recomputed from scratch: rel. 1e-6 (the file keeps 8 digits)."""
    tab = ct.YadeTable(str(TABLES / "M(r=1)"))
    gap, rows = tab.blocks[gap_index]
    if uc_index >= len(rows):
        pytest.skip("this suction has ruptured at this gap")
    row = rows[uc_index]
    b = ct.bridge_at_gap(1.0, row[1], gap)
    assert b is not None
    got = [b["V"], b["F"], b["delta1"], b["delta2"], b["nn11"], b["nn33"]]
    np.testing.assert_allclose(got, row[2:], rtol=1e-6, atol=1e-12)


def test_quadrature_agrees_with_solve_ivp():
    for r, u, d1 in [(1.0, 9.44, 22.0), (1.5, 50.0, 10.0), (10.0, 1000.0, 1.0), (1.0, 0.0, 30.0)]:
        b = ct.bridge(r, u, d1)
        iv = ct.bridge_ivp(r, u, d1)
        assert abs(b["dist"][0] - iv["dist"]) < 1e-9
        assert b["V"][0] == pytest.approx(iv["V"], rel=1e-8)
        assert b["F"][0] == pytest.approx(iv["F"], rel=1e-8)
        assert iv["rho_end"] == pytest.approx(iv["rho_right"], rel=1e-8)


def test_max_gap_matches_duriez_values():
    """writesCapFile.m quotes maxD for dz = 2e-6 finite differences; ours agree to 0.1 %."""
    ref = {1.0: 0.3995, 1.1: 0.3808, 1.25: 0.3567, 1.5: 0.3241, 2.0: 0.2772, 5.0: 0.1615}
    for r, d in ref.items():
        assert ct.max_gap(r) == pytest.approx(d, rel=1e-3)


def test_fisher_limit_at_contact():
    """Small bridges at contact pull with Fisher's 2 pi gamma R2 (F* -> 1)."""
    f = [ct.bridge_at_gap(1.0, u, 0.0)["F"] for u in (100.0, 500.0, 1493.0)]
    assert f[0] < f[1] < f[2] < 1.0
    assert f[2] > 0.98


def test_yade_interpolation_mirror_and_format_roundtrip(tmp_path):
    blocks, summary = ct.make_table(1.0, n_uc=6, n_dist=5, n_delta=120)
    path = tmp_path / "M(r=1)"
    path.write_text(ct.format_table(1.0, blocks))
    tab = ct.YadeTable(str(path))
    assert tab.r == 1.0 and len(tab.blocks) == 5 and tab.gaps[0] == 0.0
    g, rows = tab.blocks[1]
    u = rows[2, 1]
    np.testing.assert_allclose(tab.interpolate(g, u), rows[2, 2:])
    assert tab.interpolate(summary["maxD"] * 1.01, u)[1] == 0.0      # beyond the table: no bridge


def test_check_reports_missing_and_corrupt_files(tmp_path):
    copy = tmp_path / "tabs"
    shutil.copytree(TABLES, copy)
    with open(copy / "M(r=2)", "a") as fh:
        fh.write("0\n")
    os.remove(copy / "M(r=3)")
    problems = ct.check(str(copy))
    assert any("M(r=2)" in p and "SHA-256" in p for p in problems)
    assert any("M(r=3)" in p and "missing" in p for p in problems)


def test_cli_rejects_bad_grid(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "yade_scripts" / "capillary_tables.py"), "generate",
                           "--out", str(tmp_path), "--grid", "huge"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--grid must be one of" in proc.stderr


@pytest.mark.skipif(not os.path.exists(DEBIAN_PYTHON), reason="no Debian python3")
def test_runs_under_debian_python():
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import capillary_tables as ct; "
            "print(ct.bridge_at_gap(1.0, 9.44, 0.0)['V'])")
    proc = subprocess.run([DEBIAN_PYTHON, "-c", code, str(REPO / "yade_scripts")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout) == pytest.approx(0.0223415, rel=1e-5)
