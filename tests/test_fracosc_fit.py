"""fracosc.fit and fracosc.classify: parameter recovery, partial records, honesty, input checks."""
import math

import numpy as np
import pytest

from fracosc import FitResult, Regime, classify, fit, lam_from_beta, solve


def synthetic(alpha, beta, T, h_end, n=200, noise=0.0, seed=0, t_max=None):
    """n samples of the scheme's solution on [0, T] (fine grid N=4000), with Gaussian noise."""
    t = np.linspace(0.0, T if t_max is None else t_max, n)
    ts, hs = solve(alpha, beta, N=4000, T=1.0, h_end=h_end)
    y = np.interp(t / T, ts, hs)
    return t, y + np.random.default_rng(seed).normal(0.0, noise, n)


@pytest.mark.parametrize("alpha, beta", [(0.99, 1.02), (0.8, 3.0), (0.65, 10.0)])
def test_recovers_parameters_within_standard_errors(alpha, beta):
    T, h_end, noise = 25.0, 0.2, 0.002
    t, y = synthetic(alpha, beta, T, h_end, noise=noise)
    r = fit(t, y, T=T, h_end=h_end)
    assert r.success, r.message
    assert abs(r.alpha - alpha) < 4 * r.alpha_se + 5e-3
    assert abs(r.beta - beta) < 4 * r.beta_se + 0.02 * beta
    assert r.rmse == pytest.approx(noise, rel=0.25)
    assert r.T_se is None and r.h_end_se is None          # fixed by the caller
    assert r.n_points == 200


def test_fits_T_and_h_end_of_a_complete_record_with_flat_tail():
    t, y = synthetic(0.8, 3.0, 20.0, 0.2, noise=0.001, t_max=24.0)   # empty after T = 20 s
    r = fit(t, y)
    assert r.success, r.message
    assert r.T == pytest.approx(20.0, abs=4 * r.T_se + 0.05)
    assert r.h_end == pytest.approx(0.2, abs=4 * r.h_end_se + 1e-3)
    assert r.alpha == pytest.approx(0.8, abs=4 * r.alpha_se + 5e-3)
    np.testing.assert_allclose(r.model(t), y, atol=5e-3)


@pytest.mark.slow
def test_partial_record_fits_T_and_h_end_and_reports_uncertainty():
    t, y = synthetic(0.8, 3.0, 20.0, 0.2, noise=0.0005, t_max=14.0)  # 70 % of the emptying
    r = fit(t, y, partial=True)
    assert r.partial and r.T >= t[-1]
    assert r.T_se is not None and r.h_end_se is not None
    assert r.success, r.message
    assert 0 < r.T_se < 10 and 0 < r.h_end_se < 0.2             # less certain than a full record
    assert abs(r.alpha - 0.8) < 4 * r.alpha_se + 0.01
    assert abs(r.T - 20.0) < 4 * r.T_se + 0.5
    assert abs(r.h_end - 0.2) < 4 * r.h_end_se + 0.005


def test_beta_time_scale_and_lambda_conventions():
    t, y = synthetic(0.7, 4.0, 10.0, 0.2, noise=0.001)
    r4 = fit(t, y, T=10.0, h_end=0.2)
    r3 = fit(t, y, T=10.0, h_end=0.2, convention="sect3")
    assert r4.convention == "sect4" and r3.convention == "sect3"
    assert r4.alpha == r3.alpha and r4.beta == r3.beta
    assert r4.lam ** (1 - r4.alpha) == pytest.approx(r4.beta, rel=1e-10)
    assert r3.lam ** r3.alpha == pytest.approx(r3.beta, rel=1e-10)
    assert r4.lam_se > 0 and r3.lam_se > 0
    assert r4.beta_T == pytest.approx(r4.beta / 10.0 ** (2 * r4.alpha))


def test_lam_undefined_is_none_not_nan():
    assert lam_from_beta(1.0, 2.0, "sect4") is None
    assert lam_from_beta(0.5, 0.0, "sect3") is None
    assert lam_from_beta(0.999999, 0.5, "sect4") is None     # 0.5**1e6 underflows
    assert lam_from_beta(0.5, 4.0, "sect3") == pytest.approx(16.0)


def test_fit_time_in_units_does_not_change_alpha():
    t, y = synthetic(0.75, 2.0, 1.0, 0.2, noise=0.001)
    r_s = fit(t, y, T=1.0, h_end=0.2)
    r_ms = fit(t * 1000.0, y, T=1000.0, h_end=0.2)
    assert r_ms.alpha == pytest.approx(r_s.alpha, abs=1e-6)
    assert r_ms.beta == pytest.approx(r_s.beta, rel=1e-5)     # beta* is dimensionless


