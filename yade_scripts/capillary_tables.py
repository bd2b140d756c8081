#!/usr/bin/env python3
"""Capillary-bridge tables ``M(r=...)`` for YADE's Scholtès law, from the Laplace-Young equation.

YADE's ``Law2_ScGeom_CapillaryPhys_Capillarity`` interpolates liquid-bridge solutions from
ten text files ``M(r=1)``, ``M(r=1.1)``, ..., ``M(r=10)`` (r = R2/R1 >= 1, zero contact angle)
that Debian does not ship. This module is OUR generator for them (pure numpy/scipy, no YADE):

    python3 yade_scripts/capillary_tables.py generate --out DIR [--grid reduced|full] [--r 1 1.1 ...]
    python3 yade_scripts/capillary_tables.py check DIR

Physics (all lengths in units of the larger radius R2, as in the files). A pendular bridge
between spheres of radii 1/r and 1 at suction u* = uc R2 / gamma (uc = u_gas - u_liquid, Pa;
gamma surface tension, N/m) has an axisymmetric profile rho(z) with constant mean curvature,
the Laplace-Young equation (Lian 1993; Duriez & Wan 2017 eq. 5):

    rho'' = (1 + rho'^2) / rho + u* (1 + rho'^2)^(3/2).

With psi the tangent angle of the profile (rho' = tan psi) it has the first integral
C = rho cos psi + u*/2 rho^2 = F / (2 pi gamma R2), the dimensionless bridge force (gorge
tension plus suction on the gorge), and psi grows monotonically along the profile, so psi is
the integration variable: rho(psi) = 2C / (cos psi + sqrt(cos^2 psi + 2 u* C)) and
z, volume, area and the fabric integrals nn11, nn33 are quadratures over psi in
[delta1 - pi/2, pi/2 - delta2] (delta1, delta2 the filling angles on the small and large
sphere; sin^2 delta2 = C / (1 + u*/2) at zero contact angle). Quadrature: Gauss-Legendre
(scipy.special.roots_legendre) on a cosine-clustered map; ``bridge_ivp`` integrates the raw
ODE with scipy.integrate.solve_ivp as an independent check (tests compare the two).

For each suction the stable bridges are those with delta1 above the one of largest gap
(the rupture gap; Duriez 2017 selects V >= V_rupture, the same set). The file grid follows
YADE's writesCapFile.m: n_dist gaps linear in [0, maxD] (maxD = rupture gap at u* = 0),
and suctions {0} + geometric from 0.002 to UC_MAX[r] (Scholtès' historical maxima); a gap
block lists the suctions whose rupture gap reaches that gap. A gap below the smallest
stable gap of a suction (weak suction: delta1 would exceed 90 deg) is extrapolated linearly
from the two bridges of largest delta1, as writesCapFile.m does.

File format (what YADE's reader, class ``Tableau`` in Law2_ScGeom_CapillaryPhys_Capillarity.cpp,
parses): line 1 the ratio r, line 2 the number of gap blocks; each block a line whose first
number is its row count (rest ignored), then that many rows of 8 numbers
[d*, u*, V*, F*, delta1 (deg), delta2 (deg), nn11*, nn33*], u* ascending from 0; the block's
gap is its last row's d*; gaps ascend from 0. ``YadeTable`` re-implements the reader's
interpolation (bilinear in d*, u*, V = 0 beyond the table = no bridge) for tests.
"""
import argparse
import hashlib
import json
import math
import os
import sys
import time

import numpy as np
from scipy import integrate, optimize, special

GENERATOR_VERSION = "1.0"
# The ten radius ratios the reader opens, in this order (NB_R_VALUES = 10 in YADE).
R_VALUES = (1.0, 1.1, 1.25, 1.5, 1.75, 2.0, 3.0, 4.0, 5.0, 10.0)
# Largest suction u* per r: Scholtès' historical values (initial guesses in writesCapFile.m);
# at r = 1 the filling angle at contact is then ~2 deg. Larger u* -> YADE logs "No meniscus".
UC_MAX = {1.0: 1493.0, 1.1: 1567.0, 1.25: 1781.0, 1.5: 2137.0, 1.75: 2469.0, 2.0: 2849.0,
          3.0: 4274.0, 4.0: 5644.0, 5.0: 6987.0, 10.0: 14370.0}
