"""The discrete fractional oscillator, eq. (16)-(18) of the paper, solved exactly as printed.

Eq. (8), ``D_{T-}^alpha D_{0+}^alpha h* + beta h* = 0`` on [0, T] with
h*(0) = 0, h*(T) = h_end (eq. 15), is discretised on the uniform grid
t_k = k dt, dt = T/N, as (eq. 16), for k = 1..N-1,

    dt**(-2 alpha) * sum_{i=k}^{N} w(k,i) * sum_{j=0}^{i} v(i,j) h*_j + beta h*_k = f_k

(f = 0 in the paper; an optional forcing f is added for manufactured solutions).
v (eq. 17) is the L1 formula of the left Caputo/Riemann-Liouville derivative
(equal here because h*_0 = 0); w (eq. 18) is the L1 formula of the *right* Caputo
derivative including its minus sign, which eq. (10) does not print. As printed the
scheme at alpha = 1 is therefore the central difference of ``-h'' + beta h = 0``,
whose solution is h_end sinh(sqrt(beta) t)/sinh(sqrt(beta) T), not the sine of
eq. (11). We implement the scheme as printed.

0**0: the weights contain 0**(1-alpha); for alpha < 1 it is 0 and alpha = 1 is taken
as the limit alpha -> 1-, so 0**(1-alpha) is 0 throughout (Python's 0.0**0.0 == 1.0
would give a different, wrong scheme at alpha = 1).

Structure used by the fast path (x = h*_1..h*_{N-1}, all weights / Gamma(2-alpha)):
  * v(i,0) multiplies h*_0 = 0 and drops out; (V h*)_i for i <= N-1 is L x with L the
    lower-triangular Toeplitz matrix of l_0 = 1,
    l_m = (m+1)**p - 2 m**p + (m-1)**p, p = 1 - alpha;
  * w(k,i), i = k..N-1, is the upper-triangular Toeplitz L^T of the same sequence;
  * the column w(k,N) = (N-k-1)**p - (N-k)**p times the full row (V h*)_N =
    v_N . x + l_0 h_end (v_N,j = l_{N-j}) is a rank-one term.
  So (L^T L + c I + w v_N^T) x = dt**(2 alpha) f - w l_0 h_end, c = beta dt**(2 alpha).
  L^T L + c I is symmetric positive definite; it is solved by preconditioned
  conjugate gradients with the preconditioner (B^T B)^{-1}, B = L + theta sqrt(c) I
  (lower-triangular Toeplitz, inverted by FFT-based series inversion). Because
  L + L^T is diagonally dominant (l_0 >= sum |l_m|), theta = 1 gives A <= B^T B <= 2 A:
  condition number at most 2 for every N, alpha and beta; theta is picked per solve from
  the symbol (`_choose_theta`), which saves 2-5 of the 12-14 iterations at alpha < 1. The
  rank-one term is handled by Sherman-Morrison (one CG solve without forcing, two with);
  its right-hand side B^-T w comes from the inverse series without FFTs. The true residual
  of eq. (16) is checked once, with iterative refinement only when it is above
  `residual_target(N)`. Cost O(N log N) time, O(N) memory; an unforced solve at N = 1e6
  takes 4 full-size FFTs per CG iteration (7-8 at alpha < 1, 3 at alpha = 1) and about 13
  more (the symbol, the series inverse, the final product and the true residual).

About 700 lines: the weights, the dense and fast solvers, the FFT products and the
preconditioner share private helpers and are tested together.
"""
from dataclasses import dataclass
import math
import numbers
import os
import threading
import warnings

import numpy as np
import scipy.fft
import scipy.linalg
from scipy.special import gamma

__all__ = ["solve", "solve_info", "SolveInfo", "SolveResult", "SolveWarning", "residual_target", "dense_system", "DENSE_MAX_N", "AUTO_DENSE_MAX_N"]

#: largest N accepted by method="dense" (the (N-1)^2 matrix and the O(N^3) assembly)
DENSE_MAX_N = 6000
#: method="auto" uses the dense path up to this N (it is faster there)
AUTO_DENSE_MAX_N = 16
#: relative residual at which conjugate gradients stops (preconditioned kappa <= 2)
CG_RTOL = 1e-13
#: a residual that stopped falling (rounding floor) is accepted below this
CG_ACCEPT_RTOL = 1e-10
CG_MAXITER = 200
_DENSE_TOEPLITZ_MAX = 256  # below this size Toeplitz products use a dense matrix
_SERIES_FROM = 32  # m from which l_m is evaluated by its binomial series (no cancellation)


# ---------------------------------------------------------------------------
# input checks
def check_alpha(alpha):
    """alpha in (0, 1] as a float, else ValueError naming the value and range."""
    a = _real("alpha", alpha)
    if not 0.0 < a <= 1.0:
        raise ValueError(f"alpha must be in (0, 1]; got alpha={alpha!r}")
    return a


def check_beta(beta):
    b = _real("beta", beta)
    if not b >= 0.0:
        raise ValueError(f"beta must be finite and >= 0; got beta={beta!r}")
    return b


