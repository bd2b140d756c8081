"""Jenike's construction (analysis/jenike/theory.py) on materials with known answers, its intervals' coverage,
b_crit, and bad input."""
import math

import numpy as np
import pytest

from analysis.jenike import theory as jenike
from analysis.core import silo_theory


def _exact_locus(c, phi_deg, sigma_pre, fractions=(0.25, 0.5, 0.75), label=""):
    """Failure points on tau = c + tan(phi) sigma, pre-shear point on the locus at sigma_pre."""
    mu = math.tan(math.radians(phi_deg))
    s = [f * sigma_pre for f in fractions]
    return jenike.YieldLocus(sigma_pre, c + mu * sigma_pre, tuple(s), tuple(c + mu * x for x in s), label=label)


def test_preshear_point_on_the_locus_gives_the_circle_tangent_there():
    c, phi, s_pre = 300.0, 35.0, 1500.0
    L = _exact_locus(c, phi, s_pre)
    mu = math.tan(math.radians(phi))
    r = jenike.mohr(*jenike.line_fit(L.sigma, L.tau)[:2], L.sigma_pre, L.tau_pre)
    p = s_pre + L.tau_pre * mu                     # centre on the normal to the locus at the point
    R = L.tau_pre * math.sqrt(1 + mu * mu)
    # a point on the locus is a double root of the tangency condition: sqrt(rounding) ~ 1e-8 relative
    assert r["sigma_1"] == pytest.approx(p + R, rel=1e-6)
    assert r["sigma_2"] == pytest.approx(p - R, rel=1e-6)
    assert r["delta_deg"] == pytest.approx(math.degrees(math.asin(R / p)), rel=1e-6)
    assert r["sigma_c"] == pytest.approx(2 * c * math.cos(math.radians(phi)) / (1 - math.sin(math.radians(phi))))
    assert r["phi_i_deg"] == pytest.approx(phi)


def test_cohesionless_material_has_no_strength_and_delta_equals_phi():
    L = _exact_locus(0.0, 32.0, 1000.0)
    (res,), _, _ = jenike.analyse_loci([L])
    assert res.ok and abs(res.values["sigma_c"]) < 1e-6
    assert res.values["delta_deg"] == pytest.approx(32.0, abs=1e-9)


@pytest.mark.parametrize("phi, delta", [(30.0, 40.0), (25.0, 45.0), (38.0, 39.0)])
def test_agrees_with_the_effective_locus_construction_of_silo_theory(phi, delta):
    """A circle (p, R = p sin delta) and a locus of angle phi tangent to it (silo_theory's sigma_c):
    the pre-shear point at the tangent point gives back sigma_1, delta and sigma_c."""
    p = 2000.0
    R = p * math.sin(math.radians(delta))
    sigma_1 = p + R
    sigma_c = silo_theory.sigma_c_from_delta(sigma_1, phi, delta)
    f = math.radians(phi)
    c = sigma_c * (1 - math.sin(f)) / (2 * math.cos(f))
    s_t, t_t = p - R * math.sin(f), R * math.cos(f)     # the tangent point on the circle
    L = _exact_locus(c, phi, s_t)
    assert L.tau_pre == pytest.approx(t_t, rel=1e-9)
    r = jenike.mohr(c, math.tan(f), s_t, t_t)
    assert r["sigma_1"] == pytest.approx(sigma_1, rel=1e-6)
    assert r["delta_deg"] == pytest.approx(delta, rel=1e-6)
    assert r["sigma_c"] == pytest.approx(sigma_c, rel=1e-9)


def test_steady_point_below_the_locus_takes_the_circle_tangent_left_of_it():
    """tau = sigma (c = 0, phi 45 deg), steady point (1000, 900) Pa: the circles through it tangent to
    the locus are centred at 1384 and 2616 Pa; the first touches at 692 Pa (left of the point)."""
    r = jenike.mohr(0.0, 1.0, 1000.0, 900.0)
    p = 2000.0 - math.sqrt(4e6 - 2 * (1e6 + 0.81e6))
    assert p == pytest.approx(1383.56, abs=0.01)
    assert r["sigma_1"] == pytest.approx(p * (1 + math.sqrt(0.5)), rel=1e-9)
    assert r["delta_deg"] == pytest.approx(45.0, rel=1e-9)


def test_steady_point_above_the_locus_is_put_on_it():
    c, mu, s_pre = 100.0, math.tan(math.radians(30.0)), 1000.0
    on = jenike.mohr(c, mu, s_pre, c + mu * s_pre)
    above = jenike.mohr(c, mu, s_pre, 1.2 * (c + mu * s_pre))
    below = jenike.mohr(c, mu, s_pre, 0.9 * (c + mu * s_pre))
    assert above["on_locus"] and not below["on_locus"]
    for k in ("sigma_1", "sigma_c", "delta_deg"):
        assert above[k] == pytest.approx(on[k], rel=1e-6)
    assert below["sigma_1"] < on["sigma_1"]


