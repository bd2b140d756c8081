"""fracosc.fitting against hidden truth: the global minimum over T, the model grid, honest
intervals (profile likelihood, Feldman-Cousins at alpha = 1, not-identified parameters),
arrested records, the solve result object and the CLI's record reading; records from the
`truth_record` fixture (conftest)."""
import json
import math
import warnings

import numpy as np
import pytest

from fracosc import FitStatus, SolveResult, arrest_check, classify, fit, solve
from fracosc.__main__ import main
from fracosc.scheme import residual_target


# ---------------------------------------------------------------- solve: a result object
def test_solve_returns_result_that_unpacks_and_reports_convergence():
    r = solve(0.6, 2.0, N=2000)
    assert isinstance(r, SolveResult)
    t, h = r
    assert r[1] is h and len(r) == 2 and t.shape == (2001,)
    assert r.success and r.residual <= residual_target(2000) and r.nit[0] > 0
    assert "converged" in r.message


def test_solve_residual_is_the_true_residual_of_eq16():
    from fracosc.scheme import dense_system
    for alpha, beta in [(1.0, 2.0), (0.6, 50.0), (0.2, 0.5)]:
        r = solve(alpha, beta, N=600, method="fast")
        A, b = dense_system(alpha, beta, 600)
        true = np.linalg.norm(A @ r.h[1:-1] - b) / np.linalg.norm(b)
        assert r.residual == pytest.approx(true, rel=0.5, abs=1e-15)


def test_solve_warns_when_not_converged(monkeypatch):
    import fracosc.scheme as scheme
    monkeypatch.setattr(scheme, "CG_MAXITER", 1)
    with pytest.warns(scheme.SolveWarning):
        r = solve(0.6, 50.0, N=5000)
    assert not r.success and "did not converge" in r.message


def test_solve_refuses_N_beyond_available_memory():
    with pytest.raises(ValueError, match="N=1000000000000.*GiB.*available"):
        solve(0.5, 1.0, N=10 ** 12)


# ---------------------------------------------------------------- fit: global minimum over T
@pytest.mark.slow
def test_noise_free_fine_grid_data_fit_to_truth_with_T_free(record):
    # reproducer 1: solve(0.2, 0.5, N=4096) gave alpha 0.233 with T at its bound 30
    t, y = record(0.2, 0.5)
    r = fit(t, y)
    assert r.success, r.message
    assert r.alpha == pytest.approx(0.2, abs=0.003)
    assert r.T == pytest.approx(25.0, abs=0.1)
    assert "T" not in r.at_bound


@pytest.mark.slow
def test_multistart_finds_global_minimum_with_noise(record):
    for seed in range(3):
        t, y = record(0.72, 3.1, noise=0.004, seed=seed)
        r = fit(t, y)
        assert r.success, r.message
        assert r.rmse < 1.15 * 0.004                     # not a local minimum in the tail
        assert abs(r.T - 25.0) < 4 * r.T_se + 0.05


@pytest.mark.slow
def test_fit_keeps_cov_jac_and_bound_flags(record):
    t, y = record(0.72, 3.1, noise=0.001)
    r = fit(t, y)
    assert r.param_names == ("alpha", "beta", "T", "h_end")
    assert r.cov.shape == (4, 4) and r.jac.shape == (200, 4)
    assert math.sqrt(r.cov[0, 0]) == pytest.approx(r.alpha_se)
    assert r.at_bound == () and r.not_identified == ()
    for name, se in (("alpha", r.alpha_se), ("beta", r.beta_se)):
        iv = r.intervals[name]
        assert iv["method"] == "profile-likelihood" and iv["linearised_se"] == se
        # near-linear here: the profile interval is close to +-1 se and +-2 se
        x = getattr(r, name)
        assert iv["lo"] < x < iv["hi"] and iv["lo2"] < iv["lo"] and iv["hi"] < iv["hi2"]
        assert (iv["hi"] - iv["lo"]) / 2 == pytest.approx(se, rel=0.2)
        assert (iv["hi2"] - iv["lo2"]) / 4 == pytest.approx(se, rel=0.2)
    assert r.intervals["T"]["method"].startswith("linearised")
    lin = fit(t, y, profile=False)
    assert lin.intervals["alpha"]["method"].startswith("linearised") and lin.alpha == r.alpha
    assert r.grid.startswith("richardson")
    assert all(r.grid_error[k] <= 0.2 * se for k, se in [("alpha", r.alpha_se), ("beta", r.beta_se)])