UC_FIRST = 0.002            # first positive u* of the grid (writesCapFile.m)
# n_uc: suction values per file (with 0); n_dist: gap blocks; n_delta: delta1 samples per
# suction (brackets for the root finding; each bridge is then solved to 1e-12 in delta1).
GRIDS = {
    "reduced": {"n_uc": 120, "n_dist": 60, "n_delta": 240},
    "full": {"n_uc": 350, "n_dist": 80, "n_delta": 300},   # writesCapFile.m's sizes
}
N_QUAD = 96                 # Gauss-Legendre nodes per bridge quadrature
COLUMNS = [
    ("d*", "gap / R2 (surface to surface; 0 = contact)"),
    ("u*", "suction uc R2 / gamma, uc = u_gas - u_liquid (Pa), gamma (N/m)"),
    ("V*", "bridge volume / R2^3"),
    ("F*", "bridge force / (2 pi gamma R2), attractive > 0"),
    ("delta1", "filling angle on the smaller sphere, deg"),
    ("delta2", "filling angle on the larger sphere, deg"),
    ("nn11*", "integral of n1 n1 over the liquid-gas surface / R2^2 (= nn22)"),
    ("nn33*", "integral of n3 n3 over the liquid-gas surface / R2^2 (axis 3 = centre line)"),
]
QUANTITIES = ("dist", "V", "F", "delta1", "delta2", "nn11", "nn33")


def table_name(r):
    """File name YADE opens for ratio r: 'M(r=1)', 'M(r=1.25)', ... (MATLAB num2str)."""
    return f"M(r={float(r):g})"


def _check_r(r):
    if float(r) not in R_VALUES:
        raise ValueError(f"r = {r!r} is not one of YADE's ratios {R_VALUES}")
    return float(r)


# ----------------------------------------------------------------------------- one bridge
_GL_CACHE = {}


def _nodes(n):
    if n not in _GL_CACHE:
        x, w = special.roots_legendre(n)
        t = (x + 1.0) / 2.0                          # t in (0, 1), weights w/2
        _GL_CACHE[n] = (t, w / 2.0)
    return _GL_CACHE[n]


def bridge(r, u, delta1_deg, n=N_QUAD):
    """Bridge between spheres of radii 1/r and 1 (R2 = 1) at suction u* = u, filling angle delta1.

    delta1_deg may be an array; returns a dict of arrays (QUANTITIES: gap d*, V*, F* = C,
    delta1, delta2 in deg, nn11*, nn33*). Zero contact angle. Unphysical results (d* < 0,
    V* < 0) are returned as computed; callers select."""
    if r < 1.0:
        raise ValueError(f"r = {r} must be >= 1 (R2 / R1)")
    if u < 0.0:
        raise ValueError(f"u* = {u} must be >= 0 (the tables hold suctions only)")
    d1 = np.radians(np.atleast_1d(np.asarray(delta1_deg, dtype=float)))
    if np.any((d1 <= 0.0) | (d1 > np.pi / 2 + 1e-12)):
        raise ValueError(f"delta1 must be in (0, 90] deg, got {np.degrees(d1)}")
    s1 = np.sin(d1)
    c_force = s1 * s1 / r + 0.5 * u * s1 * s1 / (r * r)      # first integral at the left line
    d2 = np.arcsin(np.sqrt(np.minimum(c_force / (1.0 + 0.5 * u), 1.0)))
    a = d1 - np.pi / 2                                      # psi on the small sphere
    b = np.pi / 2 - d2                                      # psi on the large sphere
    t, w = _nodes(n)
    # cosine-clustered map psi(t): nodes dense near both contact lines
    span = (b - a)[:, None]
    psi = a[:, None] + span * (1.0 - np.cos(np.pi * t)) / 2.0
    jac = span * np.pi / 2.0 * np.sin(np.pi * t) * w
    cp, sp = np.cos(psi), np.sin(psi)
    q = np.sqrt(cp * cp + 2.0 * u * c_force[:, None])
    rho = 2.0 * c_force[:, None] / (cp + q)
    ds = rho / q * jac                                      # arc length element
    z_end = np.sum(cp * ds, axis=1)
    vol = np.pi * np.sum(rho * rho * cp * ds, axis=1)
    cd1, cd2 = np.cos(d1), np.cos(d2)
    vol -= np.pi / 3.0 * r ** -3 * (1 - cd1) ** 2 * (2 + cd1)   # spherical caps inside
    vol -= np.pi / 3.0 * (1 - cd2) ** 2 * (2 + cd2)
    return {
        "dist": z_end - (1 - cd1) / r - (1 - cd2),
        "V": vol,
        "F": c_force,
        "delta1": np.degrees(d1),
        "delta2": np.degrees(d2),
        "nn11": np.pi * np.sum(rho * cp * cp * ds, axis=1),
        "nn33": 2.0 * np.pi * np.sum(rho * sp * sp * ds, axis=1),
    }


