"""The global minimum of a fit: the multi-start over a grid of (alpha, beta*, T), the local fits
from the best starts, the other local minima within the 95 % threshold, and the refinement of the
model grid (Richardson N, 2N, 4N doubled until its error is small against the standard errors)."""
import numpy as np

from .model import _predict, _unit_model
from .problem import _standard_errors
from .profile import LEVEL_2, _f_threshold

_ALPHA_GRID = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)
_BETA_GRID = (0.0, 0.3, 1.0, 2.0, 3.0, 5.0, 10.0, 30.0)
_N_START = 128               # model grid of the starting-value search and the multi-start
#: ftol = xtol of the multi-start's local fits on the coarse grid (their minima are only starts
#: of the refined fit)
START_TOL = 1e-5
#: the model grid is refined until its estimated error is below this x each standard error
GRID_ERROR_SE = 0.2
#: largest base grid N of the Richardson model (the finest grid solved is 4 x this)
MAX_GRID = 8192
#: a local fit of the multi-start within this many units of 2 cost / s**2 of the best (coarse
#: grid) is refitted as a candidate second minimum (the 95 % threshold is about 4; the coarse
#: plain grid is biased at small alpha, so the margin is wide)
MODE_Z2 = 30.0


def _grid_for(alpha):
    """Base grid N of the Richardson model (N, 2N, 4N) for an alpha (the scheme converges
    like N^-0.4 at alpha 0.2 and like N^-1 above 0.5); `_refine_grid` doubles it until the
    grid error is below GRID_ERROR_SE se, so a small base costs nothing in accuracy."""
    return 128 if alpha >= 0.6 else (256 if alpha >= 0.35 else 512)


def _starts(prob, partial, alpha0, beta0):
    """Starting values: every (alpha, beta, T) of a grid on the coarse plain model (h_end by
    linear projection when free), sorted by cost; returns (all starts, the chosen ones: the best
    and the best in each quarter of the T range). A start is (sse, alpha, beta, T, h_end)."""
    t, hstar, T_fixed, h_end_fixed = prob.t, prob.hstar, prob.T_fixed, prob.h_end_fixed
    if T_fixed is not None:
        T_grid = np.array([T_fixed])
    elif partial:
        T_grid = np.geomspace(prob.lo[2], prob.hi[2], 40)
    else:
        T_grid = np.linspace(prob.lo[2], prob.hi[2], 40)
    starts = []
    t_star = np.clip(t[None, :] / T_grid[:, None], 0.0, 1.0)      # one row per T of the grid
    alphas = _ALPHA_GRID if alpha0 is None else (alpha0,)
    betas = _BETA_GRID if beta0 is None else (beta0,)
    _start_models(prob.cache, alphas, betas, partial)
    for a in alphas:
        for b in betas:
            grid, u = _unit_model(a, b, _N_START, prob.cache, partial)
            shapes = np.interp(t_star, grid, u)
            if h_end_fixed is not None:
                h_s = np.full(T_grid.size, h_end_fixed)
            else:                                  # h_end by linear projection, per T
                h_s = (shapes @ hstar) / np.maximum(np.einsum("ij,ij->i", shapes, shapes), 1e-300)
            sse = np.einsum("ij,ij->i", h_s[:, None] * shapes - hstar, h_s[:, None] * shapes - hstar)
            starts += [(float(sse[k]), a, b, float(T_grid[k]), float(h_s[k])) for k in range(T_grid.size)]
    by_T = [min(starts[k::T_grid.size], key=lambda q: q[0]) for k in range(T_grid.size)]   # best start per T
    starts.sort(key=lambda q: q[0])
    chosen = [starts[0]]
    if partial and T_fixed is None:           # the best start of every basin of the cost over T
        sse_T = np.array([q[0] for q in by_T])
        k_min = [k for k in range(T_grid.size) if (k == 0 or sse_T[k] <= sse_T[k - 1])
                 and (k == T_grid.size - 1 or sse_T[k] <= sse_T[k + 1])]
        for k in sorted(k_min, key=lambda k: sse_T[k])[:3]:
            if all(by_T[k] is not q for q in chosen):
                chosen.append(by_T[k])
    if T_fixed is None:                       # the best start in each quarter of the T range
        edges = np.linspace(T_grid[0], T_grid[-1], 5) if not partial else np.geomspace(T_grid[0], T_grid[-1], 5)
        for q in range(4):
            inside = [st for st in starts if edges[q] <= st[3] <= edges[q + 1]]
            if inside and inside[0] is not chosen[0]:
                chosen.append(inside[0])
    return starts, chosen


#: the model cache of a fit right after its start grid's models, by (alphas, betas, extrapolate):
#: the same for every record (the models do not depend on the data), so computed once per process
_START_CACHES = {}


def _start_models(cache, alphas, betas, extrapolate):
    """Fill the fit's empty model `cache` with the unit models of the start grid (N = _N_START) as
    computing them in order would leave it (solutions, operators with their last preconditioner,
    warm starts), from a copy kept in _START_CACHES: the fit's later solves start from the same
    state, so its answers are the same as without the copy, bit for bit."""
    key = (tuple(alphas), tuple(betas), bool(extrapolate))
    if cache or key not in _START_CACHES:
        fresh = not cache
        for a in alphas:
            for b in betas:
                _unit_model(a, b, _N_START, cache, extrapolate)
        if fresh:
            _START_CACHES[key] = _copy_cache(cache)
        return
    cache.update(_copy_cache(_START_CACHES[key]))


