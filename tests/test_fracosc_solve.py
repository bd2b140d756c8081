"""fracosc.solve: the scheme eq. (16)-(18) as printed, its accuracy, stability and input checks."""
import math
import warnings

import numpy as np
import pytest
import scipy.fft
from hypothesis import given, settings, strategies as st
from scipy.special import gamma

from fracosc import solve, solve_info
from fracosc.exact import Manufactured, sinh_solution
from fracosc.scheme import dense_system, l_sequence, v_weight, w_last_column, w_weight


def observed_order(Ns, errors):
    """Least-squares slope of -log(error) against log(N)."""
    return -np.polyfit(np.log(Ns), np.log(errors), 1)[0]


def max_error(alpha, beta, Ns, exact, h_end, f=None):
    errs = []
    for N in Ns:
        t, h = solve(alpha, beta, N=N, h_end=h_end, f=f)
        errs.append(np.max(np.abs(h - exact(t))))
    return np.array(errs)


# ---------------------------------------------------------------- the scheme as printed
def test_grid_and_boundary_values():
    t, h = solve(0.7, 2.0, N=50, T=3.0, h_end=0.25)
    assert t.shape == h.shape == (51,)
    assert t[0] == 0.0 and t[-1] == 3.0 and np.allclose(np.diff(t), 3.0 / 50)
    assert h[0] == 0.0 and h[-1] == 0.25


def test_N2_closed_form():
    # one unknown: dt^-2a [l0^2 x - l0 (l1 x + l0 h_end)] + beta x = 0, l1 = (2^p - 2) l0
    for alpha, beta in [(0.3, 0.0), (0.7, 5.0), (1.0, 2.0)]:
        p, dt = 1 - alpha, 0.5
        expected = 1.0 / ((3 - 2 ** p) + beta * dt ** (2 * alpha) * gamma(2 - alpha) ** 2)
        assert solve(alpha, beta, N=2)[1][1] == pytest.approx(expected, rel=1e-14)


def test_alpha_one_is_central_difference_of_minus_h2_plus_beta_h():
    # 0**(1-alpha) := 0 at alpha = 1: the printed scheme is (-h_{k-1} + 2h_k - h_{k+1})/dt^2 + beta h_k
    N, beta = 12, 3.0
    A, b = dense_system(1.0, beta, N, T=1.0, h_end=2.0)
    expected = (np.diag(np.full(N - 1, 2.0)) - np.diag(np.ones(N - 2), 1) - np.diag(np.ones(N - 2), -1)) * N ** 2
    np.testing.assert_allclose(A, expected + beta * np.eye(N - 1), rtol=0, atol=1e-9)
    np.testing.assert_allclose(b, np.r_[np.zeros(N - 2), 2.0 * N ** 2], atol=1e-9)


def test_literal_weights_cases_of_eq17_18():
    alpha, N = 0.4, 9
    p, G = 0.6, gamma(1.6)
    assert v_weight(alpha, 5, 0) * G == pytest.approx(-5 ** p + 4 ** p)
    assert v_weight(alpha, 5, 2) * G == pytest.approx(4 ** p - 2 * 3 ** p + 2 ** p)
    assert v_weight(alpha, 5, 5) * G == pytest.approx(1.0)
    assert w_weight(alpha, 3, N, N) * G == pytest.approx(5 ** p - 6 ** p)
    assert w_weight(alpha, 3, 6, N) * G == pytest.approx(4 ** p - 2 * 3 ** p + 2 ** p)
    assert w_weight(alpha, 3, 3, N) * G == pytest.approx(1.0)
    assert w_weight(alpha, N - 1, N, N) * G == pytest.approx(-1.0)     # 0**p = 0


def test_weight_sequences_match_high_precision():
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    for alpha in (0.001, 0.3, 0.9, 0.999999):
        p = mpmath.mpf(1) - mpmath.mpf(alpha)
        G = mpmath.gamma(2 - mpmath.mpf(alpha))
        l = l_sequence(alpha, 200001)
        for m in (1, 2, 31, 32, 33, 1000, 200000):
            ref = ((m + 1) ** p - 2 * mpmath.mpf(m) ** p + (m - 1) ** p) / G
            assert l[m] == pytest.approx(float(ref), rel=1e-12), (alpha, m)
        w = w_last_column(alpha, 5000)
        for k in (1, 2500, 4998, 4999):
            ref = ((5000 - k - 1) ** p - mpmath.mpf(5000 - k) ** p) / G if 5000 - k - 1 > 0 else -1 / G
            assert w[k - 1] == pytest.approx(float(ref), rel=1e-12), (alpha, k)


