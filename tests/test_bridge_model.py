"""Eqs. (3)-(7) of the paper, as printed and corrected (analysis/sweep/bridge_force.py), and their figure."""
import json
import math

import numpy as np
import pytest

import capillary_tables as ct
from analysis.sweep import bridge_force as bm
from conftest import REPO

R, GAMMA, VB = 3.55e-3, 0.0725, 1.0e-9


def test_printed_eq3_cancels_and_ignores_the_gap():
    out = bm.printed_model(0.0, VB, R, R, GAMMA)
    r_red = R / 2
    assert out["force_N"] == pytest.approx(math.pi * GAMMA * r_red * (out["r_I"] + out["r_II"]), rel=1e-12)
    assert bm.printed_model(5e-4, VB, R, R, GAMMA)["force_N"] == out["force_N"]      # eq. (6) is 0
    assert out["force_N"] < 0.1 * bm.fisher_force(R, GAMMA)


def test_printed_eq7_has_no_root_above_phi_00237():
    v_pair = 2 * 4 / 3 * math.pi * R ** 3
    assert bm.printed_model(0.0, 0.0237 * v_pair, R, R, GAMMA)["root"]
    assert not bm.printed_model(0.0, 0.0238 * v_pair, R, R, GAMMA)["root"]


def test_corrected_reproduces_fisher_in_small_volume_limit():
    f = bm.corrected_model(0.0, 1e-15, R, R, GAMMA)["force_N"]
    assert f == pytest.approx(bm.fisher_force(R, GAMMA), rel=0.01)
    # the printed prefactor r~ would give half of it: C2
    assert f / 2 == pytest.approx(math.pi * R * GAMMA, rel=0.01)


@pytest.mark.parametrize("gap", [0.0, 1e-5, 1e-4])
def test_corrected_agrees_with_laplace_young_tables(gap):
    """Toroidal (corrected) vs exact Laplace-Young bridge of the same volume and gap: within 5 %."""
    b = ct.bridge_at_gap(1.0, 9.44, gap / R)
    volume = b["V"] * R ** 3
    f_ly = b["F"] * 2 * math.pi * GAMMA * R
    assert bm.corrected_model(gap, volume, R, R, GAMMA)["force_N"] == pytest.approx(f_ly, rel=0.05)


def test_corrected_ruptures_at_lian_distance():
    s_c = bm.rupture_gap(VB)
    assert bm.corrected_model(0.99 * s_c, VB, R, R, GAMMA)["force_N"] > 0
    assert bm.corrected_model(1.01 * s_c, VB, R, R, GAMMA)["force_N"] == 0


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="volume"):
        bm.corrected_model(0.0, -1.0, R, R, GAMMA)


def test_figure_draws_the_models_and_the_yade_points(tmp_path):
    """The figure's curves are the models' forces (mN) and its markers the YADE points of the JSON."""
    pytest.importorskip("matplotlib")
    path = REPO / "results" / "bridge" / "two_spheres.json"
    data = json.loads(path.read_text())
    from analysis.sweep import figures
    fig = figures.force_separation_figure(str(path))
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    printed = lines["eq. (3)-(7) as printed"].get_ydata()
    assert np.ptp(printed) == 0 and printed[0] == pytest.approx(1e3 * bm.printed_model(0.0, VB, R, R, GAMMA)["force_N"])
    gaps_mm = lines["eq. (3)-(7) corrected (C1-C5), const. V"].get_xdata()
    corrected = lines["eq. (3)-(7) corrected (C1-C5), const. V"].get_ydata()
    assert corrected[0] == pytest.approx(1e3 * bm.corrected_model(0.0, VB, R, R, GAMMA)["force_N"])
    assert corrected[gaps_mm > 1e3 * 1.01 * bm.rupture_gap(VB)].max() == 0          # ruptured beyond s_c
    assert lines[r"Fisher $2\pi R\gamma$"].get_ydata()[0] == pytest.approx(1e3 * bm.fisher_force(R, GAMMA))
    markers = {"scholtes": "YADE Scholtès (tables)", "viscel": "YADE ViscElCap Willett_numeric",
               "hertz-adhesion": "YADE Hertz + adhesion"}
    for law, info in data["laws"].items():
        pts = [p for p in info["points"] if p["gap_m"] >= 0]
        line = lines[markers[law]]
        assert np.allclose(line.get_xdata(), [1e3 * p["gap_m"] for p in pts])
        assert np.allclose(line.get_ydata(), [1e3 * p["f_attr_N"] for p in pts])
    written = figures.fig_bridge_force(tmp_path, yade_json=path)
    assert [p.name for p in written] == ["fig_bridge_force.png", "fig_bridge_force.pdf"]
    assert (tmp_path / "fig_bridge_force.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
