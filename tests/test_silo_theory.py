"""Silo theory: the slice ODE against closed forms, the switch, Table 1 and b_crit."""
import math

import numpy as np
import pytest

from analysis.core import paper, silo_theory as st

DRY = paper.table1_row("dry")


def test_fig1_geometry():
    g = st.Geometry()
    assert g.theta_deg == pytest.approx(math.degrees(math.atan(0.01525 / 0.1)))
    assert g.h_apex == pytest.approx(paper.H_SI_M, abs=5e-4)   # paper: h_si = 13.9 cm


@pytest.mark.parametrize("kwargs, name", [({"hopper": "cone"}, "hopper"), ({"b_outlet": 0.1}, "b_outlet"),
                                          ({"h_hopper": 0.0}, "h_hopper")])
def test_bad_geometry(kwargs, name):
    with pytest.raises(ValueError, match=name):
        st.Geometry(**kwargs)


def test_geometry_from_meta():
    assert st.geometry_from_meta({"hopper": "wedge"}).hopper == "wedge"
    g = st.geometry_from_meta({"hopper": {"type": "pyramid", "b_outlet_m": 0.04}})
    assert g.b_outlet == 0.04 and g.source == "meta.json"
    with pytest.raises(ValueError, match="hopper"):
        st.geometry_from_meta({"hopper": "funnel"})


def _profile(hopper="pyramid", h_bed=0.3):
    return st.wall_stress_profile(st.Geometry(hopper), h_bed, DRY.rho_b, DRY.phi_deg, DRY.delta_deg,
                                  DRY.phi_w_deg)