@pytest.mark.slow
def test_model_grid_error_below_se_at_small_alpha(record):
    # reproducer 2: N = 512 put beta* 12.5 % low at alpha 0.2 (T and h_end fixed)
    t, y = record(0.2, 0.5, noise=0.001)
    r = fit(t, y, T=25.0, h_end=0.2)
    assert r.success, r.message
    assert abs(r.beta - 0.5) < 3 * r.beta_se
    plain = fit(t, y, T=25.0, h_end=0.2, N=512)
    assert abs(plain.beta - 0.5) > 3 * plain.beta_se     # the plain grid's bias, for contrast


@pytest.fixture(scope="module")
def partial_099(record):
    """(t, y, fit) of reproducer 3: alpha 0.99, the first 15 of 25 s, T and h_end free."""
    t, y = record(0.99, 3.6, noise=0.001, t_max=15.0)
    return t, y, fit(t, y, partial=True)


@pytest.mark.slow
def test_partial_record_near_alpha_one_is_not_reported_as_precise(partial_099):
    # near alpha = 1 a partial record fixes only two combinations of beta*, T and h_end: all
    # three are reported not identified, with no interval that could be read as precise
    _, _, r = partial_099
    assert r.success and r.status == FitStatus.OK and r.not_identified == ("beta", "T", "h_end")
    for name in ("beta", "T", "h_end"):
        assert r.intervals[name]["kind"] == "not identified", (name, r.intervals[name])
    assert r.intervals["alpha"]["kind"] != "not identified"
    assert r.intervals["alpha"]["lo2"] <= 0.99 <= r.intervals["alpha"]["hi2"]


@pytest.mark.slow
def test_noise_free_partial_near_alpha_one_no_precise_wrong_T_or_h_end(record, capsys):
    # a noise-free partial record near alpha = 1: alpha 0.99, the first 15 of 25 s. The residual
    # is then the model's own grid error, so the intervals are tiny: T and h_end must not be
    # printed as precise and wrong without saying so (not identified, or holding the truth, or
    # off by no more than 3x the grid error the fit reports beside them)
    t, y = record(0.99, 3.6, noise=0.0, t_max=15.0)
    r = fit(t, y, partial=True)
    for name, truth in (("T", 25.0), ("h_end", 0.2), ("beta", 3.6)):
        iv = r.intervals[name]
        assert (name in r.not_identified or iv["lo2"] <= truth <= iv["hi2"]
                or abs(getattr(r, name) - truth) <= 3.0 * r.grid_error[name] + (iv["hi2"] - iv["lo2"])), \
            (name, iv, r.grid_error)
    assert r.grid_error["T"] > 0 and ("model grid error" in r.message or "T" in r.not_identified)


@pytest.mark.slow
def test_fit_restarts_from_a_lower_minimum_its_profile_finds(monkeypatch):
    # noise-free data from the plain scheme at N = 20000 on a partial record near alpha = 1 (a flat
    # valley): the fit must reach the low cost (rmse 1.8e-8 measured; 7.7e-7 was a stop in the
    # valley before the restart existed). The restart itself: a fit whose local refinement is cut
    # short (max_nfev 3) ends no higher than the full fit, or says it restarted from a lower minimum
    from fracosc import fitting
    ts, hs = solve(0.99, 3.6, N=20000)
    t = np.linspace(0.0, 15.0, 200)
    y = 0.2 * np.interp(t / 25.0, ts, hs)
    r = fit(t, y, partial=True)
    assert r.rmse < 5e-7 and r.success
    y2 = y + np.random.default_rng(0).normal(0.0, 2e-4, t.size)
    full = fit(t, y2, partial=True, N=256)
    refine = fitting._refine_grid

    def early(prob, best, auto_N, N, notes):
        local = prob.local
        prob.local = lambda *a, **k: local(*a, **dict(k, max_nfev=3))
        try:
            return refine(prob, best, auto_N, N, notes)
        finally:
            prob.local = local
    monkeypatch.setattr(fitting, "_refine_grid", early)
    cut = fit(t, y2, partial=True, N=256)
    assert "restarted from a lower minimum" in cut.message or cut.rmse <= full.rmse * (1 + 1e-3)