@pytest.mark.parametrize("alpha", [0.001, 0.3, 0.6, 0.9, 0.999, 1.0])
@pytest.mark.parametrize("beta", [0.0, 1.0, 1e4])
def test_fast_equals_dense_literal_assembly(alpha, beta):
    m = Manufactured(alpha, beta)
    for f, h_end in [(None, 1.0), (m.f, m.h_end)]:
        _, hd = solve(alpha, beta, N=300, h_end=h_end, f=f, method="dense")
        _, hf = solve(alpha, beta, N=300, h_end=h_end, f=f, method="fast")
        np.testing.assert_allclose(hf, hd, rtol=0, atol=1e-10)


@pytest.mark.slow
def test_fast_path_fft_branch_equals_dense():
    # N - 1 > 256 uses the FFT Toeplitz products and the Newton series inversion
    for alpha, beta in [(0.45, 7.0), (0.95, 0.2)]:
        _, hd = solve(alpha, beta, N=1500, method="dense")
        _, hf = solve(alpha, beta, N=1500, method="fast")
        np.testing.assert_allclose(hf, hd, rtol=0, atol=1e-10)


@pytest.mark.parametrize("alpha", [0.01, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("c", [0.0, 1e-6, 1.0, 1e4])
def test_preconditioner_spectrum_in_half_one(alpha, c):
    # A = L^T L + c I, B = L + sqrt(c) I: A <= B^T B <= 2A, so eig((B^T B)^-1 A) in [1/2, 1]
    n = 80
    l = l_sequence(alpha, n)
    L = np.tril(np.array([[l[i - j] if i >= j else 0.0 for j in range(n)] for i in range(n)]))
    A = L.T @ L + c * np.eye(n)
    B = L + np.sqrt(c) * np.eye(n)
    ev = np.linalg.eigvals(np.linalg.solve(B.T @ B, A)).real
    assert ev.min() >= 0.5 - 1e-10 and ev.max() <= 1.0 + 1e-10


def test_cg_iterations_do_not_grow_with_N():
    its = [solve_info(0.6, 50.0, N=N, method="fast")[2].cg_iterations[0] for N in (1000, 10000, 100000)]
    assert max(its) <= 25 and its[-1] <= its[0] + 3, its


def test_forcing_array_equals_callable():
    m = Manufactured(0.5, 2.0)
    t = np.linspace(0, 1, 101)
    _, h1 = solve(0.5, 2.0, N=100, f=m.f, h_end=m.h_end)
    _, h2 = solve(0.5, 2.0, N=100, f=m.f(t[1:-1]), h_end=m.h_end)
    np.testing.assert_array_equal(h1, h2)


# ---------------------------------------------------------------- accuracy, observed orders
@pytest.mark.parametrize("beta", [0.0, 1.0, 25.0])
def test_alpha_one_converges_to_sinh_with_order_two(beta):
    Ns = np.array([32, 64, 128, 256, 512, 1024])
    errs = max_error(1.0, beta, Ns, lambda t: sinh_solution(beta, t, h_end=0.7), 0.7)
    if beta == 0.0:               # the linear solution is reproduced exactly
        assert errs.max() < 1e-12
        return
    assert observed_order(Ns, errs) == pytest.approx(2.0, abs=0.25)
    assert errs[-1] < 1e-5


@pytest.mark.parametrize("alpha", [0.3, 0.6, 0.9])
def test_manufactured_smooth_solution_order_two_minus_alpha(alpha):
    # g = D^alpha h* = t^2 - t^3, h* ~ t^(2+alpha): the L1 order 2 - alpha of each factor
    m = Manufactured(alpha, 2.0)
    Ns = np.array([64, 128, 256, 512, 1024, 2048])
    errs = max_error(alpha, 2.0, Ns, m.h, m.h_end, m.f)
    assert observed_order(Ns, errs) == pytest.approx(2.0 - alpha, abs=0.25)
    assert errs[-1] < 2e-5


@pytest.mark.parametrize("alpha", [0.3, 0.6, 0.9])
def test_manufactured_natural_solution_order_alpha(alpha):
    # g = 1 + t: h* ~ t^alpha/Gamma(1+alpha) like the homogeneous solutions of eq. (8);
    # the weak singularity at t = 0 limits the max-norm order to alpha
    m = Manufactured(alpha, 2.0, c=(1.0, 1.0))
    Ns = np.array([64, 128, 256, 512, 1024, 2048])
    errs = max_error(alpha, 2.0, Ns, m.h, m.h_end, m.f)
    assert observed_order(Ns, errs) == pytest.approx(alpha, abs=0.25)


# ---------------------------------------------------------------- stability at the extremes
@pytest.mark.parametrize("alpha", [1e-3, 0.01, 0.5, 0.999, 1.0])
@pytest.mark.parametrize("beta", [0.0, 1e-8, 1e4])
@pytest.mark.parametrize("N, method", [(2, "dense"), (2, "fast"), (3, "dense"), (3, "fast"),
                                       (100000, "fast")])
def test_extremes_finite_bounded_monotone_no_warnings(alpha, beta, N, method):
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        t, h = solve(alpha, beta, N=N, method=method)
        if N < 10:
            np.testing.assert_allclose(h, solve(alpha, beta, N=N, method="dense")[1], rtol=0, atol=1e-14)
    assert np.all(np.isfinite(h))
    tol = 1e-12                           # round-off: values like exp(-100) come out as -3e-16
    assert np.all(np.diff(h) >= -tol)
    assert h.min() >= -tol and h.max() <= 1.0 + tol


@pytest.mark.parametrize("beta", [0.0, 1.0, 1e4])
@pytest.mark.parametrize("N", [3, 1000, 100000])
def test_continuity_alpha_to_one(beta, N):
    _, h1 = solve(1.0, beta, N=N)
    _, h2 = solve(0.999999, beta, N=N)
    assert np.max(np.abs(h1 - h2)) < 1e-5


def test_alpha_to_zero_limit_is_constant_interior():
    # alpha -> 0: l_m -> 0 (m >= 1), w(k,N) -> -1, so h*_k -> h_end / (1 + beta)
    _, h = solve(1e-6, 3.0, N=200)
    np.testing.assert_allclose(h[1:-1], 0.25, rtol=1e-4)


# ---------------------------------------------------------------- properties
alphas = st.floats(1e-3, 1.0)
betas = st.one_of(st.just(0.0), st.floats(1e-8, 1e4))
Ns = st.integers(2, 400)
# h_end of either sign, or 0; normal floats only: linearity is exact up to rounding,
# which a subnormal h_end (e.g. 5e-324, where h_end * l underflows) does not keep
h_ends = st.one_of(st.just(0.0), st.floats(1e-6, 1e3), st.floats(-1e3, -1e-6))


@settings(max_examples=60, deadline=None)
@given(alphas, betas, Ns, h_ends, st.floats(1e-3, 1e3))
def test_linear_in_h_end(alpha, beta, N, h_end, T):
    _, h1 = solve(alpha, beta, N=N, T=T, h_end=1.0)
    _, h = solve(alpha, beta, N=N, T=T, h_end=h_end)
    np.testing.assert_allclose(h, h_end * h1, rtol=1e-9, atol=1e-12 * abs(h_end))


@settings(max_examples=80, deadline=None)
@given(alphas, betas, Ns)
def test_nondecreasing_and_within_zero_h_end(alpha, beta, N):
    _, h = solve(alpha, beta, N=N, h_end=1.0)
    tol = 1e-12
    assert np.all(np.diff(h) >= -tol)
    assert h.min() >= -tol and h.max() <= 1.0 + tol


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, name", [
    (dict(alpha=0.0), "alpha"), (dict(alpha=1.5), "alpha"), (dict(alpha=float("nan")), "alpha"),
    (dict(alpha="0.5"), "alpha"), (dict(beta=-1.0), "beta"), (dict(beta=float("inf")), "beta"),
    (dict(N=1), "N"), (dict(N=10.5), "N"), (dict(N=True), "N"), (dict(T=0.0), "T"),
    (dict(T=-2.0), "T"), (dict(h_end=float("nan")), "h_end"), (dict(method="lu"), "method"),
    (dict(f=np.ones(3)), "f"), (dict(f=lambda t: np.full_like(t, np.nan)), "f"),
    (dict(N=100000, method="dense"), "N"),
])
def test_bad_input_raises_valueerror_naming_parameter(kwargs, name):
    args = dict(alpha=0.5, beta=1.0, N=10)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        solve(**args)