def bridge_ivp(r, u, delta1_deg, rtol=1e-10):
    """Same bridge by integrating the Laplace-Young ODE with scipy.integrate.solve_ivp.

    States (rho, z, V) against psi: d rho/d psi = sin psi / k, dz/d psi = cos psi / k,
    k = cos psi / rho + u* (meridian curvature); no use of the first integral except for
    delta2. Returns dist, V, F (F from the neck: rho_n + u*/2 rho_n^2) as floats."""
    d1 = math.radians(delta1_deg)
    s1 = math.sin(d1)
    c_force = s1 * s1 / r + 0.5 * u * s1 * s1 / (r * r)
    d2 = math.asin(math.sqrt(min(c_force / (1.0 + 0.5 * u), 1.0)))

    def rhs(psi, y):
        k = math.cos(psi) / y[0] + u
        dz = math.cos(psi) / k
        return [math.sin(psi) / k, dz, math.pi * y[0] ** 2 * dz]

    sol = integrate.solve_ivp(rhs, (d1 - math.pi / 2, math.pi / 2 - d2), [s1 / r, 0.0, 0.0],
                              method="DOP853", rtol=rtol, atol=1e-13, dense_output=True)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed for r={r}, u*={u}, delta1={delta1_deg}: {sol.message}")
    rho_end, z_end, vol = sol.y[:, -1]
    rho_neck = float(sol.sol(0.0)[0])
    cd1, cd2 = math.cos(d1), math.cos(d2)
    vol -= math.pi / 3.0 * r ** -3 * (1 - cd1) ** 2 * (2 + cd1) + math.pi / 3.0 * (1 - cd2) ** 2 * (2 + cd2)
    return {"dist": z_end - (1 - cd1) / r - (1 - cd2), "V": vol,
            "F": rho_neck + 0.5 * u * rho_neck ** 2, "rho_end": rho_end, "rho_right": math.sin(d2)}


def _dist(r, u, delta1_deg):
    return float(bridge(r, u, delta1_deg)["dist"][0])


def stable_branch(r, u, n_delta=240):
    """Stable bridges at suction u*: (delta1 of rupture, rupture gap, delta1 samples, gaps).

    delta1 samples span (delta1_rupture, 90] deg; the gap decreases along them."""
    grid = np.linspace(90.0 / n_delta, 90.0, n_delta)
    dist = bridge(r, u, grid)["dist"]
    i = int(np.argmax(dist))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, n_delta - 1)]
    if i == n_delta - 1:                      # gap still rising at 90 deg: rupture there
        d_r, g_r = 90.0, float(dist[-1])
    else:
        res = optimize.minimize_scalar(lambda x: -_dist(r, u, x), bounds=(lo, hi),
                                       method="bounded", options={"xatol": 1e-10})
        d_r, g_r = float(res.x), float(-res.fun)
        if g_r < dist[i]:
            d_r, g_r = float(grid[i]), float(dist[i])
    keep = grid > d_r
    return d_r, g_r, np.concatenate([[d_r], grid[keep]]), np.concatenate([[g_r], dist[keep]])