@pytest.mark.slow
def test_partial_alpha_near_one_profile_interval_reaches_bound_and_says_so(partial_099):
    _, _, r = partial_099
    a = r.intervals["alpha"]
    # profile likelihood, or Feldman-Cousins where the profile confirms the linearised scale
    assert a["method"].startswith(("profile-likelihood", "Feldman-Cousins at the bound alpha <= 1"))
    assert a["lo"] <= r.alpha <= a["hi"] and a["lo2"] <= 0.99 <= a["hi2"] and a["lo2"] <= a["lo"]
    assert (a["hi2"] == 1.0) <= ("bound" in a["method"]) or a["hi"] < 1.0   # an end at alpha = 1 is named
    b = r.intervals["beta"]
    assert "beta" in r.not_identified and b["method"].startswith("not identified")
    assert b["lo2"] <= 3.6 <= b["hi2"]                    # wide, but it holds the truth


@pytest.mark.slow
def test_profile_interval_is_asymmetric_where_the_cost_is(record):
    # alpha 0.2 partial at 0.5 % noise: beta* is identified but few points constrain it; the
    # profile is skewed (up/down 1.015 measured with the C1 model; 1.06 with linear interpolation),
    # the linearised +-se is not
    t, y = record(0.2, 0.5, noise=0.001, t_max=15.0, seed=1)
    r = fit(t, y, partial=True)
    b = r.intervals["beta"]
    assert "beta" not in r.not_identified and b["kind"] == "profile", (r.not_identified, b)
    assert b["lo"] < r.beta < b["hi"] and b["lo2"] <= 0.5 <= b["hi2"]
    up, down = b["hi"] - r.beta, r.beta - b["lo"]
    assert max(up, down) / min(up, down) > 1.01           # not the symmetric +-se


# ---------------------------------------------------------------- arrested records
def test_arrested_record_is_its_own_verdict():
    t = np.linspace(0, 2.0, 200)
    loss = 0.01 * (1 - np.exp(-t / 0.1))                  # stops at 5 % of h_bed = 0.2
    arrested, note = arrest_check(t, loss, 0.2)
    assert arrested and "5.0 %" in note
    r = fit(t, loss, h_bed=0.2)
    assert r.arrested and not r.success and r.status == FitStatus.ARRESTED and classify(r) == "arrested"
    assert classify(0.99, arrested=True) == "arrested"
    # a record still rising at its end is partial, not arrested
    assert not arrest_check(t, 0.1 * t, 0.2)[0]


def test_cli_arrested_dem_record_exit_3(tmp_path, capsys):
    rows = ["t_s,h_m,mass_in_silo_kg,n_in_silo"]
    for t in np.linspace(0, 1.7, 170):
        rows.append(f"{t:.3f},{0.2053 - 0.0002 * (1 - np.exp(-t / 0.1)):.6f},0.67,2900")
    rec = tmp_path / "record.csv"
    rec.write_text("\n".join(rows) + "\n")
    assert main(["fit", str(rec)]) == 3
    out = capsys.readouterr().out
    assert "regime      arrested" in out and "mass flow" not in out