def test_a_locus_that_does_not_rise_is_flagged():
    flat = jenike.YieldLocus(1000.0, 500.0, (200.0, 400.0, 600.0), (600.0, 500.0, 400.0), label="falls")
    (res,), _, _ = jenike.analyse_loci([flat])
    assert not res.ok and res.label == "falls"
    assert jenike.flow_function([res]) is None


@pytest.mark.slow
def test_intervals_cover_the_truth_on_noisy_loci():
    """3 loci x 3 points with shear-box-like noise (60 Pa on tau, 30 Pa on the steady tau_pre, which
    lies 10 % below the peak locus as in a dense sample): the 68 % intervals (value +- se) of sigma_1,
    sigma_c and delta cover the truth in 68 % of 300 replicates (binomial 3-sigma band + 0.03)."""
    c, phi, noise, noise_pre = 200.0, 33.0, 60.0, 30.0
    mu = math.tan(math.radians(phi))
    pres = (500.0, 1000.0, 1500.0)
    truth = [jenike.mohr(c, mu, s, 0.9 * (c + mu * s)) for s in pres]
    rng = np.random.default_rng(1)
    hits, n = {"sigma_1": 0, "sigma_c": 0, "delta_deg": 0}, 0
    for _ in range(300):
        loci = []
        for s_pre in pres:
            s = np.array([0.25, 0.5, 0.75]) * s_pre
            loci.append(jenike.YieldLocus(s_pre, 0.9 * (c + mu * s_pre) + noise_pre * rng.standard_normal(),
                                          tuple(s), tuple(c + mu * s + noise * rng.standard_normal(3)),
                                          tau_pre_se=noise_pre))
        res, _, _ = jenike.analyse_loci(loci, draws=600, seed=int(rng.integers(1 << 30)))
        for r, t in zip(res, truth):
            if not r.ok:
                continue
            n += 1
            for k in hits:
                hits[k] += abs(r.values[k] - t[k]) <= r.se[k]
    assert n > 0.97 * 900          # a few loci at the lowest stress fall (mu <= 0) by the noise
    band = 3 * math.sqrt(0.683 * 0.317 / n)
    for k, h in hits.items():
        assert abs(h / n - 0.683) < band + 0.03, (k, h / n, n)


def test_flow_function_recovers_a_known_line():
    """Loci whose sigma_c grows with the consolidation: the fitted flow function goes through them."""
    loci = [_exact_locus(c, 34.0, s) for c, s in ((100.0, 500.0), (200.0, 1000.0), (300.0, 1500.0))]
    res, _, _ = jenike.analyse_loci(loci, draws=200)
    ff = jenike.flow_function(res)
    s1 = [r.values["sigma_1"] for r in res]
    sc = [r.values["sigma_c"] for r in res]
    slope, icpt = np.polyfit(s1, sc, 1)
    assert ff["a"] == pytest.approx(slope, rel=1e-6) and ff["sigma_c0"] == pytest.approx(icpt, abs=1e-6)
    assert ff["n"] == 3 and all(f == pytest.approx(a / b) for f, a, b in zip(ff["ff_c"], s1, sc))


def test_b_crit_of_a_constant_strength_is_sigma_c_over_gamma():
    """a = 0 (strength independent of the consolidation): the arch holds while rho g b <= sigma_c0."""
    ff = {"sigma_c0": 400.0, "a": 0.0, "cov": [[1e-12, 0.0], [0.0, 1e-18]]}
    out = jenike.b_crit(ff, 40.0, 0.0, 20.0, 800.0, 30.0, 0.0425, draws=200)
    assert out["b_crit"] == pytest.approx(400.0 / (800.0 * silo_theory.paper.G), rel=1e-9)
    assert out["lo"] == pytest.approx(out["b_crit"], rel=1e-6) and out["p_no_arch"] == 0.0


def test_b_crit_interval_carries_the_wall_friction_uncertainty():
    """A strength that grows with the consolidation makes b_crit depend on phi_x (through Enstad's sigma_1):
    an exact flow function and delta leave an interval from phi_x's se alone, none without it, and a wider
    one for a larger se."""
    ff = {"sigma_c0": 200.0, "a": 0.3, "cov": [[1e-12, 0.0], [0.0, 1e-18]]}
    args = (ff, 45.0, 0.0, 20.0, 800.0, 8.7, 0.0425)
    none, one, two = (jenike.b_crit(*args, draws=400, phi_x_se=se) for se in (0.0, 1.0, 2.0))
    assert none["hi"] - none["lo"] < 1e-6 * none["b_crit"]
    assert 0.0 < one["hi"] - one["lo"] < two["hi"] - two["lo"]
    assert one["b_crit"] == none["b_crit"]


def test_b_crit_of_a_cohesionless_material_is_zero():
    ff = {"sigma_c0": 0.0, "a": 0.0, "cov": [[1e-12, 0.0], [0.0, 1e-18]]}
    out = jenike.b_crit(ff, 35.0, 1.0, 20.0, 800.0, 30.0, 0.0425, draws=200)
    assert out["b_crit"] == 0.0 and out["hi"] < 1e-6