def bridge_at_gap(r, u, gap, branch=None):
    """The stable bridge at suction u* and gap d* (dict of floats), or None beyond rupture.

    Gaps below the branch's smallest (delta1 would pass 90 deg) are extrapolated linearly."""
    d_r, g_r, deltas, gaps = branch if branch is not None else stable_branch(r, u)
    if gap > g_r:
        return None
    if gap >= gaps[-1]:
        j = int(np.searchsorted(-gaps, -gap))          # gaps descending
        j = min(max(j, 1), len(gaps) - 1)
        lo, hi = deltas[j - 1], deltas[j]
        f = lambda x: _dist(r, u, x) - gap
        if f(lo) * f(hi) > 0:                           # at the rupture point itself
            x = lo if abs(f(lo)) < abs(f(hi)) else hi
        else:
            x = optimize.brentq(f, lo, hi, xtol=1e-12, rtol=1e-14)
        b = bridge(r, u, x)
        return {k: float(v[0]) for k, v in b.items()}
    b = bridge(r, u, deltas[-2:])                     # extrapolation (writesCapFile.m)
    w = (gap - b["dist"][1]) / (b["dist"][0] - b["dist"][1])
    out = {k: float(v[1] + w * (v[0] - v[1])) for k, v in b.items()}
    out["dist"] = float(gap)
    return out


def max_gap(r):
    """maxD: the largest gap any bridge reaches, the rupture gap at u* = 0."""
    return stable_branch(r, 0.0)[1]


def uc_grid(r, n_uc):
    """u* values of a file: 0, then geometric from UC_FIRST to UC_MAX[r] (n_uc in all)."""
    return np.concatenate([[0.0], np.geomspace(UC_FIRST, UC_MAX[_check_r(r)], n_uc - 1)])


# ----------------------------------------------------------------------------- one file
def make_table(r, n_uc, n_dist, n_delta, progress=None):
    """Rows of the file for ratio r as a list of (gap, array of rows), and its summary."""
    r = _check_r(r)
    d_max = max_gap(r)
    gaps = np.linspace(0.0, d_max, n_dist)
    ucs = uc_grid(r, n_uc)
    columns = {i: [] for i in range(n_dist)}          # gap index -> rows
    alive = np.ones(n_dist, dtype=bool)               # contiguous u* prefix per gap
    t0 = time.time()
    for k, u in enumerate(ucs):
        branch = stable_branch(r, u, n_delta)
        for i, g in enumerate(gaps):
            if not alive[i]:
                continue
            if u == 0.0 and i == n_dist - 1:          # maxD is the rupture gap of u* = 0 itself
                b = bridge_at_gap(r, u, min(g, branch[1]), branch)
            else:
                b = bridge_at_gap(r, u, g, branch)
            if b is None or b["V"] < 0:
                alive[i] = False
                continue
            columns[i].append([g, u, b["V"], b["F"], b["delta1"], b["delta2"], b["nn11"], b["nn33"]])
        if progress is not None:
            progress(k + 1, len(ucs), time.time() - t0)
    blocks = [(g, np.array(columns[i])) for i, g in enumerate(gaps)]
    empty = [g for g, rows in blocks if len(rows) == 0]
    if empty:
        raise RuntimeError(f"r={r}: gap blocks without any bridge at d* = {empty} (YADE would crash)")
    summary = {"r": r, "maxD": d_max, "n_dist": n_dist, "n_uc": n_uc,
               "uc_max": float(ucs[-1]), "rows": int(sum(len(rows) for _, rows in blocks))}
    return blocks, summary


def format_table(r, blocks):
    """Text of one capillary file in the reader's format."""
    lines = [f"{float(r):g}", f"{len(blocks)}"]
    for _, rows in blocks:
        lines.append(f"{len(rows)}\t0\t0\t0\t0\t0\t0\t0")
        for row in rows:
            lines.append("\t".join([f"{row[0]:.12g}", f"{row[1]:.10g}"] + [f"{x:.8g}" for x in row[2:]]))
    return "\n".join(lines) + "\n"