@pytest.mark.slow
def test_failed_or_unidentifiable_fit_reports_no_nan():
    t = np.linspace(0, 1, 30)
    y = np.where(t < 0.5, 0.0, 1.0)                            # a step: not eq. (8)
    r = fit(t, y, partial=True)
    assert isinstance(r, FitResult)
    for name in ("alpha", "beta", "alpha_se", "beta_se", "T", "h_end", "rmse"):
        assert not math.isnan(getattr(r, name)), name
    for name in ("lam", "lam_se", "T_se", "h_end_se"):
        v = getattr(r, name)
        assert v is None or not math.isnan(v), name
    assert isinstance(r.success, bool) and r.message
    # a step is not eq. (8): alpha is reported poorly determined and the rest not identified
    assert r.not_identified == ("beta", "T", "h_end")
    assert any(note.startswith("alpha poorly determined") for note in r.notes)
    assert r.message == "; ".join([r.message.split("; ")[0], *r.notes])   # message: scipy's text + notes


@pytest.mark.parametrize("t, y, kw, name", [
    (np.arange(5.0), np.arange(5.0), {}, "n_points"),
    (np.arange(10.0), np.arange(9.0), {}, "shapes"),
    (np.r_[0, 2, 1, 3, 4, 5, 6.0], np.arange(7.0), {}, "increasing"),
    (np.arange(8.0) - 1, np.arange(8.0), {}, "t\\[0\\]"),
    (np.arange(8.0), np.r_[np.arange(7.0), np.nan], {}, "finite"),
    (np.arange(8.0), np.ones(8), {}, "constant"),
    (np.arange(8.0), 7.0 - np.arange(8.0), {}, "LOSS"),
    (np.arange(8.0), np.arange(8.0), dict(convention="sect5"), "convention"),
    (np.arange(8.0), np.arange(8.0), dict(T=-1.0), "T"),
    (np.arange(8.0), np.arange(8.0), dict(h_end=math.inf), "h_end"),
    (np.arange(8.0), np.arange(8.0), dict(alpha0=1.2), "alpha"),
    (np.arange(8.0), np.arange(8.0), dict(beta0=-1.0), "beta"),
    (np.arange(8.0), np.arange(8.0), dict(N=3), "N"),
])
def test_fit_bad_input(t, y, kw, name):
    with pytest.raises(ValueError, match=name):
        fit(t, y, **kw)


# ---------------------------------------------------------------- classify
def test_classify_thresholds_from_sect4():
    assert classify(0.99) == "mass flow" and classify(0.99) is Regime.MASS_FLOW
    assert classify(0.95) == "mass flow"
    assert classify(0.8) == "irregular flow"
    assert classify(0.60) == "blocked"                         # "alpha reaches a value of 0.60"
    assert classify(0.3) == "blocked"
    assert str(classify(0.8)) == "irregular flow"


def test_classify_settable_and_checked():
    assert classify(0.9, mass_flow_min=0.85) == "mass flow"
    assert classify(0.65, blocked_max=0.7) == "blocked"
    with pytest.raises(ValueError, match="blocked_max"):
        classify(0.8, blocked_max=0.97)
    with pytest.raises(ValueError, match="alpha"):
        classify(1.3)


def test_result_is_shaped_like_scipys_optimize_result():
    """x (the fitted vector in param_names order), success, an integer status with its message,
    nfev; one name per quantity (the regime is classify(result), not an attribute); a frozen
    dataclass whose public fields are JSON-able as they are (x and the arrays are properties)."""
    import dataclasses
    import json
    from fracosc import STATUS_MESSAGES, FitStatus
    t, y = synthetic(0.8, 3.0, 20.0, 0.2, noise=0.001, t_max=24.0)
    r = fit(t, y, profile=False)
    assert isinstance(r.x, np.ndarray) and r.param_names == ("alpha", "beta", "T", "h_end")
    np.testing.assert_array_equal(r.x, [r.alpha, r.beta, r.T, r.h_end])
    assert isinstance(r.status, int) and r.status == FitStatus.OK == 0 and r.success
    assert STATUS_MESSAGES[r.status] == "ok" and isinstance(r.message, str) and r.nfev > 0
    assert [f.name for f in dataclasses.fields(r)][:4] == ["success", "status", "message", "nfev"]
    for alias in ("regime", "verdict"):
        assert not hasattr(r, alias)
    assert classify(r) == classify(r.alpha)                # not arrested: the regime of its alpha
    public = {k: v for k, v in dataclasses.asdict(r).items() if not k.startswith("_")}
    assert json.loads(json.dumps(public))["status"] == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.alpha = 0.5
    assert set(STATUS_MESSAGES) == set(FitStatus)
    assert [s for s in FitStatus if s < 0] == [FitStatus.FAILED]


def test_status_of_an_unusable_fit_is_positive_and_says_why():
    """A converged fit whose estimate is not usable has status > 0 and success False; a misfit
    (a plateau record eq. (8) does not describe) says so in its status."""
    from fracosc import STATUS_MESSAGES, FitStatus
    t = np.linspace(0.0, 30.0, 200)
    y = 0.2 * np.clip((t - 5.0) / 5.0, 0.0, 1.0) * (t < 15) + 0.2 * (t >= 15) * np.clip((t - 15.0) / 3.0 + 1.0, 1.0, 1.5)
    y = y + np.random.default_rng(1).normal(0.0, 1e-4, t.size)
    r = fit(t, y, profile=False)
    assert not r.success and r.status == FitStatus.DOES_NOT_DESCRIBE_DATA > 0
    assert STATUS_MESSAGES[r.status] == "does not describe the data" and not r.describes_data