def _copy_cache(cache):
    """A copy of a model cache that later solves cannot change: the dicts of operators (whose
    "precond" entry a solve replaces) are copied; the arrays are never written in place."""
    out = dict(cache)
    for k, ops in cache.items():
        if isinstance(k, tuple) and k[0] == "operators":
            out[k] = {a: dict(setup) for a, setup in ops.items()}
    return out


def _best_local_fit(prob, chosen):
    """(lowest-cost local fit from the chosen starts on the coarse plain grid, evaluations); the
    other local fits are kept in prob.others (candidate second minima, `_other_modes`)."""
    best, nfev, fits = None, 0, []
    for st in chosen:
        n_start = _grid_for(st[1]) if prob.partial else _N_START     # partial: the final model's base grid
        r = prob.local(prob.pack(*st[1:]), n_start, prob.partial, with_jac=False, tol=START_TOL)
        nfev += r.nfev
        fits.append(r)
        if best is None or r.cost < best.cost:
            best = r
    # the others, less those in the best one's basin (alpha and T within 1 %): candidate second minima
    same = [0, 2] if "T" in prob.names else [0]
    prob.others = [r for r in fits if r is not best and
                   any(abs(r.x[j] - best.x[j]) > 0.01 * max(abs(best.x[j]), 1e-12) for j in same)]
    return best, nfev


def _other_modes(prob, res, n_grid, grid, grid_error):
    """(res, n_grid, grid, grid_error, modes, evaluations): the multi-start's other local minima
    whose coarse cost is within MODE_Z2 (in units of 2 cost / s**2) of the best, each refined on
    its own model grid (`_refine_grid`: the grid error of a mode at small alpha can be larger than
    the best's) and kept when distinct (alpha or T apart by more than 1e-3 relative) and within
    the 95 % threshold; one that comes out lower than res replaces it (res then joins the modes).
    modes: [(local fit, its grid N)]."""
    m, p = prob.t.size, len(prob.names)
    best_coarse = min([res] + prob.others, key=lambda r: r.cost).cost
    s2c = 2.0 * best_coarse / max(m - p, 1)
    z2sq = _f_threshold(LEVEL_2, m - p)
    cand = [r for r in prob.others if 2.0 * (r.cost - best_coarse) / s2c <= MODE_Z2]
    modes, nfev = [], 0
    for r in cand:
        rr, n_m, grid_m, gerr_m, nf = _refine_grid(prob, r, True, None, [])
        nfev += nf
        s2 = 2.0 * min(res.cost, rr.cost) / max(m - p, 1)
        distinct = all(abs(rr.x[j] - q.x[j]) > 1e-3 * max(abs(q.x[j]), 1e-12)
                       for q in [res] + [mm for mm, _ in modes] for j in ([0, 2] if "T" in prob.names else [0]))
        if not distinct or 2.0 * (rr.cost - min(res.cost, rr.cost)) / s2 > z2sq:
            continue
        if rr.cost < res.cost:
            (res, n_grid, grid, grid_error), (rr, n_m) = (rr, n_m, grid_m, gerr_m), (res, n_grid)
        modes.append((rr, n_m))
    return res, n_grid, grid, grid_error, modes, nfev


def _refine_grid(prob, best, auto_N, N, notes):
    """The final model from `best`: Richardson N, 2N, 4N doubled until the linearised shift of
    the estimate on doubling is below GRID_ERROR_SE x each se (auto_N), or the plain grid N.
    Returns (least-squares result, N, grid label, {name: grid error}, evaluations)."""
    t, nfev = prob.t, 0
    if not auto_N:
        res = prob.local(best.x, N, False)
        return res, N, "plain", {}, res.nfev
    n_grid = _grid_for(best.x[0])
    while True:
        res = prob.local(best.x, n_grid, True)
        nfev += res.nfev
        se, cov, weak, _ = _standard_errors(res.jac, res.cost, t.size)
        # the shift of the estimate when the grid is doubled, by linearisation
        a_, b_, T_, h_ = prob.unpack(res.x)
        d_model = (_predict(t, a_, b_, T_, h_, 2 * n_grid, prob.cache, True)
                   - _predict(t, a_, b_, T_, h_, n_grid, prob.cache, True))
        shift = np.linalg.lstsq(res.jac, -d_model, rcond=None)[0]
        ratio = np.where(np.isfinite(se) & (se > 0), np.abs(shift) / np.where(se > 0, se, 1.0), 0.0)
        if np.all(ratio[~weak] <= GRID_ERROR_SE) or 2 * n_grid > MAX_GRID:
            break
        n_grid, best = 2 * n_grid, res
    grid_error = {nm: float(abs(shift[i])) for i, nm in enumerate(prob.names)}
    if not np.all(ratio[~weak] <= GRID_ERROR_SE):
        notes.append(f"model grid error up to {ratio[~weak].max():.2g} se at the largest grid "
                     f"N = {n_grid} (MAX_GRID)")
    return res, n_grid, f"richardson {n_grid},{2 * n_grid},{4 * n_grid}", grid_error, nfev