@pytest.mark.parametrize("kwargs, message", [
    ({"sigma": (1.0, 2.0), "tau": (1.0, 2.0)}, "need >= 3 failure points"),
    ({"sigma": (100.0, 200.0, 2000.0), "tau": (1.0, 2.0, 3.0)}, "every failure point needs sigma < sigma_pre"),
    ({"sigma": (100.0, 100.0, 100.0), "tau": (1.0, 2.0, 3.0)}, "different normal stresses"),
    ({"sigma": (100.0, 200.0, float("nan")), "tau": (1.0, 2.0, 3.0)}, "must be finite"),
])
def test_bad_loci_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        jenike.YieldLocus(sigma_pre=1000.0, tau_pre=700.0, label="x", **kwargs)


def test_critical_outlet_of_separated_outcomes_is_the_gap():
    b = [0.035] * 5 + [0.0425] * 5 + [0.05] * 5
    y = [1] * 5 + [1] * 5 + [0] * 5
    out = jenike.critical_outlet(b, y)
    assert 0.0425 <= out["lo"] < out["b50"] < out["hi"] <= 0.05 + 1e-3


def test_critical_outlet_of_one_outcome_is_open():
    out = jenike.critical_outlet([0.035, 0.05], [1, 1])
    assert out["b50"] is None and out["all"] == "arched"
    with pytest.raises(ValueError, match="at >= 2 different widths"):
        jenike.critical_outlet([0.035, 0.035], [1, 0])


@pytest.mark.slow
def test_critical_outlet_interval_covers_the_truth():
    """Logistic truth b50 = 0.045 m, s = 0.004 m, 4 widths x 10 seeds: the 68 % profile interval covers
    b50 in 68 % of 300 replicates (binomial 3-sigma band + 0.04; open intervals count as covering)."""
    rng = np.random.default_rng(7)
    widths = np.repeat([0.035, 0.0425, 0.05, 0.06], 10)
    p = 1.0 / (1.0 + np.exp((widths - 0.045) / 0.004))
    hits = n = 0
    for _ in range(300):
        y = (rng.random(widths.size) < p).astype(int)
        out = jenike.critical_outlet(widths, y, grid=120)
        if out["b50"] is None:
            continue
        n += 1
        hits += (out["lo"] is None or out["lo"] <= 0.045) and (out["hi"] is None or 0.045 <= out["hi"])
    band = 3 * math.sqrt(0.683 * 0.317 / n)
    assert abs(hits / n - 0.683) < band + 0.04, (hits / n, n)


def test_wall_friction_is_read_per_material_and_wall(tmp_path):
    """materials.wall_friction: only the wall loci of the same c*, force factor K and wall (dry
    unless "walls" says wet) count."""
    import json as _json
    from analysis.jenike import materials as jk_materials

    def case(tag, cstar, K, load, tau, sigma, walls=None):
        d = tmp_path / tag / f"cstar-{cstar:g}" / f"load-{load:g}kg"
        d.mkdir(parents=True)
        m = {"status": "complete", "wall_plate": True, "cstar": cstar, "tau_peak_Pa": tau, "sigma_wall_at_peak_Pa": sigma,
             "physics": {"capillary": {"calibration": {"bridge_force_factor": K}}}}
        if walls:
            m["walls"] = walls
        (d / "meta.json").write_text(_json.dumps(m))
    for load, tau in ((0.2, 360.0), (0.4, 730.0)):
        case("jenike-wall-K15", 0.75, 15.0, load, tau, 1000.0)                 # dry wall, K 15: ~20 deg
        case("jenike-wall-K15-wet", 0.75, 15.0, load, 2 * tau, 1000.0, "wet")  # wet wall: other angle
        case("jenike-wall-K10", 0.75, 10.0, load, 0.1 * tau, 1000.0)           # another material
    dry = jk_materials.wall_friction(tmp_path, 0.75, 15.0)
    wet = jk_materials.wall_friction(tmp_path, 0.75, 15.0, walls="wet")
    assert dry["n"] == 2 and 19.0 < dry["phi_x_deg"] < 37.0 and wet["n"] == 2 and wet["phi_x_deg"] > dry["phi_x_deg"]
    assert jk_materials.wall_friction(tmp_path, 0.75, 20.0) is None
    assert jk_materials.wall_friction(tmp_path, 0.75, 10.0)["phi_x_deg"] < 5.0


def test_mass_flow_limit_falls_with_wall_friction():
    """Arnold and McLean's conical mass-flow limit: at delta 50 deg, 49.4 deg on a frictionless wall and
    26.1 deg at phi_x 20 deg (worked by hand from the formula); it falls as phi_x rises and has no mass
    flow left (theta_c < 0) at phi_x = delta; phi_x above delta is refused."""
    assert jenike.mass_flow_theta_c(50.0, 0.0) == pytest.approx(49.4, abs=0.1)
    assert jenike.mass_flow_theta_c(50.0, 20.0) == pytest.approx(26.1, abs=0.1)
    limits = [jenike.mass_flow_theta_c(50.0, p) for p in range(0, 51, 5)]
    assert all(a > b for a, b in zip(limits, limits[1:])) and limits[-1] < 0.0
    with pytest.raises(ValueError, match="phi_x <= delta"):
        jenike.mass_flow_theta_c(40.0, 45.0)