def _write_atomic(path, text):
    """`text` to `path` atomically (case_io.write_atomic, a hidden temporary name beside it)."""
    import case_io
    folder, name = os.path.split(os.path.abspath(path))
    case_io.write_atomic(path, text, tmp=os.path.join(folder, f".tmp-{name}.part"))


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# ----------------------------------------------------------------------------- reader mirror
class YadeTable:
    """One capillary file, read and interpolated as YADE's reader does (for tests/analysis)."""

    def __init__(self, path):
        with open(path) as fh:
            tokens = fh.read().split("\n")
        self.path = path
        self.r = float(tokens[0])
        n_d = int(tokens[1])
        self.blocks = []                  # (gap, rows array)
        line = 2
        for _ in range(n_d):
            n_rows = int(float(tokens[line].split()[0]))
            rows = np.array([[float(x) for x in tokens[line + 1 + j].split()] for j in range(n_rows)])
            if n_rows == 0 or rows.shape[1] != 8:
                raise ValueError(f"{path}: block at line {line + 1} has {n_rows} rows of "
                                 f"{rows.shape[1] if n_rows else 0} numbers (need >= 1 rows of 8)")
            self.blocks.append((rows[-1, 0], rows))
            line += 1 + n_rows
        self.gaps = np.array([g for g, _ in self.blocks])

    @staticmethod
    def _in_block(rows, u):
        """Linear interpolation in u* inside one gap block; zeros if u* is off the block."""
        p = rows[:, 1]
        k = int(np.searchsorted(p, u, side="right"))     # first p > u
        if k == 0 or k >= len(p):
            if len(p) > 1 and p[-1] == u:
                return rows[-1, 2:].copy()
            return np.zeros(6)
        if p[k - 1] == u:
            return rows[k - 1, 2:].copy()
        w = (u - p[k - 1]) / (p[k] - p[k - 1])
        return rows[k - 1, 2:] + w * (rows[k, 2:] - rows[k - 1, 2:])

    def interpolate(self, gap, u):
        """[V*, F*, delta1, delta2, nn11*, nn33*] at gap d* (clipped at 0) and suction u* > 0."""
        gap = max(0.0, gap)
        for i, (g, rows) in enumerate(self.blocks):
            if g > gap:
                g0, rows0 = self.blocks[i - 1]
                w = (gap - g0) / (g - g0)
                return (1 - w) * self._in_block(rows0, u) + w * self._in_block(rows, u)
            if g == gap:
                return self._in_block(rows, u)
        return np.zeros(6)

    def force(self, r1, r2, gap, uc, gamma):
        """Force (N) YADE applies for radii r1, r2 (m), gap (m), suction uc (Pa), gamma (N/m)."""
        big = max(r1, r2)
        res = self.interpolate(gap / big, uc * big / gamma)
        return res[1] * 2 * math.pi * big * gamma