def test_record_that_never_moved_is_arrested_not_a_sign_error():
    # an arch at the opening: the bed only settles (the loss dips by 4 um), as in the
    # committed results/transition/K15-c1.00-s1
    t = np.linspace(0, 1.0, 101)
    loss = -4e-6 * (1 - np.exp(-t / 0.05)) + 1e-7 * np.sin(37 * t)
    r = fit(t, loss, h_bed=0.2045)
    assert r.arrested and not r.success and classify(r) == "arrested"
    # without h_bed nothing tells a standing bed from h passed for h*: still the clear error
    with pytest.raises(ValueError, match="height LOSS"):
        fit(t, loss)
    # a real fall of the loss (h passed for h*) stays an error even with h_bed
    with pytest.raises(ValueError, match="height LOSS"):
        fit(t, 0.2 - 0.19 * t, h_bed=0.2)


# ---------------------------------------------------------------- CLI input
def _rec(path, sep=",", bom=False, short_rows=0):
    t = np.linspace(0, 1.0, 120)
    ts, hs = solve(0.8, 3.0, N=2000)
    loss = np.interp(np.clip(t / 0.9, 0, 1), ts, hs)
    rows = [sep.join(["t_s", "h_m", "mass_in_silo_kg", "n_in_silo"])]
    rows += [sep.join([f"{a:.4f}", f"{0.21 * (1 - b):.6f}", "0.5", "10"]) for a, b in zip(t, loss)]
    rows += ["1.5"] * short_rows
    path.write_bytes(((b"\xef\xbb\xbf" if bom else b"") + ("\n".join(rows) + "\n").encode()))
    return path


@pytest.mark.parametrize("sep, bom", [(";", False), ("\t", False), (",", True)])
def test_cli_reads_bom_and_delimiters(tmp_path, capsys, sep, bom):
    rec = _rec(tmp_path / "r.csv", sep, bom)
    assert main(["fit", str(rec)]) == 0
    assert "irregular flow" in capsys.readouterr().out


def test_cli_notes_rows_dropped_for_missing_columns(tmp_path, capsys):
    rec = _rec(tmp_path / "r.csv", short_rows=3)
    assert main(["fit", str(rec)]) == 0
    assert "dropped 3 of 123 rows" in capsys.readouterr().err