def test_vertical_section_is_janssen():
    prof = _profile()
    gamma, W = DRY.rho_b * paper.G, paper.W_SECTION_M
    mu_K = math.tan(math.radians(DRY.phi_w_deg)) * prof.K
    above = prof.z > prof.geometry.h_hopper * (1 + 1e-9)
    depth = 0.3 - prof.z[above]
    janssen = gamma * W / (4 * mu_K) * (1 - np.exp(-4 * mu_K * depth / W))
    np.testing.assert_allclose(prof.sigma_v[above], janssen, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(prof.sigma_n[above], prof.K * janssen, rtol=1e-6, atol=1e-6)


def test_pyramid_hopper_is_the_closed_form_slice():
    # h from the apex: sigma_v = gamma h/(n-1) (1 - (h/h_t)**(n-1)) + sigma_t (h/h_t)**n,
    # n = 2 (K_h (1 + mu_w/tan(theta)) - 1) for four inclined walls (m = 1)
    prof = _profile()
    g = prof.geometry
    tan_t = math.tan(math.radians(g.theta_deg))
    n = 2 * (prof.K_h * (1 + math.tan(math.radians(DRY.phi_w_deg)) / tan_t) - 1)
    gamma = DRY.rho_b * paper.G
    i_t = np.flatnonzero(np.isclose(prof.z, g.h_hopper))
    sigma_t = prof.sigma_v[i_t[0]]
    inside = prof.z <= g.h_hopper
    h, h_t = prof.z[inside] + g.h_apex, g.h_hopper + g.h_apex
    closed = gamma * h / (n - 1) * (1 - (h / h_t) ** (n - 1)) + sigma_t * (h / h_t) ** n
    np.testing.assert_allclose(prof.sigma_v[inside][:-1], closed[:-1], rtol=1e-6)


@pytest.mark.parametrize("hopper", st.HOPPERS)
def test_switch_peak_at_the_transition(hopper):
    prof = _profile(hopper)
    i_t = np.flatnonzero(np.isclose(prof.z, prof.geometry.h_hopper))
    assert len(i_t) == 2
    assert prof.sigma_v[i_t[0]] == pytest.approx(prof.sigma_v[i_t[1]])        # sigma_v continuous
    assert prof.sigma_n[i_t[0]] / prof.sigma_n[i_t[1]] == pytest.approx(prof.K_h / prof.K)
    assert prof.sigma_n.argmax() == i_t[0]                                      # the peak is the switch
    assert prof.K_h > 1 > prof.K


def test_hopper_K_limits():
    # a frictionless wall: eps = 0, K_h = (1 + sin d)/(1 - sin d cos 2 theta)
    d = math.radians(43)
    assert st.hopper_K(43, 1e-9, 10) == pytest.approx((1 + math.sin(d)) / (1 - math.sin(d) * math.cos(math.radians(20))))
    with pytest.raises(ValueError, match="phi_w_deg"):
        st.hopper_K(30, 35, 10)


def test_fill_only_in_the_hopper():
    prof = _profile(h_bed=0.05)
    assert prof.z.max() == pytest.approx(0.05) and prof.sigma_v[-1] == pytest.approx(0.0)


def test_table1_gamma_and_arch_stress():
    for r in st.table1_recomputed():
        p = r["paper"]
        assert r["gamma"] == pytest.approx(p.gamma, abs=6.0)          # printed to 0.01 kN/m^3
        assert p.sigma_cs / r["sigma_cs_H1"] == pytest.approx(1.009, abs=0.002)


def test_b_crit_constructions():
    rows = {r["material"]: r for r in st.table1_recomputed()}
    nat, wet = rows["natural wet"], rows["wet"]
    b_si = paper.B_OUTLET_M
    assert nat["b_crit_const"] == pytest.approx(b_si * 271.0 / 358.0)
    assert wet["b_crit_const"] == pytest.approx(b_si * 484.0 / 427.0)
    assert nat["b_crit_prop"] is None and wet["b_crit_prop"] is None      # proportional lines never cross
    for r in (nat, wet):
        c0, a = r["flow_function_implied"]
        p = r["paper"]
        assert c0 + a * p.sigma_1 == pytest.approx(p.sigma_cp)           # passes through Table 1
        assert st.b_crit_lines(b_si, p.sigma_1, p.sigma_cs, c0, a) == pytest.approx(r["b_crit_paper"])
    # verdict of the paper: mass flow at 11.06 %, arching at 27.40 % through b_si
    assert nat["b_crit_const"] < b_si < wet["b_crit_const"]


def test_mohr_coulomb_strength():
    assert st.sigma_c_mohr_coulomb(1.0, 0.0) == pytest.approx(2.0)
    assert st.sigma_c_from_delta(500.0, 40.0, 40.0) == 0.0


def test_geometry_from_yade_meta_layout():
    meta = {"hopper": "wedge", "inputs": {"geometry": {"outlet_w_m": 0.04, "section_w_m": 0.07,
                                                       "h_hopper_m": 0.1}}}
    g = st.geometry_from_meta(meta)
    assert (g.hopper, g.b_outlet, g.w_section, g.h_hopper, g.source) == ("wedge", 0.04, 0.07, 0.1, "meta.json")


def test_dem_over_theory_ratio():
    prof = _profile(h_bed=0.2)
    z = np.array([0.03, 0.06, 0.15, 0.18, 0.25])             # 0.25 m is above the bed: ignored
    theory = np.interp(z, prof.z[prof.z <= 0.1], prof.sigma_n[prof.z <= 0.1])
    theory[2:] = np.interp(z[2:], prof.z[prof.z > 0.1], prof.sigma_n[prof.z > 0.1])
    ratios = st.dem_over_theory(prof, z, np.array([2, 2, 3, 3, 100]) * theory)
    assert ratios == {"hopper": pytest.approx(2.0), "section": pytest.approx(3.0)}


def _beverloo_rates(b, C=0.6, b0=0.009, rho_b=751.0):
    return C * rho_b * math.sqrt(paper.G) * (np.asarray(b) - b0) ** 2.5


def test_beverloo_fit_recovers_the_law_and_needs_three_widths():
    b = np.repeat([0.035, 0.0425, 0.05, 0.06], 2)
    f = st.beverloo_fit(b, _beverloo_rates(b), 751.0)
    assert f["b0_m"] == pytest.approx(0.009, rel=1e-9) and f["C"] == pytest.approx(0.6, rel=1e-9)
    assert f["rms_rel"] < 1e-9 and (f["n"], f["widths"]) == (8, 4)
    assert st.beverloo_fit([0.035, 0.035, 0.05], _beverloo_rates([0.035, 0.035, 0.05]), 751.0) is None


@pytest.mark.parametrize("noise", [0.03, 0.10])
def test_beverloo_b0_interval_covers_the_truth(noise):
    """On synthetic rates of known b0 with a seed-to-seed scatter like the campaign's (3-10 % of the rate),
    5 cases at each of 4 widths: the 68 % interval holds b0 in 68 % of 600 draws (binomial sd 1.9 %)."""
    rng = np.random.default_rng(3)
    b = np.repeat([0.035, 0.0425, 0.05, 0.06], 5)
    hits = [(f := st.beverloo_fit(b, _beverloo_rates(b) * (1 + noise * rng.standard_normal(b.size)), 751.0))["lo"]
            <= 0.009 <= f["hi"] for _ in range(600)]
    assert 0.62 < np.mean(hits) < 0.74
