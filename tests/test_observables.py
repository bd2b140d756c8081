"""The three observables on synthetic records of known answer: a constant-rate discharge through
the paper's pyramid hopper (outlet 0.0425 m, section 0.073 m, hopper 0.1 m high)."""
import json

import numpy as np
import pytest

import fracosc
from analysis.alpha import observables
from analysis.core import records

B, W, H = 0.0425, 0.073, 0.1          # outlet, section width, hopper height (m), Fig. 1
H_BED = 0.205                         # bed height (m)
RHO = 700.0                           # bulk density (kg/m^3)


def width(z):
    """Width of the square cross-section at height z above the outlet (m)."""
    return np.where(z < H, B + (W - B) * np.clip(z, 0, H) / H, W)


def volume(h):
    """Volume below height h (m^3): the frustum of the pyramid hopper, then the section."""
    h = np.asarray(h, float)
    zh = np.minimum(h, H)
    k = (W - B) / H
    frustum = ((B + k * zh) ** 3 - B ** 3) / (3 * k)
    return frustum + W ** 2 * np.maximum(h - H, 0.0)


def height_of(v):
    """Inverse of `volume` (m)."""
    z = np.linspace(0, H_BED, 20001)
    return np.interp(v, volume(z), z)


def write_record(folder, T=1.0, dt=0.01, arch_at=None, name="synthetic-hopper", residue=0.0, t_end=None):
    """A constant-rate discharge emptying the bed in T s (or stopping at t = arch_at: an arch; or
    leaving the fraction `residue` of the bed stuck at T, recorded to t_end); returns the read Record."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.round(np.arange(0, (t_end or T) + dt / 2, dt), 10)
    v0 = float(volume(H_BED))
    q = v0 * (1 - residue) / T                          # constant volume rate (m^3/s)
    tt = np.minimum(t, arch_at) if arch_at else t
    v = np.clip(v0 - q * tt, residue * v0, None)
    h = height_of(v)
    mass = RHO * v
    n = np.round(3000 * v / v0)
    rows = ["t_s,h_m,mass_in_silo_kg,n_in_silo"] + [f"{a:.4f},{b:.9f},{c:.9f},{int(d)}"
                                                     for a, b, c, d in zip(t, h, mass, n)]
    (folder / "record.csv").write_text("\n".join(rows) + "\n")
    meta = {"case": name, "cstar": 0.0, "seed": 1, "h_bed_m": H_BED, "synthetic": True,
            "T_d_s": None if arch_at else T, "blocked": bool(arch_at),
            "outcome": "arched" if arch_at else "empty-with-residue" if residue else "empty",
            "sim_end_s": float(t[-1]), "yade_version": "none", "git_commit": "none", "status": "complete",
            "inputs": {"geometry": {"outlet_w_m": B, "section_w_m": W, "h_hopper_m": H}}}
    (folder / "meta.json").write_text(json.dumps(meta))
    return records.read_case(folder)


@pytest.fixture
def rec(tmp_path):
    return write_record(tmp_path / "case")


def test_mass_equivalent_loss_of_a_constant_rate_discharge_is_linear(rec):
    s = observables.series(rec, "mass")
    assert s["complete"] and s["y_end"] == pytest.approx(H_BED)
    line = H_BED * s["t"] / s["t_end"]
    assert np.max(np.abs(s["y"] - line)) < 1e-8 * H_BED
    # a straight line is eq. (8) with beta* = 0 at alpha = 1
    f = observables.fit_series(fracosc, s, profile=False)
    assert f["success"] and f["alpha"] > 0.999
    assert f["beta"] < 0.01 and f["rmse"] < 1e-4


def test_a_residue_on_the_walls_ends_the_mass_loss_at_the_discharged_fraction(tmp_path):
    """11 % of the bed stuck on wet walls: the mass loss ends at 0.89 h_bed and eq. (15) is imposed there
    (imposing h_bed, the fit would be refused); a residue within 1 % keeps h*(T) = h_bed."""
    rec = write_record(tmp_path / "wet", T=2.0, residue=0.11, t_end=3.0)
    assert rec.residue and rec.T == pytest.approx(2.0)
    s = observables.series(rec, "mass")
    assert s["complete"] and s["y_end"] == pytest.approx(0.89 * H_BED, rel=1e-6) and "stuck" in s["how"]
    f = observables.fit_series(fracosc, s, profile=False)
    assert f["success"] and f["alpha"] > 0.999                  # a straight line to its own end
    few = write_record(tmp_path / "few", T=2.0, residue=0.005, t_end=3.0)
    assert few.residue and observables.series(few, "mass")["y_end"] == H_BED


def test_free_surface_loss_shows_the_hopper_speed_up(rec):
    s = observables.series(rec, "surface")
    rate = np.diff(s["y"]) / np.diff(s["t"])            # dh*/dt (m/s)
    mid_h = 0.5 * (rec.h[:-1] + rec.h[1:])[:len(rate)]
    q = volume(H_BED) / 1.0
    in_section = mid_h > H + 0.005
    assert rate[in_section] == pytest.approx(q / W ** 2, rel=1e-3)
    # in the hopper the surface falls faster, by the ratio of the sections (2.95 at the outlet)
    low = (mid_h < 0.02) & (mid_h > 0.005)
    expected = (W / width(mid_h[low])) ** 2
    assert rate[low] / (q / W ** 2) == pytest.approx(expected, rel=0.03)
    assert (W / B) ** 2 == pytest.approx(2.95, abs=0.01)
    assert rate[low].max() > 2.0 * rate[in_section].mean()
    # so the curve is convex: less than half the loss at half the time, the mass-equivalent exactly half
    assert observables.shape(rec, "surface")["h_half"] < 0.45
    assert observables.shape(rec, "mass")["h_half"] == pytest.approx(0.5, abs=1e-6)


def test_section_observable_ends_when_the_surface_reaches_the_hopper(rec):
    s = observables.series(rec, "section")
    t_s = (volume(H_BED) - volume(H)) / volume(H_BED) * 1.0
    assert s["complete"]
    assert s["t_end"] == pytest.approx(t_s, abs=1e-3)
    assert s["y_end"] == pytest.approx(H_BED - H)
    assert s["t"][-1] < s["t_end"] and np.all(rec.h[:len(s["t"])] >= H)
    # linear in the section: constant speed q / W^2
    assert np.ptp(np.diff(s["y"]) / np.diff(s["t"])) < 1e-6


def test_late_window_is_re_zeroed_after_ten_percent_of_the_mass(rec):
    s = observables.series(rec, "mass", "late")
    gone = 1 - rec.mass / rec.mass[0]
    t0 = rec.t[np.flatnonzero(gone >= 0.1 - 1e-12)[0]]
    assert s["t0_s"] == pytest.approx(t0)
    assert s["t"][0] == 0 and s["y"][0] == 0
    assert s["t_end"] == pytest.approx(1.0 - t0)
    assert s["y_end"] == pytest.approx(H_BED * (1 - gone[rec.t == t0][0]))


def test_arched_record_is_a_partial_series(tmp_path):
    rec = write_record(tmp_path / "arch", T=1.0, arch_at=0.3)
    for name in observables.OBSERVABLES:
        s = observables.series(rec, name)
        assert not s["complete"]
        assert s["t"][-1] <= 0.3 + 0.011
    f = observables.fit_series(fracosc, observables.series(rec, "mass"), profile=False)
    assert f["complete"] is False and f["T"] >= 1.0 - 1e-9


def test_hopper_height_from_meta_and_the_paper(rec, tmp_path):
    assert observables.hopper_height(rec) == pytest.approx(H)
    meta = dict(rec.meta)
    meta.pop("inputs")
    other = write_record(tmp_path / "b")
    object.__setattr__(other, "meta", meta)
    assert observables.hopper_height(other) == pytest.approx(0.1)


def test_unknown_observable_and_window_refused(rec):
    with pytest.raises(ValueError, match="observable"):
        observables.loss(rec, "volume")
    with pytest.raises(ValueError, match="window"):
        observables.series(rec, "mass", "early")


def test_paper_match_names_the_linear_observable_on_a_linear_discharge(rec):
    m = observables.paper_match(fracosc, [rec])
    assert m["paper_h_half"] == pytest.approx(0.445, abs=0.002)
    per = m["observables"]
    assert per["mass"]["rmse_m"]["median"] < per["surface"]["rmse_m"]["median"]
    # the section series is linear too, but it ends at the hopper top, not at h_bed at T (eq. 15)
    assert per["section"]["rmse_m"]["median"] < per["surface"]["rmse_m"]["median"]
    assert m["best"] == "mass" and m["agrees"] is True
    assert "0.445 h_bed" in m["sentence"]


def _rows_and_fits(alphas, betas):
    rows, fits = [], {}
    for i, (a, b) in enumerate(zip(alphas, betas)):
        case = f"c{i}"
        rows.append({"case": case, "K": 1.0, "cstar": 0.1 * (i + 1), "seed": 1, "T_d_s": 1.0 + i,
                     "outcome": "empty"})
        f = {"success": True, "alpha": a, "beta": b, "alpha_at_bound": a >= 1 - 1e-6}
        fits[case] = {"fits": {n: {w: dict(f) for w in observables.WINDOWS} for n in observables.OBSERVABLES}}
    return rows, fits


def test_correlation_sentence_says_signal_only_when_there_is_one():
    rows, fits = _rows_and_fits([1.0] * 6, [1, 2, 3, 4, 5, 6])
    corrs = observables.correlations(rows, fits)
    beta = [c for c in corrs if c["param"] == "beta" and c["target"] == "cK"]
    assert all(c["rho"] == pytest.approx(1.0) and c["p"] < 0.01 for c in beta)
    text = observables.signal_sentence(corrs)
    assert "alpha: no correlation defined" in text and "beta* carries a cohesion signal" in text
    # alphas at the bound differing only in the optimiser's last digits carry no rank information
    rows, fits = _rows_and_fits([1 - 1e-13 * k for k in range(6)], [3, 1, 4, 1, 5, 2])
    corrs = observables.correlations(rows, fits)
    assert all(c["rho"] is None for c in corrs if c["param"] == "alpha")
    rows, fits = _rows_and_fits([0.8, 0.82, 0.79, 0.81, 0.80, 0.83], [3, 1, 4, 1, 5, 2])
    text = observables.signal_sentence(observables.correlations(rows, fits))
    assert "alpha carries no cohesion signal" in text and "beta* carries no cohesion signal" in text


def test_cell_table_median_and_spread():
    rows, fits = _rows_and_fits([0.8, 0.9], [1.0, 3.0])
    for r in rows:
        r["cstar"] = 0.5
    cell = observables.cell_table(rows, fits)[0]
    got = cell["observables"]["mass"]["late"]
    assert got["n_fitted"] == 2 and got["alpha"]["median"] == pytest.approx(0.85)
    assert got["beta"]["min"] == 1.0 and got["beta"]["max"] == 3.0 and cell["cK"] == 0.5


def test_cli_observable_matches_the_analysis(rec, capsys):
    from fracosc import __main__ as cli
    path = rec.path / "record.csv"
    for name in observables.OBSERVABLES:
        t, y, h_bed, T, h_end = cli.observable_loss(path, name)
        s = observables.series(rec, name)
        n = len(s["t"])
        assert h_bed == pytest.approx(H_BED)
        assert y[:n] == pytest.approx(s["y"], abs=1e-9)
        if name == "section":
            assert T == pytest.approx(s["t_end"]) and h_end == pytest.approx(H_BED - H) and len(t) == n
    assert cli.main(["fit", str(path), "--observable", "mass", "--mass-col", "mass_in_silo_kg"]) == 2
    assert "not both" in capsys.readouterr().err
    assert cli.main(["fit", str(path), "--observable", "section", "--h-hopper", "0.5"]) == 2


# ----------------------------------------------------------------------------- the figure
def _fit(alpha, beta, lo2, hi2):
    return {"success": True, "alpha": alpha, "alpha_lo2": alpha - 0.01, "alpha_hi2": min(alpha + 0.01, 1.0),
            "beta": beta, "beta_lo2": lo2, "beta_hi2": hi2}


def test_beta_identified_only_with_a_closed_interval_off_the_bounds():
    from analysis.alpha.render import beta_identified
    assert beta_identified(_fit(0.95, 0.1, 0.05, 0.2))
    assert beta_identified(_fit(0.95, 0.05, 0.0, 0.15))            # an upper bound: drawn to the frame
    assert not beta_identified(_fit(1.0, 3.9e-24, 0.0, 1e4))       # at its bound 0, interval to the cap
    assert not beta_identified(_fit(0.99, 0.04, 0.0, 1e4))         # interval open upwards
    assert not beta_identified(_fit(0.99, 0.1, 1e-6, 1.0))         # six decades wide


def test_figure_marks_an_unidentified_beta_on_the_frame_without_a_bar(tmp_path, monkeypatch):
    """beta* axis spans the identified intervals only; an unidentified beta* is an open marker on the
    frame (no error bar over many decades); observables without a usable fit are named."""
    from analysis.alpha import render
    got = {}
    monkeypatch.setattr(render, "save_figure", lambda fig, d, name: got.setdefault(name, fig) and [])
    recs = {f"r{i}": {"cK": cK, "section": {"late": f}, "mass": {"late": {"success": False}}}
            for i, (cK, f) in enumerate([(0.0, _fit(1.0, 3.9e-24, 0.0, 1e4)), (0.5, _fit(0.97, 0.1, 0.05, 0.2)),
                                         (1.0, _fit(0.96, 0.15, 0.0, 0.3))])}
    render.figure({"records": recs, "cells": []}, tmp_path)
    fig = got["fig_alpha_beta_observables"]
    ax_a, ax_b = fig.axes[:2]
    assert ax_b.get_yscale() == "linear" and ax_b.get_ylim()[1] == pytest.approx(1.1 * 0.3)
    bars = [seg for coll in ax_b.collections for seg in coll.get_segments()]
    assert len(bars) == 2                       # the two identified ones; none for the unidentified
    legend = " ".join(t.get_text() for t in ax_a.get_legend().get_texts()) + ax_a.get_legend().get_title().get_text()
    assert "beta* not identified (1 fits" in legend and "'mass' late" in legend
    labels = [t.get_text() for t in ax_b.get_xticklabels()]
    assert labels[0].startswith("0") and len(set(labels)) == len(labels)
