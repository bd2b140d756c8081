"""The pieces of the fit that make partial records well-conditioned: the C1 model interpolant,
the separable T and h_end, and interval ends that a rounding-size change of the data or a 10x
change of the tolerances does not move by more than 1 % of their width (or that are reported
one-sided)."""
from contextlib import ExitStack
from unittest import mock

import numpy as np
import pytest

from fracosc import FitStatus, fit, fitting, multistart, profile

from bench.fracosc_speed import answer_shift


def _curve(u):
    cache = {}
    cache[("model", 0.5, 1.0, u.size - 1, False)] = u
    return fitting._unit_curve(0.5, 1.0, u.size - 1, cache, False)


def test_hermite_interpolant_is_c1_and_third_order():
    errs = []
    for n in (32, 64, 128):
        s = np.linspace(0.0, 1.0, n + 1)
        c = _curve(np.sin(3.0 * s))
        x = np.linspace(0.05, 0.95, 777)
        errs.append(np.max(np.abs(fitting._hermite(x, c) - np.sin(3.0 * x))))
        node = s[n // 2]                                   # slope from both sides of an interior node
        _, d_left = fitting._hermite(np.array([node - 1e-12]), c, derivative=True)
        _, d_right = fitting._hermite(np.array([node + 1e-12]), c, derivative=True)
        assert d_left[0] == pytest.approx(d_right[0], rel=1e-6)
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert min(order) > 2.7, (errs, order)                 # cubic Hermite with 2nd-order slopes: ~3


def test_best_T_recovers_T_and_projects_h_end():
    n = 256
    s = np.linspace(0.0, 1.0, n + 1)
    c = _curve(np.sinh(2.0 * s) / np.sinh(2.0))
    t = np.linspace(0.0, 15.0, 200)
    y = 0.2 * fitting._hermite(t / 25.0, c)
    assert fitting._best_T(c, t, y, None, 15.0, 300.0, 40.0) == pytest.approx(25.0, rel=1e-9)
    assert fitting._best_T(c, t, y, 0.2, 15.0, 300.0, 18.0) == pytest.approx(25.0, rel=1e-9)
    assert fitting._best_T(c, t, y, None, 30.0, 300.0, 40.0) == 30.0          # held at its bound


@pytest.mark.parametrize("seed", range(6))
def test_best_T_is_the_minimum_where_it_sits_at_a_sample(seed):
    # complete record: T near a sample time, where a sample crosses t = T (a kink of the cost, and
    # often its minimum); _best_T ends no higher than the lowest cost on a fine grid of T around it
    n = 256
    s = np.linspace(0.0, 1.0, n + 1)
    c = _curve(np.sinh(2.0 * s) / np.sinh(2.0))
    t = np.linspace(0.0, 30.0, 200)
    y = 0.2 * fitting._hermite(t / t[166], c) + np.random.default_rng(seed).normal(0.0, 1e-3, t.size)

    def cost(T):
        u = fitting._hermite(t / T, c)
        r = (u @ y) / (u @ u) * u - y
        return float(r @ r)
    grid = np.linspace(t[164], t[168], 40001)
    lowest = min(cost(T) for T in grid)
    T_ = fitting._best_T(c, t, y, None, 10.0, 30.0, 24.0)
    assert cost(T_) <= lowest * (1.0 + 1e-12) and t[164] < T_ < t[168]


@pytest.mark.slow
def test_partial_interval_ends_stable_under_rounding_and_tolerance(record):
    # alpha 0.72, first 15 of 25 s, 0.5 % noise: the ends of the reported intervals move by less
    # than 1 % of the 68 % width when the data change by 1e-12 or every fit tolerance is 10x looser
    t, y = record(0.72, 3.1, noise=0.001, t_max=15.0, seed=0)
    r0 = fit(t, y, partial=True)
    assert r0.success and "alpha" not in r0.not_identified
    r1 = fit(t, y * (1.0 + 1e-12 * (1.0 - 2.0 * (np.arange(t.size) % 2))), partial=True)
    with ExitStack() as st:
        for module, name in ((profile, "PROFILE_TOL"), (multistart, "START_TOL"), (profile, "Z_TOL")):
            st.enter_context(mock.patch.object(module, name, 10.0 * getattr(module, name)))
        r2 = fit(t, y, partial=True)
    for r in (r1, r2):
        shift, changed = answer_shift(r0, r)
        assert not changed and shift <= 0.01, (shift, changed)


@pytest.mark.slow
def test_partial_near_alpha_one_alpha_usable_T_one_sided(record):
    # alpha 0.99, partial: beta*, T and h_end are not identified; alpha keeps a profile interval
    # (no Feldman-Cousins on the linearised se in the flat valley) that holds the truth
    t, y = record(0.99, 3.6, noise=0.001, t_max=15.0, seed=0)
    r = fit(t, y, partial=True)
    assert r.success and r.status == FitStatus.OK == 0
    assert {"beta", "T", "h_end"} <= set(r.not_identified)
    a = r.intervals["alpha"]
    assert a["kind"] == "profile" and a["lo2"] <= 0.99 <= a["hi2"]
    assert r.intervals["T"]["kind"] == "not identified"


def test_start_grid_models_kept_between_fits_give_the_same_fit_bit_for_bit(record, monkeypatch):
    # the start grid's models are computed once per process (multistart._START_CACHES); a fit that
    # starts from the copy another record's fit left is the fit of a fresh process, bit for bit
    class Forgetful(dict):
        def __setitem__(self, key, value):
            pass
    t, y = record(0.72, 3.1, noise=0.005, seed=1)
    monkeypatch.setattr(multistart, "_START_CACHES", Forgetful())
    fresh = fit(t, y, profile=False)
    monkeypatch.setattr(multistart, "_START_CACHES", {})
    fit(*record(0.5, 1.0, noise=0.005, seed=2), profile=False)       # keeps the start grid's models
    assert len(multistart._START_CACHES) == 1
    kept = fit(t, y, profile=False)
    assert kept == fresh and np.array_equal(kept.jac, fresh.jac) and np.array_equal(kept.cov, fresh.cov)