def test_cli_huge_N_refused_before_allocating(tmp_path, capsys):
    rec = _rec(tmp_path / "r.csv")
    js = tmp_path / "fit.json"
    assert main(["fit", str(rec), "--N", "1e12", "--json", str(js)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "N=1000000000000" in err[0] and "available" in err[0]
    assert not js.exists()


def test_cli_empty_T_range_named_not_scipy(tmp_path, capsys):
    rows = ["t_s,h_m"] + [f"{0.01 * i:.2f},0.2" for i in range(30)] + ["0.30,0.1"]
    rec = tmp_path / "r.csv"
    rec.write_text("\n".join(rows) + "\n")
    js = tmp_path / "fit.json"
    assert main(["fit", str(rec), "--json", str(js)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "T cannot be fitted" in err[0] and "strictly less" not in err[0]
    assert not js.exists()


def test_cli_json_is_strict_json(tmp_path, capsys):
    rows = ["t_s,h_m"] + [f"{t:.3f},{0.2053 - 0.0002 * (1 - np.exp(-t / 0.1)):.6f}"
                          for t in np.linspace(0, 1.7, 170)]
    rec = tmp_path / "r.csv"
    rec.write_text("\n".join(rows) + "\n")
    js = tmp_path / "fit.json"
    main(["fit", str(rec), "--json", str(js)])
    text = js.read_text()
    data = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert "Infinity" not in text and "NaN" not in text
    assert data["verdict"] == "arrested" and isinstance(data["cov"], list)


# ---------------------------------------------------------------- coverage, fast subset (fixed seeds)
@pytest.mark.slow
def test_coverage_fast_subset_complete_record():
    from bench.fracosc_coverage import one_row
    row = one_row(0.72, 3.1, "complete", 0.02, replicates=10, seed=100)
    assert row["failed"] == 0
    for name in ("alpha", "beta"):
        assert row[name]["m"] == 10
        assert row[name]["cov2"] >= 0.8, row            # +-2 se holds the truth (goal 90-98 %)
        assert row[name]["pcov2"] >= 0.8, row           # so does the 95 % profile interval
        assert 0.4 <= row[name]["spread"] <= 1.6, row    # se neither far too small nor too large


# ---------------------------------------------------------------- alpha near 1: Feldman-Cousins
def test_fc_interval_is_central_far_from_the_bound_and_one_sided_at_it():
    from fracosc.fitting import LEVEL_1, LEVEL_2, fc_interval
    lo, hi = fc_interval(-5.0, LEVEL_1)
    assert lo == pytest.approx(-6.0, abs=1e-3) and hi == pytest.approx(-4.0, abs=1e-3)
    lo, hi = fc_interval(-6.0, LEVEL_2)
    assert lo == pytest.approx(-8.0, abs=2e-3) and hi == pytest.approx(-4.0, abs=2e-3)
    assert fc_interval(0.0, LEVEL_1)[1] == 0.0 and fc_interval(3.0, LEVEL_2)[1] == 0.0   # reaches the bound
    with pytest.raises(ValueError, match="level"):
        fc_interval(0.0, 1.5)


@pytest.mark.slow
def test_fc_interval_covers_at_its_level_at_every_distance_from_the_bound():
    from fracosc.fitting import LEVEL_1, LEVEL_2, fc_interval
    rng = np.random.default_rng(7)
    for mu in (0.0, -0.5, -1.5):
        x = mu + rng.standard_normal(400)
        for level in (LEVEL_1, LEVEL_2):
            cover = np.mean([lo <= mu <= hi for lo, hi in (fc_interval(v, level) for v in x)])
            assert abs(cover - level) < 3.5 * math.sqrt(level * (1 - level) / x.size), (mu, level, cover)


def test_alpha_interval_at_the_bound_is_feldman_cousins(record):
    t, y = record(0.99, 3.6, noise=0.004, seed=1)
    r = fit(t, y, profile=False)
    iv = r.intervals["alpha"]
    assert iv["method"].startswith("Feldman-Cousins")
    assert iv["lo2"] <= iv["lo"] < iv["hi"] <= iv["hi2"] <= 1.0
    assert iv["lo"] <= 0.99 <= iv["hi2"]
    t, y = record(0.5, 1.0, noise=0.004, seed=1)     # far from the bound: not used
    assert not fit(t, y, profile=False).intervals["alpha"]["method"].startswith("Feldman-Cousins")


@pytest.mark.slow
def test_coverage_fast_subset_alpha_099_with_fc():
    from bench.fracosc_coverage import fit_one, summarise
    fits = [fit_one((0.99, 3.6, "complete", 0.02, seed, False, True)) for seed in range(200, 210)]
    row = summarise(fits, 0.99, 3.6, "complete", 0.02)
    assert row["failed"] == 0 and row["alpha"]["m"] == 10
    assert row["alpha"]["n_fc"] >= 8                  # alpha within 3 se of 1 in (nearly) every fit
    assert row["alpha"]["pcov2"] >= 0.8, row
    assert 0.4 <= row["alpha"]["pcov1"] <= 0.95, row   # not the 100 % of an interval clipped wide open


def test_coverage_verdict_separates_sampling_error_from_a_miss():
    from bench.fracosc_coverage import verdict
    ok = dict(m=100, pcov1=0.68, pcov2=0.95)
    assert verdict({"alpha": ok, "beta": ok}) == "ok"
    near = dict(m=20, pcov1=0.55, pcov2=0.95)      # 5 points below 60 %, 2 sd = 22 points at m = 20
    assert verdict({"alpha": near, "beta": ok}).startswith("within sampling error")
    far = dict(m=100, pcov1=0.90, pcov2=0.98)      # 14 points above 76 %, 2 sd = 8.5 points at m = 100
    assert verdict({"alpha": far, "beta": ok}).startswith("outside goal: alpha 90 %")
    assert "not identified" in verdict({"alpha": ok, "beta": dict(m=0, pcov1=0.0, pcov2=0.0)})