# ----------------------------------------------------------------------------- CLI
def _progress_printer(r, t_start_all, done_before, n_total_files):
    def show(k, n, elapsed):
        if k == n or k % max(1, n // 10) == 0:
            frac_file = k / n
            files_done = done_before + frac_file
            total_elapsed = time.time() - t_start_all
            eta = total_elapsed / files_done * (n_total_files - files_done) if files_done > 0 else float("nan")
            print(f"[{time.strftime('%H:%M:%S')}] {table_name(r)}: {k}/{n} suctions, "
                  f"{elapsed:.0f} s; all files {100 * files_done / n_total_files:.0f} %, ETA {eta:.0f} s",
                  flush=True)
    return show


def generate(out, grid="reduced", r_values=R_VALUES, log=print):
    """Write the files for r_values into out (atomic), update grid.json and SHA256SUMS."""
    if grid not in GRIDS:
        raise ValueError(f"--grid must be one of {sorted(GRIDS)}, got {grid!r}")
    r_values = [_check_r(r) for r in r_values]
    os.makedirs(out, exist_ok=True)
    meta_path = os.path.join(out, "grid.json")
    spec = GRIDS[grid]
    meta = {"generator": "yade_scripts/capillary_tables.py", "generator_version": GENERATOR_VERSION,
            "grid": grid, "grid_params": spec, "n_quad": N_QUAD, "contact_angle_deg": 0.0,
            "uc_first": UC_FIRST, "uc_max": {f"{k:g}": v for k, v in UC_MAX.items()},
            "columns": [{"name": n, "meaning": m} for n, m in COLUMNS],
            "units": ("dimensionless, lengths in units of the larger radius R2; u* = uc R2/gamma; "
                      "F = F* 2 pi gamma R2 (N) with gamma in N/m, uc in Pa, R2 in m; angles in deg"),
            "gap_grid": "linear, n_dist values in [0, maxD]", "suction_grid": "0, then geometric "
            "from uc_first to uc_max[r], n_uc in all; a gap block holds the suctions whose rupture "
            "gap reaches it", "files": {}}
    if os.path.exists(meta_path):
        with open(meta_path) as fh:
            old = json.load(fh)
        same = (old.get("generator_version"), old.get("grid"), old.get("grid_params")) == \
               (GENERATOR_VERSION, grid, spec)
        if same:
            meta["files"] = old.get("files", {})
        else:
            raise ValueError(f"{meta_path} was made with version {old.get('generator_version')} grid "
                             f"{old.get('grid')!r}; use an empty --out folder for version "
                             f"{GENERATOR_VERSION} grid {grid!r}")
    t_all = time.time()
    for j, r in enumerate(r_values):
        t0 = time.time()
        blocks, summary = make_table(r, spec["n_uc"], spec["n_dist"], spec["n_delta"],
                                     progress=_progress_printer(r, t_all, j, len(r_values)))
        path = os.path.join(out, table_name(r))
        _write_atomic(path, format_table(r, blocks))
        summary["seconds"] = round(time.time() - t0, 1)
        summary["bytes"] = os.path.getsize(path)
        meta["files"][table_name(r)] = summary
        meta["python"] = sys.version.split()[0]
        meta["numpy"], meta["scipy"] = np.__version__, __import__("scipy").__version__
        _write_atomic(meta_path, json.dumps(meta, indent=1, sort_keys=True) + "\n")
        _write_sums(out)
        log(f"wrote {path}: {summary['rows']} rows, maxD {summary['maxD']:.5f}, {summary['seconds']} s")
    return meta


def _write_sums(out):
    names = sorted(n for n in os.listdir(out) if n.startswith("M(r=") or n == "grid.json")
    _write_atomic(os.path.join(out, "SHA256SUMS"),
                  "".join(f"{_sha256(os.path.join(out, n))}  {n}\n" for n in names))


def check(folder):
    """Problems with folder's tables (list of strings; empty = all ten files present and intact)."""
    problems = []
    sums = os.path.join(folder, "SHA256SUMS")
    listed = {}
    if os.path.isfile(sums):
        with open(sums) as fh:
            for line in fh:
                digest, name = line.rstrip("\n").split("  ", 1)
                listed[name] = digest
    else:
        problems.append(f"{sums} is missing")
    for r in R_VALUES:
        name = table_name(r)
        path = os.path.join(folder, name)
        if not os.path.isfile(path):
            problems.append(f"{path} is missing")
        elif not listed:
            continue
        elif name not in listed:
            problems.append(f"{name} is not in {sums}")
        elif _sha256(path) != listed[name]:
            problems.append(f"{path}: SHA-256 differs from {sums}")
        else:
            try:
                tab = YadeTable(path)
            except (ValueError, IndexError) as err:
                problems.append(f"{path}: unreadable ({err})")
                continue
            if tab.r != r or tab.gaps[0] != 0.0 or np.any(np.diff(tab.gaps) <= 0):
                problems.append(f"{path}: r = {tab.r} or gaps not ascending from 0")
    return problems


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="write M(r=...) files, grid.json and SHA256SUMS")
    g.add_argument("--out", required=True)
    g.add_argument("--grid", default="reduced")
    g.add_argument("--r", nargs="+", type=float, default=list(R_VALUES),
                   help=f"ratios to make (default all of {R_VALUES})")
    c = sub.add_parser("check", help="verify the files against SHA256SUMS and parse them")
    c.add_argument("folder")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "generate":
            generate(args.out, args.grid, args.r)
            return 0
        problems = check(args.folder)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for p in problems:
        print(p)
    print("OK: all tables intact" if not problems else f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
