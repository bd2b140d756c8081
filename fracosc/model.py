"""The fit's model: the scheme's unit solution of eq. (16)-(18) (h*(0) = 0, h*(1) = 1 on t* in [0, 1]),
its Richardson limit N -> inf, and its C1 cubic Hermite interpolant at t/T (`_predict`).

Every function takes the fit's model `cache` (a dict): a fit evaluates many nearby (alpha, beta*)
and the solutions, the operators of the last few alphas and the warm starts are kept there.
"""
import math
import warnings

import numpy as np

from .scheme import AUTO_DENSE_MAX_N, SolveWarning, _operator, _solve_fast, residual_target, solve


def _unit_solution(alpha, beta, N, cache):
    """Unit solution h*_0..h*_N (T = 1, h_end = 1) on the grid of N intervals (cached).

    As `solve(alpha, beta, N)`, with what the fit's many nearby solves share: the operator
    of one alpha (`scheme._operator`, with its last preconditioner) and, as the start of
    the conjugate gradients, the last solution on the same grid (same tolerance)."""
    key = (alpha, beta, N)
    if key not in cache:
        if N <= AUTO_DENSE_MAX_N:
            r = solve(alpha, beta, N=N, T=1.0, h_end=1.0)
            if not r.success:
                raise RuntimeError(r.message)
            cache[key] = r.h
            return cache[key]
        ops = cache.setdefault(("operators", N), {})   # the last few alphas (FD steps alternate)
        if alpha not in ops:
            if len(ops) >= 3:
                del ops[next(iter(ops))]
            ops[alpha] = _operator(alpha, N)
        op = ops[alpha]
        wkey = ("warm", N)
        x, info, x_w = _solve_fast(alpha, beta, N, 1.0 / N, 1.0, np.zeros(N - 1), op, cache.get(wkey))
        if not info.success:
            raise RuntimeError(info.message)
        if info.residual > residual_target(N):
            warnings.warn(f"fracosc.solve(alpha={alpha}, beta={beta}, N={N}): {info.message}", SolveWarning,
                          stacklevel=2)
        cache[wkey] = x_w
        h = np.empty(N + 1)
        h[0], h[1:N], h[N] = 0.0, x, 1.0
        cache[key] = h
    return cache[key]


def _unit_model(alpha, beta, N, cache, extrapolate):
    """(grid of t*, model h*(t*)/h_end) of the scheme eq. (16)-(18).

    extrapolate=True: the limit N -> inf estimated by Richardson from the grids N, 2N, 4N
    (on the nodes of N) with the observed ratio r = |u_4N - u_2N| / |u_2N - u_N| of the
    grid errors, u = u_4N + (u_4N - u_2N) r / (1 - r), r in [0.05, 0.9]. The L1 scheme
    converges like N^-p with p between about 0.4 (alpha 0.2) and 1 (alpha >= 0.5).
    """
    key = ("model", alpha, beta, N, extrapolate)
    if key not in cache:
        if not extrapolate:
            cache[key] = _unit_solution(alpha, beta, N, cache)
        else:
            u1 = _unit_solution(alpha, beta, N, cache)
            u2 = _unit_solution(alpha, beta, 2 * N, cache)[::2]
            u4 = _unit_solution(alpha, beta, 4 * N, cache)[::4]
            d1, d2 = u2 - u1, u4 - u2
            n1 = math.sqrt(float(np.einsum("i,i->", d1, d1)))
            n2 = math.sqrt(float(np.einsum("i,i->", d2, d2)))
            r = min(max(n2 / n1, 0.05), 0.9) if n1 > 0 else 0.05
            cache[key] = u4 + d2 * (r / (1.0 - r))
    gkey = ("grid", N)
    if gkey not in cache:
        cache[gkey] = np.linspace(0.0, 1.0, N + 1)
    return cache[gkey], cache[key]


def _hermite(s, c, derivative=False):
    """The C1 cubic Hermite interpolant of a unit model on the uniform grid of [0, 1] at s in
    [0, 1] (c: its coefficients, `_unit_curve`); with derivative=True also du/ds. C1 (unlike
    linear interpolation), so the cost is smooth in T: no ripple from samples crossing grid nodes."""
    c0, c1, c2, c3 = c
    n = c0.size
    x = np.clip(s, 0.0, 1.0) * n
    k = np.minimum(x.astype(np.intp), n - 1)
    tau = x - k
    a0, a1, a2, a3 = c0[k], c1[k], c2[k], c3[k]
    val = ((a3 * tau + a2) * tau + a1) * tau + a0
    if not derivative:
        return val
    return val, n * ((3.0 * a3 * tau + 2.0 * a2) * tau + a1)


def _unit_curve(alpha, beta, N, cache, extrapolate):
    """Per-interval cubic coefficients (c0, c1, c2, c3) of the C1 Hermite interpolant of the unit
    model (nodal slopes by second-order differences), u = c0 + c1 tau + c2 tau**2 + c3 tau**3 on
    interval k (tau in [0, 1]); cached with the model."""
    key = ("curve", alpha, beta, N, extrapolate)
    if key not in cache:
        _, u = _unit_model(alpha, beta, N, cache, extrapolate)
        n = u.size - 1
        d = np.gradient(u, 1.0 / n) / n                 # slopes per interval length
        u0, u1, d0, d1 = u[:-1], u[1:], d[:-1], d[1:]
        cache[key] = (u0.copy(), d0.copy(), 3.0 * (u1 - u0) - 2.0 * d0 - d1, 2.0 * (u0 - u1) + d0 + d1)
    return cache[key]


def _predict(t, alpha, beta, T, h_end, N, cache, extrapolate=False):
    """h_end u(t/T): the unit model (`_unit_model`) by C1 cubic Hermite interpolation, h_end after T."""
    return h_end * _hermite(np.clip(t / T, 0.0, 1.0), _unit_curve(alpha, beta, N, cache, extrapolate))