def test_integral_float_N_accepted():
    t, h = solve(0.5, 1.0, N=1e2)
    assert t.size == 101 and math.isclose(t[-1], 1.0)


def test_time_scale_of_beta():
    # dt^-2a (...) + beta_T h = 0 on [0, T] equals N^2a (...) + beta* h = 0 on [0, 1]
    # with beta_T = beta* / T^(2 alpha): the same nodal values
    alpha, beta_star, T = 0.7, 3.0, 25.0
    _, h1 = solve(alpha, beta_star, N=400, T=1.0)
    t, hT = solve(alpha, beta_star / T ** (2 * alpha), N=400, T=T)
    np.testing.assert_allclose(hT, h1, rtol=1e-12, atol=1e-14)
    assert t[-1] == T


@pytest.mark.parametrize("alpha, beta", [(0.2, 0.5), (0.6, 50.0), (1.0, 3.0)])
def test_preconditioner_shift_changes_iterations_not_the_solution(alpha, beta, monkeypatch):
    import fracosc.scheme as scheme
    results = {}
    for thetas in ((0.5,), (1.0,)):
        monkeypatch.setattr(scheme, "_THETAS", thetas)
        results[thetas] = solve(alpha, beta, N=20000, method="fast")
    a, b = results[(0.5,)], results[(1.0,)]
    assert a.success and b.success
    np.testing.assert_allclose(a.h, b.h, rtol=0, atol=1e-12)


