"""A fit that does not describe its data says so (FitResult.describes_data, status, message).

Synthetic records of known shape: S-shaped (logistic) and mid-record plateau records must be
flagged; clean eq. (8) records with Gaussian noise must not be (the flag needs both a runs test
on the residual signs, one-sided false-alarm rate 5e-4 for independent residuals, and an rmse
1.5x the data's own noise, so on these 40 clean records the expected number of false alarms is
below 0.02)."""
import numpy as np
import pytest

from fracosc import FitStatus, fit
from fracosc.fitting import MISFIT_RATIO, MISFIT_RUNS_Z, data_noise, describes_data, runs_z

T_S = np.linspace(0.0, 1.0, 200)


def s_shaped(width):
    """Logistic loss on [0, 1] s, 0.2 m, centred at 0.5 s: slow start, fast middle, slow end."""
    y = 0.2 / (1.0 + np.exp(-(T_S - 0.5) / width))
    return y - y[0]


def plateau():
    """The loss rises to half, stalls from 0.3 to 0.6 s, then rises to the end (a stall)."""
    return 0.2 * np.interp(T_S, [0.0, 0.3, 0.6, 1.0], [0.0, 0.5, 0.5, 1.0])


@pytest.mark.parametrize("name, clean", [("S, width 0.08 s", s_shaped(0.08)), ("S, width 0.04 s", s_shaped(0.04)),
                                         ("plateau", plateau())])
@pytest.mark.parametrize("noise", [0.001, 0.004])
def test_records_eq8_does_not_describe_are_flagged(name, clean, noise):
    y = clean + np.random.default_rng(3).normal(0.0, noise, T_S.size)
    r = fit(T_S, y - y[0], profile=False)
    assert not r.describes_data, (name, noise, r.misfit)
    assert not r.success and r.status == FitStatus.DOES_NOT_DESCRIBE_DATA
    assert "does not describe these data" in r.message and "alpha is not a reading" in r.message
    assert r.misfit["runs_z"] < -MISFIT_RUNS_Z and r.misfit["rmse_over_noise"] > MISFIT_RATIO
    assert r.misfit["noise"] == pytest.approx(noise, rel=0.3)      # the data's own noise, recovered


@pytest.mark.slow
def test_clean_eq8_records_with_noise_are_not_flagged(record):
    flags, worst_z = 0, 0.0
    for alpha, beta in ((0.99, 3.6), (0.72, 3.1), (0.5, 1.0), (0.2, 0.5)):
        for seed in range(5):
            for noise in (0.001, 0.004):
                t, y = record(alpha, beta, noise=noise, seed=seed)
                r = fit(t, y, profile=False)
                flags += not r.describes_data
                worst_z = min(worst_z, r.misfit["runs_z"])
                assert r.misfit["rmse_over_noise"] < 1.3, (alpha, seed, noise, r.misfit)
    assert flags == 0 and worst_z > -MISFIT_RUNS_Z


def test_runs_test_and_noise_estimate_on_known_sequences():
    rng = np.random.default_rng(0)
    assert abs(runs_z(rng.normal(size=2000))) < 4.0                   # independent signs: z ~ N(0, 1)
    assert runs_z(np.r_[np.ones(100), -np.ones(100)]) < -13.0          # two runs only
    assert runs_z(np.tile([1.0, -1.0], 100)) > 13.0                    # alternating: too many runs
    t = np.linspace(0.0, 1.0, 500)
    y = np.sin(3 * t) + rng.normal(0.0, 0.01, t.size)
    assert data_noise(t, y) == pytest.approx(0.01, rel=0.15)
    ok, note, stats = describes_data(t, y, y - np.sin(3 * t), p=0)
    assert ok and note == "" and stats["rmse_over_noise"] == pytest.approx(1.0, rel=0.15)


def test_noise_free_exact_model_is_not_flagged():
    # no noise: the residual is structured rounding/grid error, but far below 0.1 % of the loss
    from fracosc import solve
    ts, hs = solve(0.8, 3.0, N=4000)
    t = np.linspace(0.0, 1.0, 120)
    r = fit(t, 0.2 * np.interp(t, ts, hs), T=1.0, h_end=0.2, profile=False)
    assert r.describes_data and r.success, r.message