def check_N(N, minimum=2):
    if isinstance(N, bool) or not isinstance(N, numbers.Real):
        raise ValueError(f"N must be an integer >= {minimum}; got N={N!r}")
    if isinstance(N, numbers.Integral):
        n = int(N)
    elif math.isfinite(float(N)) and float(N).is_integer():
        n = int(N)
    else:
        raise ValueError(f"N must be an integer >= {minimum}; got N={N!r}")
    if n < minimum:
        raise ValueError(f"N must be an integer >= {minimum}; got N={N!r}")
    return n


def check_T(T):
    t = _real("T", T)
    if not t > 0.0:
        raise ValueError(f"T must be finite and > 0 (seconds); got T={T!r}")
    return t


def _real(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite real number; got {name}={value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite real number; got {name}={value!r}")
    return x


# ---------------------------------------------------------------------------
# weights of eq. (17)-(18)
def _pow_p(m, p):
    """m**p for integer m >= 0 with 0**p := 0 (the alpha -> 1- limit, also at p = 0)."""
    m = np.asarray(m, dtype=float)
    return np.where(m > 0, np.abs(m) ** p, 0.0)


def _binomial_tail(out, M, p, coefs, n_terms, power):
    """out[m] = m**p sum_k coefs[k] y**(k+1), y = m**-power, for m = _SERIES_FROM..M-1, by Horner
    in y: n_terms = (terms below m = 1024, terms from m = 1024 on)."""
    for lo_m, hi_m, n in ((_SERIES_FROM, min(M, 1024), n_terms[0]), (1024, M, n_terms[1])):
        if hi_m <= lo_m:
            continue
        m = np.arange(lo_m, hi_m, dtype=float)
        y = m * m if power == 2 else m.copy()
        np.reciprocal(y, out=y)
        series = np.full_like(m, coefs[n - 1])
        for c_k in coefs[n - 2::-1]:
            series *= y
            series += c_k
        series *= y
        np.power(m, p, out=m)
        m *= series
        out[lo_m:hi_m] = m


def first_differences(p, M):
    """d_m = (m+1)**p - m**p for m = 0..M-1 (d_0 = 1), without cancellation."""
    d = np.ones(M)
    mm = np.arange(1, min(M, _SERIES_FROM), dtype=float)
    d[1:1 + mm.size] = mm ** p * np.expm1(p * np.log1p(1.0 / mm))
    # from m = 32 on: m**p sum_k C(p, k) m**-k by Horner in 1/m (12 terms below m = 1024,
    # 6 from there: the rest below 1e-17 of the first)
    coefs, coef = [], 1.0
    for k in range(12):
        coef *= (p - k) / (k + 1)
        coefs.append(coef)
    _binomial_tail(d, M, p, coefs, (12, 6), 1)
    return d


def l_sequence(alpha, M):
    """l_0..l_{M-1} of eq. (17) (j = 1..k), divided by Gamma(2 - alpha).

    l_0 = 1, l_m = (m+1)**p - 2 m**p + (m-1)**p with p = 1 - alpha and 0**p = 0.
    For m >= 32 the binomial series m**p * 2 * sum_k C(p, 2k) m**(-2k) is used, so
    the tiny second differences keep full relative precision at large m.
    """
    p = 1.0 - alpha
    l = np.empty(M)
    l[0] = 1.0
    m_direct = np.arange(1, min(M, _SERIES_FROM))
    l[1:1 + m_direct.size] = _pow_p(m_direct + 1, p) - 2.0 * _pow_p(m_direct, p) + _pow_p(m_direct - 1, p)
    if M > _SERIES_FROM:
        coefs, coef, j = [], 1.0, 0
        for k in range(1, 9):  # C(p, 2k), k = 1..8
            for _ in range(2):
                coef *= (p - j) / (j + 1)
                j += 1
            coefs.append(coef)
        # sum_k C(p, 2k) x**(2k) by Horner in x**2: 8 terms below m = 1024 (x**2 <= 1/1024,
        # the rest < 1e-20), 4 from m = 1024 on (x**2 <= 1e-6: the rest < 1e-24 of the first)
        _binomial_tail(l, M, p, coefs, (8, 4), 2)
        l[_SERIES_FROM:] *= 2.0
    l /= gamma(2.0 - alpha)
    return l


def w_last_column(alpha, N):
    """w(k, N) of eq. (18) for k = 1..N-1: ((N-k-1)**p - (N-k)**p) / Gamma(2-alpha)."""
    p = 1.0 - alpha
    d = first_differences(p, N - 1)   # d_{r-1} with r = N - k = N-1 .. 1
    return -d[::-1] / gamma(2.0 - alpha)


def v_weight(alpha, k, j):
    """v(k, j) of eq. (17), literally (arrays of integers k >= 1, 0 <= j <= k)."""
    p = 1.0 - alpha
    k = np.asarray(k)
    j = np.asarray(j)
    inner = _pow_p(k - j + 1, p) - 2.0 * _pow_p(k - j, p) + _pow_p(k - j - 1, p)
    first = -_pow_p(k, p) + _pow_p(k - 1, p)
    out = np.where(j == 0, first, np.where(j == k, 1.0, inner))
    out = np.where((j < 0) | (j > k), 0.0, out)
    return out / gamma(2.0 - alpha)


def w_weight(alpha, k, i, N):
    """w(k, i) of eq. (18), literally (arrays of integers 1 <= k <= N-1, k <= i <= N)."""
    p = 1.0 - alpha
    k = np.asarray(k)
    i = np.asarray(i)
    inner = _pow_p(i + 1 - k, p) - 2.0 * _pow_p(i - k, p) + _pow_p(i - k - 1, p)
    last = _pow_p(N - k - 1, p) - _pow_p(N - k, p)
    out = np.where(i == N, last, np.where(i == k, 1.0, inner))
    out = np.where((i < k) | (i > N), 0.0, out)
    return out / gamma(2.0 - alpha)


def dense_system(alpha, beta, N, T=1.0, h_end=1.0, f=None):
    """Matrix A and right-hand side b of eq. (16), assembled literally from eq. (17)-(18).

    Returns (A, b) with A x = b for x = h*_1..h*_{N-1}; O(N^2) memory, O(N^3) time.
    """
    alpha, beta, N, T = check_alpha(alpha), check_beta(beta), check_N(N), check_T(T)
    dt = T / N
    k = np.arange(1, N)
    i = np.arange(0, N + 1)
    W = w_weight(alpha, k[:, None], i[None, :], N)          # rows k = 1..N-1, cols i = 0..N
    V = v_weight(alpha, i[:, None], i[None, :])             # rows i = 0..N,  cols j = 0..N
    V[0, :] = 0.0                                           # i = 0 never occurs (i >= k >= 1)
    WV = W @ V                                              # sum_i w(k,i) sum_j v(i,j) .
    A = dt ** (-2.0 * alpha) * WV[:, 1:N] + beta * np.eye(N - 1)
    b = _forcing(f, N, dt) - dt ** (-2.0 * alpha) * WV[:, N] * float(h_end)   # h*_0 = 0 drops
    return A, b


# ---------------------------------------------------------------------------
# fast path
_FFT_CALLS = [0]   # FFTs of the fast path since import (read by bench.fracosc_speed; not thread-safe)


def _pocketfft():
    """scipy.fft's own pocketfft module, called directly (its r2c / c2r skip scipy.fft's
    argument handling, about 15 us a call: as much as a transform of a few thousand points),
    or None when this scipy's module does not give scipy.fft's results bit for bit."""
    try:
        from scipy.fft._pocketfft import pypocketfft as pp
        x = np.zeros(16)
        x[:11] = np.linspace(-1.0, 2.0, 11) ** 3
        X = pp.r2c(x, (0,), True, 0, None, 1)
        if np.array_equal(X, scipy.fft.rfft(x[:11], 16)) and \
                np.array_equal(pp.c2r(X, (0,), 16, False, 2, None, 1), scipy.fft.irfft(X, 16)):
            return pp
    except Exception:   # noqa: BLE001 (any failure: use the public scipy.fft)
        pass
    return None


_PP = _pocketfft()


_BUFFERS = threading.local()   # per thread: {n: [zero-padded input buffer, length written]}


#: transforms of at least this many points go through FFTW (pyFFTW, the optional extra `fast`), when it is
#: installed: 2.7x faster than pocketfft at the 2,000,000 points of the N = 1e6 solve on one core. Shorter
#: ones stay on pocketfft bit for bit, and with them every solve of a fit (N <= 4 x 8192 intervals,
#: transforms of at most 65,536 points), so the fits' answers do not depend on whether it is installed.
FFTW_MIN = 1 << 18
_FFTW = {}      # "module": pyfftw or None, imported at the first long transform
_PLANS = threading.local()     # per thread: {n: [real in, complex out, forward, complex in, real out, backward, written]}


def _fftw_plan(n):
    """The single-thread FFTW plans (FFTW_ESTIMATE: 0.1 s to make at 2e6 points) and buffers of length
    n, or None without pyFFTW."""
    if "module" not in _FFTW:
        try:
            import pyfftw
            _FFTW["module"] = pyfftw
        except ImportError:
            _FFTW["module"] = None
    fftw = _FFTW["module"]
    if fftw is None:
        return None

    def make():
        a, b = fftw.empty_aligned(n, dtype="float64"), fftw.empty_aligned(n // 2 + 1, dtype="complex128")
        c, d = fftw.empty_aligned(n // 2 + 1, dtype="complex128"), fftw.empty_aligned(n, dtype="float64")
        a[:] = 0.0
        fwd = fftw.FFTW(a, b, flags=("FFTW_ESTIMATE",), threads=1)
        bwd = fftw.FFTW(c, d, direction="FFTW_BACKWARD", flags=("FFTW_ESTIMATE",), threads=1)
        return [a, b, fwd, c, d, bwd, 0]
    return _thread_cache(_PLANS, n, 2, make)


def _thread_cache(local, n, keep, make):
    """This thread's entry n of the cache `local` (a threading.local), made by make() when missing;
    the cache is emptied first when it already holds `keep` entries."""
    entries = getattr(local, "d", None)
    if entries is None:
        entries = local.d = {}
    if n not in entries:
        if len(entries) >= keep:
            entries.clear()
        entries[n] = make()
    return entries[n]


def _rfft(x, n):
    """scipy.fft.rfft(x, n) on one thread (x zero-padded to n; len(x) <= n)."""
    _FFT_CALLS[0] += 1
    if n >= FFTW_MIN and x.size <= n:
        plan = _fftw_plan(n)
        if plan is not None:
            plan[6] = _pad_into(plan[0], x, plan[6])
            plan[2]()
            return plan[1].copy()
    if _PP is None or x.size > n:
        return scipy.fft.rfft(x, n, workers=1)
    entry = _thread_cache(_BUFFERS, n, 8, lambda: [np.zeros(n), 0])
    entry[1] = _pad_into(entry[0], x, entry[1])
    return _PP.r2c(entry[0], (0,), True, 0, None, 1)


def _pad_into(buf, x, written):
    """x into the start of buf, zeros after it (clearing only what an earlier, longer x of the
    `written` points left); returns len(x), the new `written`."""
    buf[:x.size] = x
    if written > x.size:
        buf[x.size:written] = 0.0
    return x.size


def _irfft(X, n):
    """scipy.fft.irfft(X, n) on one thread (X of length n // 2 + 1)."""
    _FFT_CALLS[0] += 1
    if n >= FFTW_MIN and X.size == n // 2 + 1:
        plan = _fftw_plan(n)
        if plan is not None:
            c, d, bwd = plan[3], plan[4], plan[5]
            c[:] = X
            bwd(normalise_idft=True)          # FFTW's c2r overwrites c: it is this call's copy of X
            return d.copy()
    if _PP is None or X.size != n // 2 + 1:
        return scipy.fft.irfft(X, n, workers=1)
    return _PP.c2r(X, (0,), n, False, 2, None, 1)


def _dot(a, b):
    """a . b without BLAS (einsum's own loop): BLAS threads slow short vectors down."""
    return float(np.einsum("i,i->", a, b))


def _norm(a):
    return math.sqrt(_dot(a, a))


class _LowerToeplitz:
    """Lower-triangular Toeplitz matrix of first column c (length n): by FFT (2 FFTs per
    product), or as a dense matrix when n is small (then a product is cheaper than two FFTs)."""

    def __init__(self, c):
        self.n = c.size
        if self.n <= _DENSE_TOEPLITZ_MAX:
            self.dense = scipy.linalg.toeplitz(c, np.zeros(self.n))
        else:
            self.dense = None
            self.nfft = scipy.fft.next_fast_len(2 * self.n, real=True)
            self.spec = _rfft(c, self.nfft)

    def matvec(self, x):
        if self.dense is not None:
            return self.dense @ x
        X = _rfft(x, self.nfft)
        X *= self.spec
        return _irfft(X, self.nfft)[:self.n]

    def rmatvec(self, x):  # transpose: J L J with J the reversal
        if self.dense is not None:
            return self.dense.T @ x
        return self.matvec(x[::-1])[::-1]


def _series_inverse(c):
    """First column of the inverse of the lower-triangular Toeplitz matrix of c: the first
    min(n, 256) coefficients by a dense triangular solve (exact), then Newton steps
    y <- y - y (c y - 1), each doubling the number of exact coefficients (FFT). Both products
    of a step are cyclic of length >= m (the new number of coefficients): the wrapped-around
    terms fall on coefficients below len(y) of c y, which the step does not use, and beyond
    m - 2 of e y, which do not exist (5 FFTs of length m a step, not 1.5 m)."""
    n = c.size
    m0 = min(n, _DENSE_TOEPLITZ_MAX)
    e1 = np.zeros(m0)
    e1[0] = 1.0
    y = scipy.linalg.solve_triangular(scipy.linalg.toeplitz(c[:m0], np.zeros(m0)), e1, lower=True)
    while y.size < n:
        m = min(2 * y.size, n)
        nfft = scipy.fft.next_fast_len(m, real=True)
        spec_y = _rfft(y, nfft)                   # shared by both products
        e = _irfft(_rfft(c[:m], nfft) * spec_y, nfft)[y.size:m]   # c*y = 1 + O(x^len(y))
        y = np.concatenate([y, -_irfft(_rfft(e, nfft) * spec_y, nfft)[:m - y.size]])
    return y


@dataclass(frozen=True)
class SolveInfo:
    """What a solve did: method, CG iterations per solve, relative residual of eq. (16)
    (|A x - b| / |b|, computed afresh from x), success, message, FFTs used."""
    method: str
    cg_iterations: tuple
    residual: float
    success: bool = True
    message: str = ""
    n_fft: int = 0


class SolveWarning(RuntimeWarning):
    """eq. (16) solved less accurately than `CG_RTOL` (the result is still returned)."""


class SolveResult(tuple):
    """Result of `solve`, unpacking as ``t, h = solve(...)`` (like a tuple (t, h)).

    Attributes: t (s), h (unit of h_end), success, message, residual (relative residual
    of eq. (16), recomputed from h), nit (CG iterations per solve), method, n_fft.
    """

    def __new__(cls, t, h, info):
        self = super().__new__(cls, (t, h))
        self.t, self.h, self.info = t, h, info
        self.success, self.message, self.residual = info.success, info.message, info.residual
        self.nit, self.method, self.n_fft = info.cg_iterations, info.method, info.n_fft
        return self

    def __repr__(self):
        return (f"SolveResult(success={self.success}, message={self.message!r}, residual={self.residual:.3g}, "
                f"nit={self.nit}, method={self.method!r}, N={self.t.size - 1})")


def _forcing(f, N, dt):
    t_int = dt * np.arange(1, N)
    if f is None:
        return np.zeros(N - 1)
    vals = np.array(f(t_int) if callable(f) else f, dtype=float)
    if vals.ndim == 0:
        vals = np.full(N - 1, float(vals))
    if vals.shape != (N - 1,):
        raise ValueError(f"f must be a callable of t or an array of the N-1 = {N - 1} interior values; "
                         f"got shape {vals.shape}")
    if not np.all(np.isfinite(vals)):
        raise ValueError("f must be finite at every interior grid point t_1..t_{N-1}")
    return vals


def _cg(apply, g, rtol, y0=None):
    """Conjugate gradients for the SPD system M y = g (M via `apply`), from y0 (default 0).

    Written out rather than scipy.sparse.linalg.cg: scipy 1.10 and >= 1.12 differ in the
    tolerance keyword and 1.10 stagnates above 1e-13. Stops at recursive relative residual
    rtol or at a stall (not halved in 3 iterations: the rounding floor); returns the best
    iterate and the iteration count. The caller checks the TRUE residual of eq. (16)
    (`_solve_fast`) and refines when it is above the target. The residual is relative to
    |g| from any start, so a warm start y0 ends at the same accuracy in fewer iterations.
    """
    gnorm = _norm(g)
    if gnorm == 0.0:
        return np.zeros_like(g), 0
    if y0 is None:
        y, r = np.zeros_like(g), g.copy()
    else:
        y, r = y0, g - apply(y0)
        if not _norm(r) < gnorm:                  # a start worse than y = 0: start from 0
            y, r = np.zeros_like(g), g.copy()
    best_y, best, stalled, its = y, _norm(r) / gnorm, 0, 0
    if best <= rtol:
        return y, 0
    d, rr = r.copy(), _dot(r, r)
    while its < CG_MAXITER:
        its += 1
        Md = apply(d)
        step = rr / _dot(d, Md)
        y = y + step * d
        r -= step * Md
        rr_new = _dot(r, r)
        rel = math.sqrt(rr_new) / gnorm
        stalled = stalled + 1 if rel >= 0.5 * best else 0
        if rel < best:
            best, best_y = rel, y
        if rel <= rtol or stalled >= 3:
            break
        d *= rr_new / rr
        d += r
        rr = rr_new
    return best_y, its


#: shifts theta of the preconditioner B = L + theta sqrt(c) I tried (the one with the smallest
#: spread of the symbol ratio is used; theta = 1 gives the bound kappa <= 2)
_THETAS = (0.5, 0.7, 1.0)
#: above this many symbol values the shift is chosen by a model CG run (`_predicted_iterations`)
#: among _THETAS_LARGE; below it the spread proxy is used (cheaper than the iterations it would save)
_PREDICT_FROM = 8192
_THETAS_LARGE = (1.0, 0.7, 0.5, 0.35)
_PREDICT_POINTS = 4096     # symbol values of the model CG run (every k-th of the FFT grid)


def _symbol_ratio(l_spec, c, theta):
    """(|l^|^2 + c) / |l^ + theta sqrt(c)|^2: the symbol of B^-T A B^-1 on the FFT grid (A =
    L^T L + c I, B = L + theta sqrt(c) I), the circulant approximation of its eigenvalues."""
    a2 = l_spec.real ** 2 + l_spec.imag ** 2
    return (a2 + c) / (a2 + (2.0 * theta * math.sqrt(c)) * l_spec.real + theta * theta * c)


def _predicted_iterations(ratio, rtol, weight=None, maxiter=60):
    """CG iterations to reach rtol on the diagonal system diag(ratio) y = sqrt(weight): a model
    of the preconditioned system by its symbol, weight = the number of grid frequencies each
    value stands for (measured: within 1 of the true count)."""
    y_r = np.ones_like(ratio) if weight is None else np.sqrt(weight)
    d = y_r.copy()
    rr = float(y_r @ y_r)
    stop = rtol * rtol * rr
    for k in range(1, maxiter + 1):
        md = ratio * d
        step = rr / float(d @ md)
        y_r -= step * md
        rr_new = float(y_r @ y_r)
        if rr_new <= stop:
            return k
        d *= rr_new / rr
        d += y_r
        rr = rr_new
    return maxiter


def _choose_theta(l_spec, c, rtol=CG_RTOL):
    """theta of the preconditioner shift q = theta sqrt(c). Large grids (more than
    _PREDICT_FROM symbol values): the theta of _THETAS_LARGE with the fewest iterations of a
    model CG run on the symbol ratio of A to B^T B (`_predicted_iterations`; at N = 1e6 7-8
    iterations instead of 9-10 at alpha 0.2-0.6). Smaller grids: the theta of _THETAS
    minimising max/min of that ratio over the FFT grid (9-10 iterations instead of 12-14 at
    alpha 0.2-0.8, beta <= 3; theta = 1 stays best at alpha = 1 and large beta). The choice
    changes only the iteration count, not the solution."""
    if c == 0.0:
        return 1.0
    if l_spec.size > _PREDICT_FROM:
        # every low frequency (where c matters), then every k-th, each standing for k values
        k = max(1, (l_spec.size - _PREDICT_POINTS) // _PREDICT_POINTS)
        idx = np.concatenate([np.arange(_PREDICT_POINTS), np.arange(_PREDICT_POINTS, l_spec.size, k)])
        weight = np.where(idx < _PREDICT_POINTS, 1.0, float(k))
        sub = l_spec[idx]
        its = [_predicted_iterations(_symbol_ratio(sub, c, th), rtol, weight) for th in _THETAS_LARGE]
        return _THETAS_LARGE[int(np.argmin(its))]   # ties: the larger theta (first)
    s = math.sqrt(c)
    a2 = l_spec.real ** 2 + l_spec.imag ** 2
    num = a2 + c
    best, theta_best = math.inf, 1.0
    for theta in _THETAS:
        ratio = num / (a2 + (2.0 * theta * s) * l_spec.real + theta * theta * c)
        spread = float(ratio.max() / ratio.min())
        if spread < best * (1.0 - 1e-3):
            best, theta_best = spread, theta
    return theta_best


def _operator(alpha, N):
    """The parts of eq. (16) that depend on (alpha, N) only: (l_0..l_{N-1}, w(k, N), v(N, j),
    L, the symbol of L on the FFT grid) - shared by every beta (`_solve_fast`'s `setup`)."""
    n = N - 1
    l_full = l_sequence(alpha, N)                 # l_0..l_{N-1} (eq. 17, / Gamma(2-alpha))
    w = w_last_column(alpha, N)                   # w(k, N), k = 1..N-1 (eq. 18)
    v = l_full[1:][::-1]                          # v(N, j) = l_{N-j}, j = 1..N-1
    L = _LowerToeplitz(l_full[:n])
    l_spec = L.spec if L.dense is None else scipy.fft.rfft(l_full[:n], scipy.fft.next_fast_len(2 * n, real=True))
    return {"l_full": l_full, "w": w, "v": v, "L": L, "l_spec": l_spec, "precond": None}


#: a preconditioner built for c' is reused for c when c / c' lies in this range (the split
#: form below is exact for any shift q; only the CG iteration count depends on it)
_REUSE_C = (0.99, 1.01)


def _solve_fast(alpha, beta, N, dt, h_end, rhs, setup=None, x_w0=None):
    """eq. (16) as (L^T L + c I + w v^T) x = dt^{2a} f - w l_0 h_end (module doc), by CG on
    the split-preconditioned M = B^-T (L^T L + c I) B^-1, B = L + q I, q = theta sqrt(c).
    With L = B - q I, M = I - q (B^-1 + B^-T) + (q^2 + c) B^-T B^-1, so one product M y
    costs one B^-1 and one B^-T product: 4 FFTs of size 2N. The rank-one column w(k, N)
    by Sherman-Morrison; the true residual of the full eq. (16) is computed once from x,
    and only when it is above the target one or two steps of iterative refinement follow.

    setup: a dict of `_operator(alpha, N)` reused between calls (it keeps the last
    preconditioner); x_w0: a start for x_w = A^-1 w (from a nearby solve; fewer CG
    iterations, the same tolerance). Returns (x, info, x_w)."""
    fft0 = _FFT_CALLS[0]
    n = N - 1
    c = beta * dt ** (2.0 * alpha)
    if setup is None:
        setup = _operator(alpha, N)
    l_full, w, v, L = setup["l_full"], setup["w"], setup["v"], setup["L"]
    q, Binv, g_w = _preconditioner(setup, c, N)
    cq = q * q + c

    def apply_M(y):                               # B^-T (L^T L + c I) B^-1 y
        u = Binv.matvec(y)
        z = u * (-cq)
        z += q * y
        out = Binv.rmatvec(z)                     # M y = y - q u - B^-T (q y - cq u)
        u *= -q
        u += y
        u -= out
        return u

    rtol = 0.25 * residual_target(N)
    iterations = []

    def solve_A(r, x0=None, g=None):              # (L^T L + c I)^-1 r, from x0 (None: 0); g = B^-T r
        y0 = None if x0 is None else L.matvec(x0) + q * x0     # y = B x
        y, its = _cg(apply_M, Binv.rmatvec(r) if g is None else g, rtol, y0)
        iterations.append(its)
        return Binv.matvec(y)

    def full_residual(x):                         # b - (L^T L + c I + w v^T) x, from x
        Lx = L.matvec(x)
        return b - (L.rmatvec(Lx) + c * x + w * _dot(v, x))

    # Sherman-Morrison for the column w(k, N): with x_w = A^{-1} w, A_full^{-1} r = z - x_w
    # (v.z) / (1 + v.x_w), z = A^{-1} r; without forcing x = -x_w l_0 h_end / (1 + v.x_w)
    # (a plain scaling of x_w: no cancellation, one CG solve).
    x_w = solve_A(w, x_w0, g_w)
    vw = _dot(v, x_w)
    denominator = 1.0 + vw                        # det(full) / det(L^T L + c I); > 0 in all tests
    if not abs(denominator) > 1e-12 * (1.0 + abs(vw)):
        msg = (f"eq. (16) is numerically singular (Sherman-Morrison denominator {denominator:.3g}) "
               f"at alpha={alpha}, beta={beta}, N={N}")
        return np.full(n, np.nan), SolveInfo("fast", tuple(iterations), math.inf, False, msg,
                                             _FFT_CALLS[0] - fft0), x_w
    b = dt ** (2.0 * alpha) * rhs - w * (l_full[0] * h_end)   # (V h*)_N = v_N . x + l_0 h_end
    bnorm = max(_norm(b), np.finfo(float).tiny)
    if np.any(rhs != 0.0):
        z = solve_A(b)
        x = z - x_w * (_dot(v, z) / denominator)
    else:
        x = x_w * (-(l_full[0] * h_end) / denominator)

    def correction(r):                            # A_full^-1 r (Sherman-Morrison, as above)
        z = solve_A(r)
        return z - x_w * (_dot(v, z) / denominator)
    x, rel = _refine(x, full_residual, correction, bnorm, residual_target(N))
    return x, _info("fast", tuple(iterations), rel, N, _FFT_CALLS[0] - fft0), x_w


def _preconditioner(setup, c, N):
    """(q, B^-1, B^-T w) of the preconditioner B = L + q I, q = theta sqrt(c), for c = beta dt^(2 alpha):
    the one kept in `setup` when its c is within _REUSE_C, else a new one (theta by `_choose_theta`,
    B^-1 by Newton series inversion), kept in setup["precond"]."""
    pre = setup["precond"]
    if pre is not None and (pre[0] == c or (pre[0] > 0 and _REUSE_C[0] <= c / pre[0] <= _REUSE_C[1])):
        return pre[1], pre[2], pre[3]
    n = N - 1
    l_full = setup["l_full"]
    q = _choose_theta(setup["l_spec"], c, 0.25 * residual_target(N)) * math.sqrt(c)
    b_seq = l_full[:n].copy()
    b_seq[0] += q
    y_inv = _series_inverse(b_seq)
    Binv = _LowerToeplitz(y_inv)
    # B^-T w without FFTs: w = -J d (J the reversal) with d_m = (m+1)**p - m**p (eq. 18, / Gamma)
    # the partial sums of l (eq. 17): d = S l, S the lower-triangular matrix of ones, and
    # Toeplitz lower-triangular matrices commute, so B^-1 d = S B^-1 L e_0 = S (e_0 - q B^-1 e_0)
    # and B^-T w = -J B^-1 d = -J cumsum(e_0 - q y_inv)
    e = -q * y_inv
    e[0] += 1.0
    g_w = -np.cumsum(e)[::-1]
    setup["precond"] = (c, q, Binv, g_w)
    return q, Binv, g_w


def _refine(x, full_residual, correction, bnorm, target):
    """(x, relative residual): up to two steps of iterative refinement of eq. (16) on its true
    residual, while the residual is above `target` and each step at least halves it."""
    res = full_residual(x)
    rel = _norm(res) / bnorm
    for _ in range(2):
        if rel <= target:
            break
        x_new = x + correction(res)
        res_new = full_residual(x_new)
        rel_new = _norm(res_new) / bnorm
        if not rel_new < 0.5 * rel:               # no gain: the rounding floor
            if rel_new < rel:
                x, res, rel = x_new, res_new, rel_new
            break
        x, res, rel = x_new, res_new, rel_new
    return x, rel


def residual_target(N):
    """Relative residual of eq. (16) that `solve` calls converged: CG_RTOL, widened by the
    rounding floor of the FFT products, about eps sqrt(N) (measured: <= 1e-13 at N = 1e6)."""
    return max(CG_RTOL, 2e-15 * math.sqrt(N))


def _info(method, iterations, rel, N, n_fft):
    target = residual_target(N)
    if rel <= target:
        return SolveInfo(method, iterations, rel, True, f"converged: relative residual {rel:.2g}", n_fft)
    if rel <= CG_ACCEPT_RTOL:
        msg = (f"relative residual {rel:.2g} above the target {target:.2g} (rounding floor); "
               f"h is accurate to about {rel:.1g} of h_end")
        return SolveInfo(method, iterations, rel, True, msg, n_fft)
    msg = (f"did not converge: relative residual {rel:.3g} after CG iterations {iterations}; "
           f"please report alpha, beta, N")
    return SolveInfo(method, iterations, rel, False, msg, n_fft)


def _solve_dense(alpha, beta, N, T, h_end, f):
    if N > DENSE_MAX_N:
        raise ValueError(f"N must be <= {DENSE_MAX_N} for method='dense' (O(N^2) memory); got N={N}")
    A, b = dense_system(alpha, beta, N, T, h_end, f)
    x = scipy.linalg.solve(A, b)
    rel = float(np.linalg.norm(A @ x - b) / max(np.linalg.norm(b), np.finfo(float).tiny))
    return x, _info("dense", (), rel, N, 0)


#: bytes per grid interval of the fast path, measured peak (tracemalloc) about 150 N; with margin
FAST_BYTES_PER_N = 250


def available_memory():
    """Bytes of memory available to a new allocation (MemAvailable of /proc/meminfo), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(N, method="fast"):
    """ValueError when solving with N intervals needs more memory than is available."""
    need = 8 * (N - 1) ** 2 * 3 if method == "dense" else FAST_BYTES_PER_N * N
    if need < 2 ** 26:                            # below 64 MiB: not worth reading /proc/meminfo
        return
    avail = available_memory()
    if avail is not None and need > avail:
        raise ValueError(f"N={N} needs about {need / 2 ** 30:.3g} GiB, more than the "
                         f"{avail / 2 ** 30:.3g} GiB of memory available; choose a smaller N")


def solve_info(alpha, beta, N=1000, T=1.0, h_end=1.0, f=None, method="auto"):
    """Like `solve`, returning (t, h, SolveInfo)."""
    r = solve(alpha, beta, N, T, h_end, f, method)
    return r.t, r.h, r.info


def solve(alpha, beta, N=1000, T=1.0, h_end=1.0, f=None, method="auto"):
    """Solve the discrete fractional oscillator eq. (16)-(18) exactly as printed.

    Parameters
    ----------
    alpha : order in (0, 1]; alpha = 1 is the limit alpha -> 1- (0**(1-alpha) = 0).
    beta : coefficient >= 0 of eq. (8) on the time scale of [0, T] (unit s**(-2 alpha)
        when T is in seconds; with T = 1 it is the dimensionless beta* of t* = t/T).
    N : number of grid intervals (>= 2); dt = T/N.
    T : length of the interval [0, T] (s).
    h_end : final condition h*(T) (eq. 15; h_bed, any unit).
    f : optional forcing added to the right-hand side of eq. (16): callable of the
        interior times t_1..t_{N-1} or an array of N-1 values (for manufactured solutions).
    method : "dense" (literal assembly of eq. 16-18 and a dense solve, N <= 6000),
        "fast" (Toeplitz + FFT + preconditioned CG, O(N log N) time, O(N) memory) or
        "auto" (dense for N <= 16, fast above).

    Returns
    -------
    SolveResult : unpacks as ``t, h`` (arrays of length N+1, t_k = k T/N, h[0] = 0,
        h[N] = h_end); also .success, .message, .residual (relative residual of eq. 16,
        recomputed from h), .nit (CG iterations), .method, .n_fft. Warns (SolveWarning)
        when the residual is above `residual_target(N)`.
    """
    alpha, beta, N, T = check_alpha(alpha), check_beta(beta), check_N(N), check_T(T)
    h_end = _real("h_end", h_end)
    if method not in ("auto", "dense", "fast"):
        raise ValueError(f"method must be one of 'auto', 'dense', 'fast'; got method={method!r}")
    use_dense = method == "dense" or (method == "auto" and N <= AUTO_DENSE_MAX_N)
    if not (use_dense and N > DENSE_MAX_N):
        check_memory(N, "dense" if use_dense else "fast")
    dt = T / N
    rhs = _forcing(f, N, dt)
    if use_dense:
        x, info = _solve_dense(alpha, beta, N, T, h_end, rhs)
    else:
        x, info, _ = _solve_fast(alpha, beta, N, dt, h_end, rhs)
    if not info.success or info.residual > residual_target(N):
        warnings.warn(f"fracosc.solve(alpha={alpha}, beta={beta}, N={N}): {info.message}", SolveWarning,
                      stacklevel=2)
    h = np.empty(N + 1)
    h[0], h[1:N], h[N] = 0.0, x, h_end
    t = np.linspace(0.0, T, N + 1)
    return SolveResult(t, h, info)