def test_refinement_reaches_target_when_cg_stops_early(monkeypatch):
    # a CG stopped far too early (rtol 1e-5) is repaired by refinement on the true residual
    import fracosc.scheme as scheme
    from fracosc.scheme import residual_target
    ref = solve(0.5, 2.0, N=5000, method="fast")
    orig_cg = scheme._cg
    monkeypatch.setattr(scheme, "_cg", lambda apply, g, rtol, y0=None: orig_cg(apply, g, 1e-5, y0))
    r = solve(0.5, 2.0, N=5000, method="fast")
    assert r.success and r.residual <= residual_target(5000)
    assert len(r.nit) >= 2                  # one CG solve plus at least one refinement
    np.testing.assert_allclose(r.h, ref.h, rtol=0, atol=1e-12)


@pytest.mark.parametrize("alpha, beta", [(0.2, 0.5), (0.72, 3.1), (1.0, 10.0)])
def test_warm_started_solve_with_shared_operator_equals_cold_solve(alpha, beta):
    # the fit's path (a finite-difference step in beta): the operator of one alpha shared, the
    # preconditioner of the nearby beta reused, CG started from its solution: the cold solve's answer
    from fracosc.scheme import _operator, _solve_fast, residual_target
    N = 2000
    ref = solve(alpha, beta, N=N)
    op = _operator(alpha, N)
    _, _, x_w_near = _solve_fast(alpha, (1 + 1e-6) * beta, N, 1.0 / N, 1.0, np.zeros(N - 1), op)
    x, info, _ = _solve_fast(alpha, beta, N, 1.0 / N, 1.0, np.zeros(N - 1), op, x_w_near)
    assert info.success and info.residual <= residual_target(N)
    assert sum(info.cg_iterations) < sum(ref.nit)          # the warm start saves iterations
    np.testing.assert_allclose(x, ref.h[1:N], rtol=0, atol=1e-11)


@pytest.mark.slow
@pytest.mark.parametrize("alpha, beta", [(0.6, 2.0), (0.2, 0.5), (1.0, 10.0)])
def test_long_transforms_through_fftw_equal_pocketfft(alpha, beta, monkeypatch):
    # N = 150,000: transforms of 300,000 points >= FFTW_MIN go through FFTW when pyFFTW is installed
    pytest.importorskip("pyfftw")
    from fracosc import scheme
    N = 150_000
    assert scipy_fast_len(2 * (N - 1)) >= scheme.FFTW_MIN
    calls = []
    real_plan = scheme._fftw_plan
    monkeypatch.setattr(scheme, "_fftw_plan", lambda n: calls.append(n) or real_plan(n))
    r_fftw = solve(alpha, beta, N=N)
    assert calls and min(calls) >= scheme.FFTW_MIN
    monkeypatch.setitem(scheme._FFTW, "module", None)          # as without pyFFTW
    r_pocket = solve(alpha, beta, N=N)
    assert r_fftw.info.success and r_pocket.info.success
    np.testing.assert_allclose(r_fftw.h, r_pocket.h, rtol=0, atol=1e-12)
    if alpha == 1.0:
        assert np.max(np.abs(r_fftw.h - sinh_solution(beta, r_fftw.t))) < 1e-9


def test_the_fits_grids_never_reach_fftw():
    # the largest solve of a fit (Richardson 4 x MAX_GRID intervals) transforms fewer than FFTW_MIN points,
    # so a fit's answers are the same with and without pyFFTW
    from fracosc import fitting, scheme
    assert scipy_fast_len(2 * (4 * fitting.MAX_GRID)) < scheme.FFTW_MIN


def scipy_fast_len(n):
    return scipy.fft.next_fast_len(n, real=True)
