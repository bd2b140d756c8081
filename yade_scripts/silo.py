"""The Fig. 1 silo in YADE: fill, open the lock at t = 0, discharge, record (paper Sect. 2, 4).

Usage (SI units throughout; every option and its default: --help):
    yade -n -j1 -x yade_scripts/silo.py --cstar 0.25 --out results/dem/cstar-0.25 \\
         [--particles 3000] [--seed 1] [--dt {DT}] [--hopper pyramid|wedge] [--t-max 60] \\
         [--threads 1] [--law {LAWS}] [--walls dry|wet] \\
         [--vib-gamma G --vib-freq HZ] [--outlet 0.0425] [--force-factor F] [--vb V] [--scale S] [--force]
      --law defaults to hertz at c* = 0 and to {WET_LAW} (params.CALIBRATION["wet_law"]) above.
    yade-batch -j 2 --job-threads=1 yade_scripts/sweep.table yade_scripts/silo.py
      (table mode: parameters from the table's columns, see readParamsFromTable below;
       output folder results/dem/<description>)

Writes OUT/record.csv (t_s, h_m, mass_in_silo_kg, n_in_silo, every RECORD_DT of
simulated time from the opening of the lock), OUT/wall_stress.csv (z_m above the
outlet plane, sigma_n_Pa averaged over WALL_STRESS_WINDOW after opening) and
OUT/meta.json (every input, from params.py; every outcome; status "complete").
Files are written to temporary names and renamed; meta.json is written last and
removed first, so a killed run never looks complete. A case whose meta.json is
complete with the same inputs is skipped (use --force to rerun). One run writes a case
folder at a time (OUT/.silo.lock holds its pid). A full disk, a folder that cannot be
written or a corrupt saved fill ends the run with one line naming the path (exit status
1); bad options exit with status 2.

Every physical parameter comes from params.py (read its docstring for the
contact-law mapping and the CALIBRATION block). Provenance, the atomic writes and the table
format are case_io.py's. (One file of about 1,300 lines: the scene, its phases and its outputs
are one YADE script that yade-batch runs by path; its plain-Python part, the options, is
imported by sweep.py and the tests.)
"""
import argparse
import contextlib
import errno
import fcntl
import gzip
import hashlib
import json
import math
import os
import shutil
import socket
import sys
import tempfile
import time

import numpy as np

# under `yade -x` __file__ is /usr/bin/yade and argv[0] the script; under import, __file__
_SELF = __file__ if __file__.endswith(".py") else sys.argv[0]
HERE = os.path.dirname(os.path.abspath(_SELF))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
import case_io  # noqa: E402  (the folder is put on the path just above)
import params  # noqa: E402

REPO = os.path.dirname(HERE)


# ----------------------------------------------------------------------------- options
# THE option set of a case, shared by the command line and by yade-batch / sweep tables
# (a table column is an option name, `t_max` for --t-max): one default for each, so the
# same case has the same inputs either way. (name, type, default, help); ranges in validate().
SCALE_RANGE = (0.5, 4.0)     # --scale: allowed geometry scale factors S
OPTIONS = (
    ("cstar", float, 0.0, "dimensionless capillary cohesion c* = c / c_max in [0, 1] (Sect. 4)"),
    ("particles", int, params.N_PARTICLES, "number of spheres"),
    ("seed", int, 1, "seed of the radii and of the fill lattice jitter (0 .. 2**32-1)"),
    ("dt", float, params.DT, "time step, s"),
    ("hopper", str, params.HOPPER_DEFAULT, "pyramid (4 inclined walls) or wedge (2); quote it in a table"),
    ("t_max", float, params.T_MAX, "cap on simulated discharge time, s"),
    ("stall_t", float, params.STALL_T, "stop rule: no sphere has left the silo (crossed the outlet plane) "
                                       "for this long (s) and the rms speed is below V_DEAD: arched, or empty with a wall residue"),
    ("threads", int, 1, "OpenMP threads of the engines (<= yade -j)"),
    ("law", str, None, "contact law: scholtes (constant-suction bridges), viscel-cap (constant-volume "
                       "bridges, Willett), hertz (c* = 0 only), viscel (Weigert) or hertz-adhesion; "
                       "default params.default_law(c*)"),
    ("walls", str, "dry", "dry, or wet: liquid bridges between spheres and the walls too (wall_bridges.py; "
                          "none at c* = 0); quote it in a table"),
    ("vib_gamma", float, 0.0, "vertical vibration from the opening (modulated gravity): Gamma = A omega^2 / g "
                              "in [0, 1]; 0 = none"),
    ("vib_freq", float, 30.0, "frequency of the vibration, Hz, in [1, 200] (used when --vib-gamma > 0)"),
    ("outlet", float, params.OUTLET_W, "outlet width, m (Fig. 1: 0.0425), before --scale"),
    ("scale", float, 1.0, "geometry scale S in [%g, %g]: every Fig. 1 length (section, outlet, hopper and "
                          "vertical heights, fill-cloud top; not the 1 cm wall strips) times S at the SAME "
                          "sphere size; about 3000 S^3 --particles fill the same fraction" % SCALE_RANGE),
    ("force_factor", float, None, "override CALIBRATION bridge_force_factor (recorded in meta)"),
    ("vb", float, None, "override CALIBRATION Vb_m3, m^3 (recorded in meta)"),
    ("mu", float, None, "override the sphere-sphere friction coefficient mu_st(c*) of Sect. 4, set after the "
                        "fill on every contact (sensitivity studies; recorded in inputs.friction)"),
    ("phi_w", float, None, "override the wall friction angle phi_w(c*) of Table 1, deg, set after the fill"),
    ("betan", float, None, "override the Hertz-Mindlin damping ratio betan = betas = Hc of eq. (2) "
                           "(restitution), set after the fill; Hertz laws only"),
    ("vtk", str, None, "write a ParaView series of the discharge to this folder (YADE's VTKRecorder: "
                       "spheres with radius, velocity and id; the wall facets); off by default"),
    ("vtk_every", float, params.VTK_EVERY, "period of the --vtk output, simulated s"),
    ("fill_cache", str, os.environ.get("SILO_FILL_CACHE") or os.path.join(REPO, ".cache", "fills"),
     "folder of the saved fills, one per seed, particles, hopper, dt, physics family and code "
     "(default $SILO_FILL_CACHE, else .cache/fills in the repository)"),
)
SEED_MAX = 2 ** 32 - 1
OUTPUT_FILES = ("meta.json", "record.csv", "wall_stress.csv", "snapshots.npz")   # every file a run writes (meta last)


def _convert(name, kind, value):
    """A table cell or option value as `kind`, or ValueError naming the option."""
    if value is None:
        return None
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"--{name.replace('_', '-')} must be a string (quote it in a table), got {value!r}")
        return value
    if kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (kind is int and not isinstance(value, int)):
        raise ValueError(f"--{name.replace('_', '-')} must be {'an integer' if kind is int else 'a number'}, "
                         f"got {value!r}")
    return kind(value)


def _table_options():
    """The case of a yade-batch table line (YADE_BATCH=table:line): the same OPTIONS."""
    from yade import O, utils
    import yade.params
    try:
        utils.readParamsFromTable(noTableOk=True, **{name: default for name, _, default, _ in OPTIONS})
    except (NameError, SyntaxError, TypeError) as err:      # unknown column, or a cell that is no literal
        known = ", ".join(name for name, *_ in OPTIONS)
        raise ValueError(f"table {os.environ.get('YADE_BATCH', '?')}: {err} (columns: description, {known}; "
                         f"quote strings, e.g. hopper 'wedge')") from None
    tab = yade.params.table
    values = {name: _convert(name, kind, getattr(tab, name)) for name, kind, _, _ in OPTIONS}
    desc = O.tags["description"]
    return argparse.Namespace(**values, force=False, out=os.path.join(REPO, "results", "dem", desc))


def parse_options(argv):
    """Options from the command line, or from a yade-batch table when one is active."""
    if os.environ.get("YADE_BATCH"):                      # yade-batch sets YADE_BATCH=table:line
        opts = _table_options()
    else:
        p = argparse.ArgumentParser(prog="yade -n -x yade_scripts/silo.py",
                                    description=__doc__.replace("{DT}", "%g" % params.DT).replace(
                                        "{LAWS}", "|".join(params.LAWS)).replace(
                                        "{WET_LAW}", params.CALIBRATION["wet_law"]),
                                    formatter_class=_HelpFormatter)
        p.add_argument("--out", required=True, help="output folder of the case (a scratch folder for trials)")
        for name, kind, default, text in OPTIONS:
            required = name == "cstar"                    # a required option shows no default
            p.add_argument("--" + name.replace("_", "-"), type=kind,
                           default=argparse.SUPPRESS if required else default, required=required, help=text)
        p.add_argument("--force", action="store_true",
                       help="replace a complete record made with other inputs (its files are removed first)")
        opts = p.parse_args(argv)
    validate(opts)
    return opts


class _HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """--help keeps the module docstring's layout and shows every default."""


def lattice_geometry(r_max, scale=1.0):
    """(spacing a, half width w, lowest layer z0) of the fill lattice, m, for the largest radius
    r_max: the one definition lattice_positions builds and max_particles counts."""
    return (2.0 * r_max * 1.06, 0.5 * scale * params.SECTION_W - r_max * 1.03,
            scale * params.H_HOPPER + r_max * 1.05)


def max_particles(scale=1.0):
    """Most spheres the fill lattice holds below H_FILL_TOP (at the largest radius of the PSD),
    in the silo scaled by `scale`."""
    r_max = 0.5 * params.d_range()[1]
    a, w, z0 = lattice_geometry(r_max, scale)
    per_row = int(math.floor(2 * w / a + 1e-9)) + 1
    layers = int(math.floor((scale * params.H_FILL_TOP - r_max - z0) / a + 1e-9)) + 1
    return per_row ** 2 * layers


class EnvironmentProblem(Exception):
    """A full disk, a folder that cannot be written or a corrupt saved fill: one line naming the
    path and the remedy (exit status 1)."""


SPACE_MARGIN = 1 << 20       # bytes left free beyond a write's expected size (and the least free space)


def nearest_folder(path):
    """The nearest existing ancestor of path (path itself if it exists)."""
    parent = os.path.abspath(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    return parent


def check_space(path, nbytes, option):
    """EnvironmentProblem unless the file system of `path` has nbytes (expected size, bytes) plus a
    margin (the larger of SPACE_MARGIN and 10 %) free: a write that would fill the disk fails
    before it starts, not half-way."""
    need = nbytes + max(SPACE_MARGIN, nbytes // 10)
    free = shutil.disk_usage(nearest_folder(path)).free
    if free < need:
        raise EnvironmentProblem(f"{option} {path}: disk full ({free} bytes free, {need} needed): free space "
                                 f"there or give {option} on another disk")


def os_problem(err, path, option):
    """An EnvironmentProblem for an OSError on `path` (one line with the remedy)."""
    if err.errno in (errno.ENOSPC, errno.EDQUOT):
        remedy = f"free space there or give {option} on another disk"
    elif err.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        remedy = f"make it writable or give another {option}"
    else:
        remedy = f"check the path or give another {option}"
    return EnvironmentProblem(f"{option} {path}: {err.strerror or err}: {remedy}")


def check_out(out, option="--out"):
    """Refuse an --out (or --vtk, named by `option`) that cannot be a case folder, before anything
    is made: ValueError (usage), EnvironmentProblem for a disk without SPACE_MARGIN free."""
    path = os.path.abspath(out)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"{option} {out!r} is a file, not a folder")
    parent = nearest_folder(path)
    if not os.path.isdir(parent):
        raise ValueError(f"{option} {out!r}: {parent!r} is a file, so no folder can be made under it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {out!r}: {parent!r} is not writable")
    try:                                                # root passes os.access; a probe does not lie
        fd, probe = tempfile.mkstemp(prefix=".silo-probe-", dir=parent)
        os.close(fd)
        os.remove(probe)
    except OSError as err:
        raise ValueError(f"{option} {out!r}: cannot write in {parent!r} ({err.strerror})") from None
    check_space(out, 0, option)


def validate(opts, out=True):
    """Raise ValueError naming the option, its value and the allowed range. Plain Python (the
    sweep runner calls it with out=False before any case runs); under YADE it also checks
    --threads against yade -j."""
    for name, kind, _, _ in OPTIONS:
        setattr(opts, name, _convert(name, kind, getattr(opts, name)))
    params._check("--cstar", opts.cstar, 0.0, 1.0)
    if opts.hopper not in params.HOPPERS:
        raise ValueError(f"--hopper must be one of {params.HOPPERS}, got {opts.hopper!r}")
    if opts.law is None:
        opts.law = params.default_law(opts.cstar)
    params.check_law(opts.cstar, opts.law)
    params._check("--scale", opts.scale, *SCALE_RANGE)
    params._check("--particles", opts.particles, 20, max_particles(opts.scale))
    params._check("--seed", opts.seed, 0, SEED_MAX)
    params._check("--dt", opts.dt, 1e-8, params.dt_max(opts.law))
    params._check("--t-max", opts.t_max, params.RECORD_DT, 1000.0)
    params._check("--stall-t", opts.stall_t, 0.1, 100.0)
    params._check("--outlet", opts.outlet, 2 * params.d_range()[1] * 0.5, params.SECTION_W)
    if opts.force_factor is not None:
        params._check("--force-factor", opts.force_factor, 0.0, 1e6)
    if opts.vb is not None:
        params._check("--vb", opts.vb, 1e-15, 1e-6)
    if opts.mu is not None:
        params._check("--mu", opts.mu, 0.0, 2.0)
    if opts.phi_w is not None:
        params._check("--phi-w", opts.phi_w, 0.0, 60.0)
    if opts.walls not in params.WALLS:
        raise ValueError(f"--walls must be one of {params.WALLS}, got {opts.walls!r}")
    if opts.walls == "wet" and opts.cstar > 0 and opts.law == "viscel":
        raise ValueError("--walls wet: law viscel bridges the walls itself (Weigert); use viscel-cap or scholtes")
    params._check("--vib-gamma", opts.vib_gamma, *params.VIB_GAMMA_RANGE)
    params._check("--vib-freq", opts.vib_freq, *params.VIB_FREQ_RANGE)
    if opts.betan is not None:
        if opts.law in params.VISCEL_LAWS:
            raise ValueError(f"--betan is the Hertz-Mindlin damping ratio: not for --law {opts.law}")
        params._check("--betan", opts.betan, 0.0, 0.95)
    params._check("--vtk-every", opts.vtk_every, opts.dt, 1000.0)
    check_no_ignored(opts)
    try:
        from yade import O
        params._check("--threads", opts.threads, 1, max(1, O.numThreads))
    except ImportError:                                 # plain Python: yade -j is not known here
        params._check("--threads", opts.threads, 1, os.cpu_count() or 1)
    if opts.law == "scholtes" and opts.cstar > 0:
        import capillary
        try:
            capillary.check_tables()                    # never a silently dry run
        except (OSError, ValueError) as err:
            raise ValueError(f"--law scholtes: {err}") from None
    if out:
        check_out(opts.out)
        if opts.vtk is not None:
            check_out(opts.vtk, "--vtk")


def _default(name):
    """The default of option `name` (OPTIONS)."""
    return next(default for n, _, default, _ in OPTIONS if n == name)


def check_no_ignored(opts):
    """ValueError (one line) for an option that would change nothing in this run: two cases must not
    look different and be identical. Given at its default, an option is never refused."""
    cal = params.CALIBRATION
    if opts.walls == "wet" and params.gamma_eff(opts.cstar, calibration(opts)) == 0:
        why = "c* = 0" if opts.cstar == 0 else "--force-factor 0"
        raise ValueError(f"--walls wet: no bridge force at {why} (gamma_eff = 0), so wet walls change nothing; "
                         "give --walls dry")
    if opts.cstar == 0:
        for name, key in (("force_factor", "bridge_force_factor"), ("vb", "Vb_m3")):
            value = getattr(opts, name)
            if value is not None and value != cal[key]:
                raise ValueError(f"--{name.replace('_', '-')} {value:g}: no liquid bridge at c* = 0, so it changes "
                                 f"nothing; leave it out (or give c* > 0)")
    if opts.vib_gamma == 0 and opts.vib_freq != _default("vib_freq"):
        raise ValueError(f"--vib-freq {opts.vib_freq:g}: no vibration without --vib-gamma > 0, so it changes nothing")
    if opts.vtk is None and opts.vtk_every != _default("vtk_every"):
        raise ValueError(f"--vtk-every {opts.vtk_every:g}: no VTK output without --vtk DIR, so it changes nothing")


def options_in_effect(opts):
    """{option: value} of the run as it took effect (law resolved from c*), for meta.json: every option
    of OPTIONS except where saved fills are kept."""
    return {name: getattr(opts, name) for name, *_ in OPTIONS if name != "fill_cache"}


def calibration(opts):
    """params.CALIBRATION with the (test-only) command-line overrides applied."""
    return params.calibration_with(bridge_force_factor=opts.force_factor, Vb_m3=opts.vb)


def run_inputs(opts):
    """Every input that decides the run (physics from params.py + the run's options)."""
    out = params.inputs(opts.cstar, law=opts.law, calibration=calibration(opts))
    out.update({
        "n_particles": opts.particles, "seed": opts.seed, "dt_s": opts.dt, "hopper": opts.hopper,
        "t_max_s": opts.t_max,
        "geometry": {"outlet_w_m": opts.scale * opts.outlet, "section_w_m": opts.scale * params.SECTION_W,
                     "h_hopper_m": opts.scale * params.H_HOPPER, "h_vertical_m": opts.scale * params.H_VERTICAL,
                     "h_total_m": opts.scale * params.H_TOTAL, "wall_bin_dz_m": params.WALL_BIN_DZ},
        "fill": {"method": ("jittered lattice above the hopper, settled at fill_mu (wall contacts too: the "
                            "smaller angle), saved once per fill key; then mu_st and phi_w restored on "
                            "every contact, re-settled"),
                 "newton_damping": params.FILL_NEWTON_DAMPING, "v_settled_m_s": params.FILL_V_SETTLED,
                 "fill_mu": params.FILL_MU},
        "record": {"record_dt_s": params.RECORD_DT, "delete_below_m": params.DELETE_BELOW,
                   "surface_grid": params.SURFACE_GRID, "surface_gap_m": params.SURFACE_GAP,
                   "surface": "median over columns of the top of the contiguous stack on the column floor",
                   "stall_t_s": opts.stall_t, "v_dead_m_s": params.V_DEAD, "arch_min_core": params.ARCH_MIN_CORE,
                   "wall_stress_window_s": list(params.WALL_STRESS_WINDOW)},
    })
    if opts.scale != 1.0:                 # absent: S = 1 (records made before --scale stay valid)
        out["geometry"]["scale"] = opts.scale
    if opts.cstar > 0:
        out["fill"]["bridges"] = (params.FILL_BRIDGES if opts.law in ("hertz-adhesion", "scholtes", "viscel-cap")
                                  else "on during fill")
    if opts.walls == "wet":             # absent when dry: the records made before --walls stay valid
        cal = calibration(opts)
        out["wall_bridges"] = None if params.gamma_eff(opts.cstar, cal) == 0 else {
            "model": ("sphere-plane constant-volume bridge, Rabinovich 2005 eq. 19-20, rupture Willett 2000 eq. 15 "
                      "with R_eff = 2R (yade_scripts/wall_bridges.py); switched on after the fill"),
            "gamma_eff_N_m": params.gamma_eff(opts.cstar, cal), "Vb_m3": cal["Vb_m3"],
            "theta_deg": cal["theta_deg"]}
    if opts.vib_gamma > 0:
        out["vibration"] = {"model": "vertical vibration as modulated gravity g (1 + Gamma sin(2 pi f t)), "
                                     "t from the opening", "Gamma": opts.vib_gamma, "freq_Hz": opts.vib_freq,
                            "amplitude_m": opts.vib_gamma * params.GRAVITY / (2 * math.pi * opts.vib_freq) ** 2}
    overrides = {"mu": ("friction", "mu_st"), "phi_w": ("friction", "phi_w_deg")}
    for name, (group, key) in overrides.items():       # absent unless given: older records stay valid
        if getattr(opts, name) is not None:
            out[group][key] = getattr(opts, name)
            out.setdefault("overrides", []).append(key)
    if opts.betan is not None:
        out["contact_params"].update(betan=opts.betan, betas=opts.betan, Hc=opts.betan)
        out.setdefault("overrides", []).append("betan")
    return out


# ----------------------------------------------------------------------------- geometry
def half_widths(z, hopper, outlet, scale=1.0):
    """(wx, wy): half widths (m) of the silo cross-section at height z above the outlet
    (outlet: the unscaled width; every Fig. 1 length times scale)."""
    s = min(max(z / (scale * params.H_HOPPER), 0.0), 1.0)
    w_in = 0.5 * scale * (outlet + (params.SECTION_W - outlet) * s)
    w_sec = 0.5 * scale * params.SECTION_W
    return (w_in, w_in) if hopper == "pyramid" else (w_in, w_sec)


def wall_levels(scale=1.0):
    """z of the facet strip edges: WALL_BIN_DZ strips up to H_TOTAL, one strip above (heights
    times scale, strips still WALL_BIN_DZ)."""
    n = int(round(scale * params.H_TOTAL / params.WALL_BIN_DZ))
    z = [i * params.WALL_BIN_DZ for i in range(n)] + [scale * params.H_TOTAL, scale * params.H_FILL_TOP]
    return sorted(set(round(v, 9) for v in z + [scale * params.H_HOPPER]))


def build_walls(hopper, outlet, wall_mat, scale=1.0):
    """Facets of the four walls (strips), and the lock, of the silo scaled by `scale`;
    returns (wall_info, lock_ids).

    wall_info: list of (facet id, z_bottom, z_top, inward unit normal, area).
    """
    from yade import O, utils
    levels = wall_levels(scale)
    info = []
    for z0, z1 in zip(levels[:-1], levels[1:]):
        (ax0, ay0), (ax1, ay1) = half_widths(z0, hopper, outlet, scale), half_widths(z1, hopper, outlet, scale)
        for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if sx:
                quad = [(sx * ax0, -ay0, z0), (sx * ax0, ay0, z0), (sx * ax1, ay1, z1), (sx * ax1, -ay1, z1)]
            else:
                quad = [(-ax0, sy * ay0, z0), (ax0, sy * ay0, z0), (ax1, sy * ay1, z1), (-ax1, sy * ay1, z1)]
            for tri in ((quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])):
                v = np.array(tri)
                n = np.cross(v[1] - v[0], v[2] - v[0])
                area = 0.5 * np.linalg.norm(n)
                n /= 2 * area
                centre = v.mean(axis=0)
                if np.dot(n, [-centre[0], -centre[1], 0.0]) < 0:   # point the normal into the silo
                    n = -n
                fid = O.bodies.append(utils.facet(tri, fixed=True, material=wall_mat, wire=True))
                info.append((fid, z0, z1, n, area))
    wx, wy = half_widths(0.0, hopper, outlet, scale)
    lock = [(-wx, -wy, 0), (wx, -wy, 0), (wx, wy, 0), (-wx, wy, 0)]
    lock_ids = [O.bodies.append(utils.facet(t, fixed=True, material=wall_mat))
                for t in ((lock[0], lock[1], lock[2]), (lock[0], lock[2], lock[3]))]
    return info, lock_ids


def lattice_positions(radii, seed, scale=1.0):
    """Non-overlapping jittered lattice of sphere centres above the hopper (the fill cloud)."""
    r_max = float(np.max(radii))
    a, w, z0 = lattice_geometry(r_max, scale)
    xs = np.arange(-w, w + 1e-12, a)
    xs += 0.5 * (-w + w - (xs[0] + xs[-1]))                  # centre the row
    per_layer = len(xs) ** 2
    n_layers = int(math.ceil(len(radii) / per_layer))
    if z0 + (n_layers - 1) * a + r_max > scale * params.H_FILL_TOP:
        raise ValueError(f"--particles {len(radii)} do not fit the fill cloud below {scale * params.H_FILL_TOP} m")
    grid = np.array([(x, y, z0 + k * a) for k in range(n_layers) for x in xs for y in xs])[:len(radii)]
    rng = np.random.default_rng(seed + 7919)
    slack = 0.5 * (a - 2 * radii)[:, None]
    return grid + rng.uniform(-1, 1, size=grid.shape) * slack * np.array([1, 1, 0.5])


FILL_FORMAT = 1          # bump when what a saved fill holds changes (part of the fill key)


def fill_family(law):
    """The interaction-physics class a fill must be made under for `law` (DESIGN pitfalls: a
    saved scene carries its IPhys class). hertz and hertz-adhesion share the dry MindlinPhys
    fill (adhesion is switched on after it); viscel is c*-dependent (bridges during the fill)."""
    return {"hertz": "MindlinPhys", "hertz-adhesion": "MindlinPhys",
            "scholtes": "MindlinCapillaryPhys", "viscel-cap": "ViscElCapPhys-dry"}.get(law, law)


def fill_inputs(opts):
    """Everything that decides the settled bed before the lock opens (the fill key's content).

    c* enters only through the physics family (and for viscel, whose bridges act during
    the fill). The scene-physics version (case_io.PHYSICS_VERSION) is part of it, so a change of the
    physics makes a new fill: a stale fill cannot be picked up (stale detection by key)."""
    import yade.config
    family = fill_family(opts.law)
    out = {"format": FILL_FORMAT, "family": family, "n_particles": opts.particles, "seed": opts.seed,
           "dt_s": opts.dt, "hopper": opts.hopper, "outlet_w_m": opts.outlet,
           "psd": [params.D63_M, params.RR_N, list(params.PSD_QUANTILES)],
           "material": [params.RHO_P, params.E_P, params.NU_P, params.E_WALL, params.NU_WALL, params.HC],
           "fill": [params.FILL_MU, params.FILL_NEWTON_DAMPING, params.FILL_V_SETTLED, params.FILL_T_MAX],
           "yade_version": yade.config.revision, "physics_version": case_io.PHYSICS_VERSION}
    if opts.scale != 1.0:                 # absent: S = 1 (the fill keys made before --scale)
        out["scale"] = opts.scale
    if family == "viscel":
        out["cstar"], out["calibration"] = opts.cstar, calibration(opts)
    return out


def fill_path(opts):
    """(path of the saved fill, its inputs): FILL_CACHE/<16-hex key>.bin.gz + .json beside it."""
    import hashlib
    inputs = fill_inputs(opts)
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]
    return os.path.join(opts.fill_cache, f"fill-{key}.bin.gz"), inputs


FILL_BYTES_PER_SPHERE = 2000    # gzip-compressed saved fill, bytes per sphere (1,400 measured at 200 spheres)


class CorruptFill(Exception):
    """A saved fill whose bytes do not match the checksum of its index (.json), or that cannot be read."""


def load_fill(path, inputs):
    """O.stringToScene of the saved fill `path` after checking it against the sha256 in its index
    (.json beside it); returns the index. CorruptFill when unreadable, truncated or altered."""
    from yade import O
    try:
        with open(path[:-len(".bin.gz")] + ".json") as f:
            saved = json.load(f)
        with open(path, "rb") as f:
            data = f.read()
    except (OSError, ValueError) as err:
        raise CorruptFill(f"index or fill unreadable: {err}") from None
    if not isinstance(saved, dict) or "sha256" not in saved:
        raise CorruptFill("its index has no checksum")
    if hashlib.sha256(data).hexdigest() != saved["sha256"]:
        raise CorruptFill(f"sha256 of its {len(data)} bytes differs from the index's")
    if saved.get("inputs") != json.loads(json.dumps(inputs)):
        raise CorruptFill("its inputs differ from this case's")
    try:
        scene = gzip.decompress(data)
    except (OSError, EOFError, ValueError) as err:
        raise CorruptFill(f"gzip: {err}") from None
    O.stringToScene(scene)
    return saved


def move_aside(path):
    """Rename a corrupt fill (and its index) to *.corrupt-<unix time>.*; returns the new fill name."""
    stem, stamp = path[:-len(".bin.gz")], int(time.time())
    aside = f"{stem}.corrupt-{stamp}.bin.gz"
    for src, dest in ((path, aside), (stem + ".json", f"{stem}.corrupt-{stamp}.json")):
        try:
            os.replace(src, dest)
        except FileNotFoundError:
            pass
        except OSError as err:
            raise os_problem(err, src, "--fill-cache") from None
    return aside


def build(opts, cal):
    """The fill scene: walls, lock, the sphere cloud and the engines of the fill family.
    Returns the Python-side description a saved fill carries in its .json."""
    from yade import O, utils
    from yade.wrapper import ForceResetter, NewtonIntegrator
    O.reset()
    mat_p, mat_w = params.materials(opts.cstar, opts.law, friction=params.FILL_MU, calibration=cal)
    O.materials.append(mat_p)
    O.materials.append(mat_w)
    walls, lock_ids = build_walls(opts.hopper, opts.outlet, mat_w, opts.scale)
    radii = params.sample_radii(opts.particles, opts.seed)
    pos = lattice_positions(radii, opts.seed, opts.scale)
    sphere_ids = [O.bodies.append(utils.sphere(tuple(p), float(r), material=mat_p)) for p, r in zip(pos, radii)]
    collider, contacts = params.contact_engines(opts.cstar, opts.law, calibration=cal, fill=True)
    newton = NewtonIntegrator(gravity=(0, 0, -params.GRAVITY), damping=params.FILL_NEWTON_DAMPING, label="newton")
    O.engines = [ForceResetter(), collider, contacts, newton]
    O.dt = opts.dt
    return {"walls": [[fid, z0, z1, list(map(float, n)), area] for fid, z0, z1, n, area in walls],
            "lock_ids": lock_ids, "sphere_ids": sphere_ids}


class Scene:
    """The scene from its saved fill, with ids and handles the later phases need (no global
    state). The fill (first settling at FILL_MU) is made once per fill key and saved with
    YADE's own O.save; every case, including the one that made it, starts from O.load of it."""

    def __init__(self, opts):
        from yade import O
        self.opts = opts
        self.cal = calibration(opts)
        self.steps = 0
        self.run_wall = 0.0      # wall time spent inside O.run (C++ engines), s
        path, inputs = fill_path(opts)
        self.fill_file, self.fill_made = path, False
        if not os.path.exists(path):
            self.make_fill(path, inputs)
            self.fill_made = True
        try:
            saved = load_fill(path, inputs)
        except CorruptFill as why:
            if self.fill_made:
                raise EnvironmentProblem(f"--fill-cache {path}: the fill just saved reads back corrupt ({why}): "
                                         "check the disk or give another --fill-cache") from None
            aside = move_aside(path)
            print(f"[silo] saved fill {path} is corrupt ({why}): moved aside to {aside}; making it again",
                  flush=True)
            self.make_fill(path, inputs)
            self.fill_made = True
            try:
                saved = load_fill(path, inputs)
            except CorruptFill as why2:
                raise EnvironmentProblem(f"--fill-cache {path}: corrupt again after a rebuild ({why2}): "
                                         "check the disk or give another --fill-cache") from None
        self.fill_sim_s, self.fill_wall_s = saved["fill_sim_s"], saved["fill_wall_s"]
        self.fill_cpu_s = saved.get("fill_cpu_s")
        self.walls = [(fid, z0, z1, np.array(n), area) for fid, z0, z1, n, area in saved["walls"]]
        self.lock_ids, self.sphere_ids = saved["lock_ids"], saved["sphere_ids"]
        self.mass_total = sum(O.bodies[i].state.mass for i in self.sphere_ids)
        self.mat_p = next(m for m in O.materials if m.label == "pea")
        self.mat_w = next(m for m in O.materials if m.label == "wall")
        self.engine = {e.label: e for e in O.engines if e.label}
        self.newton = self.engine["newton"]
        self.ip2 = self.engine["contacts"].physDispatcher.functors[0]     # the loop's only Ip2 functor
        self.law2 = self.engine["contacts"].lawDispatcher.functors[0]
        for e in O.engines:
            e.ompThreads = opts.threads

    def make_fill(self, path, inputs):
        """Build the cloud, let it fall and settle on the lock at FILL_MU, save it atomically."""
        from yade import O
        wall0, cpu0 = time.time(), time.process_time()
        folder = os.path.dirname(path)
        try:                                       # a cache that cannot take the fill: before the work
            os.makedirs(folder, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".silo-probe-", dir=folder)
            os.close(fd)
            os.remove(probe)
        except OSError as err:
            raise os_problem(err, folder, "--fill-cache") from None
        check_space(folder, FILL_BYTES_PER_SPHERE * self.opts.particles, "--fill-cache")
        info = build(self.opts, self.cal)
        self.sphere_ids = info["sphere_ids"]
        t_fill = settle(self, params.FILL_V_SETTLED, params.FILL_T_MIN, params.FILL_T_MAX, label="fill")
        # YADE's O.save loops for ever on a full disk (ENOSPC): the scene is serialised in memory
        # (the same boost archive O.save writes, gzip-compressed) and written from Python
        data = gzip.compress(O.sceneToString(), mtime=0)
        info.update(inputs=inputs, fill_sim_s=round(t_fill, 4), fill_wall_s=round(time.time() - wall0, 2),
                    fill_cpu_s=round(time.process_time() - cpu0, 2), sha256=hashlib.sha256(data).hexdigest())
        index = json.dumps(info) + "\n"
        check_space(folder, len(data) + len(index), "--fill-cache")
        tmp = f"{path[:-len('.bin.gz')]}.{os.getpid()}.tmp.bin.gz"
        write_bytes_atomic(tmp, data, "--fill-cache", publish=False)
        try:
            write_atomic(path[:-len(".bin.gz")] + ".json", index, "--fill-cache")
            os.replace(tmp, path)                  # the .bin.gz last: it is what "exists" tests
        except OSError as err:
            raise os_problem(err, path, "--fill-cache") from None
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        print(f"[silo] fill saved: {path} ({t_fill:.2f} s simulated, {time.time() - wall0:.0f} s wall)", flush=True)

    def run(self, t):
        """Advance by simulated time t (s), counting particle-steps and engine wall time."""
        from yade import O
        n = max(1, int(round(t / O.dt)))
        w0 = time.time()
        O.run(n, True)
        self.run_wall += time.time() - w0
        self.steps += n * len(self.sphere_ids)


# ----------------------------------------------------------------------------- measures
def spheres_state(ids):
    """Arrays (pos (n,3), radius, mass, vel (n,3)) of the existing spheres in ids."""
    from yade import O
    bodies = [O.bodies[i] for i in ids]
    bodies = [b for b in bodies if b is not None]
    if not bodies:
        z3 = np.zeros((0, 3))
        return z3, np.zeros(0), np.zeros(0), z3, []
    pos = np.array([tuple(b.state.pos) for b in bodies])
    vel = np.array([tuple(b.state.vel) for b in bodies])
    rad = np.array([b.shape.radius for b in bodies])
    mass = np.array([b.state.mass for b in bodies])
    return pos, rad, mass, vel, [b.id for b in bodies]


def column_floor(x, y, hopper, outlet=params.OUTLET_W, scale=1.0):
    """Height (m) of the hopper wall under the point (x, y): the floor of a surface column."""
    half_in, half_sec = 0.5 * scale * outlet, 0.5 * scale * params.SECTION_W
    off = np.maximum(np.abs(x), np.abs(y)) if hopper == "pyramid" else np.abs(x)
    return np.clip((off - half_in) / (half_sec - half_in), 0.0, 1.0) * (scale * params.H_HOPPER)


def free_surface_height(pos, rad, grid=params.SURFACE_GRID, width=params.SECTION_W,
                        hopper=params.HOPPER_DEFAULT, outlet=params.OUTLET_W, scale=1.0):
    """Height h (m) of the bed's free surface above the outlet plane.

    THE estimator of the project: the section is cut into grid x grid vertical columns.
    In each column the spheres in the silo (z > 0) are taken bottom-up from the column's
    floor (the hopper wall under the column's centre, or the outlet plane); the local
    surface is the top of the CONTIGUOUS stack: the walk stops at the first vertical gap
    wider than SURFACE_GAP (a sphere diameter), so spheres stuck to the walls above a
    drained bed, or one in flight, are not the surface. A column whose lowest sphere is
    more than SURFACE_GAP above its floor holds no bed. h is the MEDIAN over the columns
    that hold bed: robust to a bouncing sphere, and for a funnel-flow crater the typical
    surface between rim and crater, not the rim (a naive max) or a value dragged down by
    empty wall columns (a mean). 0 when no column holds bed.
    """
    inside = pos[:, 2] > 0.0
    if not np.any(inside):
        return 0.0
    width = scale * width                                  # the scaled silo (scale: --scale)
    p, r = pos[inside], rad[inside]
    cell = np.clip(((p[:, :2] + 0.5 * width) / width * grid).astype(int), 0, grid - 1)
    centres = (np.arange(grid) + 0.5) / grid * width - 0.5 * width
    gap = params.SURFACE_GAP
    tops = []
    for cx in range(grid):
        for cy in range(grid):
            sel = (cell[:, 0] == cx) & (cell[:, 1] == cy)
            if not np.any(sel):
                continue
            order = np.argsort(p[sel, 2] - r[sel])
            bottom, top = (p[sel, 2] - r[sel])[order], (p[sel, 2] + r[sel])[order]
            reach = float(column_floor(centres[cx], centres[cy], hopper, outlet, scale))
            surface = None
            for b, t in zip(bottom, top):
                if b > reach + gap:
                    break                                  # a gap: the stack ends below it
                reach = max(reach, t)
                surface = t if surface is None else max(surface, t)
            if surface is not None:                        # None: nothing rests on the floor
                tops.append(surface)
    return float(np.median(tops)) if tops else 0.0


def arched(pos, rad, outlet=params.OUTLET_W, scale=1.0):
    """True when spheres stand over the outlet away from the walls: at least ARCH_MIN_CORE
    centres inside the core |x|, |y| < outlet/2 - d_max (a sphere touching a hopper wall
    never has its centre there), i.e. a bed or an arch spans the outlet, not a wall residue."""
    inside = pos[:, 2] > 0.0
    core = 0.5 * scale * outlet - params.d_range()[1]
    in_core = inside & (np.abs(pos[:, 0]) < core) & (np.abs(pos[:, 1]) < core)
    return int(np.sum(in_core)) >= params.ARCH_MIN_CORE


def rms_speed(vel):
    return float(np.sqrt(np.mean(np.sum(vel ** 2, axis=1)))) if len(vel) else 0.0


# ----------------------------------------------------------------------------- phases
PROGRESS_WALL_S = 5.0        # a progress line at most every this many wall seconds


def settle(scene, v_settled, t_min, t_cap, chunk=0.02, label="fill"):
    """Run until the rms speed of the spheres is below v_settled (after t_min); returns time."""
    t, wall0, shown = 0.0, time.time(), time.time()
    while True:
        scene.run(chunk)
        t += chunk
        pos, rad, mass, vel, _ = spheres_state(scene.sphere_ids)
        v = rms_speed(vel)
        if t >= t_min and v < v_settled:
            return t
        if t >= t_cap:
            raise RuntimeError(f"{label}: bed not settled after {t_cap} s (rms speed {v:.3g} m/s)")
        if time.time() - shown >= PROGRESS_WALL_S:
            shown = time.time()
            print(f"[silo] {label}: t {t:.2f} s simulated (cap {t_cap:g} s), rms speed {v:.3g} m/s "
                  f"(settled below {v_settled:g}), {shown - wall0:.0f} s wall", flush=True)


def wet_contacts(ip2, law2, gamma):
    """Switch the hertz-adhesion bridges on: new contacts via the Ip2 functor, existing ones
    directly with the force YADE's Ip2 gives them, F = 4 pi r~ gamma, r~ = R1 R2 / (R1 + R2)
    (facets carry a huge reference radius, so r~ -> the sphere's radius)."""
    from yade import O
    ip2.gamma = gamma
    law2.includeAdhesion = True
    for i in O.interactions:
        if i.isReal:
            r1, r2 = i.geom.refR1, i.geom.refR2
            i.phys.adhesionForce = 4.0 * math.pi * gamma * r1 * r2 / (r1 + r2)


def bridges_on(c_star, cal, threads=1, check=True):
    """Switch the Scholtes liquid bridges on in the current scene (after a dry fill made under
    MindlinCapillaryPhys): the capillary engine, built inside the tables folder so its tables
    are read, goes right after the engine labelled 'contacts', and Mindlin's neverErase is set
    (the capillary law then erases the pairs whose bridge broke). One step, then a check that
    menisci exist and carry force (never a silently dry run): every existing contact gets its
    meniscus at that step. check=False (called from inside a running loop, e.g. a PyRunner):
    no step and no check here; the caller runs capillary.check_menisci(law) after a step.
    Returns (law, counts of contacts / menisci, or None unchecked)."""
    import capillary
    from yade import O
    values = params.scholtes_parameters(c_star, cal)
    if values["surface_tension_N_m"] == 0.0:                 # force factor 0: no bridge at all
        print("[bridges] force factor 0: no capillary engine", flush=True)
        return None, {"contacts": None, "menisci": 0, "menisci_with_force": 0}
    law = capillary.capillary_law(values["surface_tension_N_m"], values["capillary_pressure_Pa"],
                                  label="capillary")
    engines = list(O.engines)
    contacts = next(e for e in engines if e.label == "contacts")
    at = engines.index(contacts) + 1
    O.engines = engines[:at] + [law] + engines[at:]
    law.ompThreads = threads
    contacts.lawDispatcher.functors[0].neverErase = True
    if not check:
        return law, None
    O.run(1, True)
    counts = capillary.check_menisci(law)
    print(f"[bridges] on: {counts['menisci_with_force']} menisci with force on {counts['contacts']} sphere "
          f"contacts (surfaceTension {values['surface_tension_N_m']:.4g} N/m, suction "
          f"{values['capillary_pressure_Pa']:.4g} Pa)", flush=True)
    return law, counts


def viscel_bridges_on(scene):
    """Wet the spheres of a viscel-cap scene after its dry fill: the particle material gets the
    constant-volume bridge (CapillarType, Vb, gamma = c* K gamma, theta) and every interaction is
    dropped, so the collider rebuilds them at the next step through the Ip2 functor (which never
    updates an existing contact) with bridges. The wall material stays dry (wall bridges: --walls)."""
    from yade import O
    cal, mat = scene.cal, scene.mat_p
    mat.Capillar, mat.CapillarType = True, params.CAPILLARY_TYPE_CV
    mat.Vb, mat.gamma, mat.theta, mat.dcap = (cal["Vb_m3"], params.gamma_eff(scene.opts.cstar, cal),
                                              cal["theta_deg"], cal["dcap"])
    O.interactions.clear()
    scene.run(O.dt)
    wet = sum(1 for i in O.interactions if i.isReal and getattr(i.phys, "Capillar", False))
    if wet == 0:
        raise RuntimeError("viscel-cap: no interaction carries a bridge after the switch-on")
    scene.menisci = {"contacts": sum(1 for i in O.interactions if i.isReal), "bridges": wet}
    print(f"[bridges] viscel-cap on: {wet} capillary interactions", flush=True)


WALL_BRIDGES = "_silo_wall_bridges"       # names in __main__ that the PyRunners call
VIBRATION = "_silo_vibration"


def _before_newton(runner):
    """Insert a PyRunner right before the NewtonIntegrator (forces added there act this step)."""
    from yade import O
    engines = list(O.engines)
    at = next(k for k, e in enumerate(engines) if e.label == "newton")
    O.engines = engines[:at] + [runner] + engines[at:]


def wall_bridges_on(scene):
    """Sphere-wall bridges (--walls wet): a wall_bridges.WallBridges called every step."""
    import wall_bridges
    from yade import O
    from yade.wrapper import PyRunner
    opts, cal = scene.opts, scene.cal
    lines = wall_bridges.wall_polylines(opts.hopper, opts.scale * opts.outlet, opts.scale * params.SECTION_W,
                                        opts.scale * params.H_HOPPER, opts.scale * params.H_FILL_TOP)
    engine = wall_bridges.WallBridges(scene.sphere_ids, lines, params.gamma_eff(opts.cstar, cal), cal["Vb_m3"],
                                      math.radians(cal["theta_deg"]))
    sys.modules["__main__"].__dict__[WALL_BRIDGES] = engine
    _before_newton(PyRunner(iterPeriod=1, command=f"{WALL_BRIDGES}()", label="wall_bridges"))
    scene.wall_bridges = engine
    scene.run(O.dt)
    print(f"[bridges] wall bridges on: {engine.count()} sphere-wall bridges", flush=True)


def vibration_on(scene):
    """--vib-gamma > 0: modulated gravity from now (the opening) on, every step."""
    import wall_bridges
    from yade import O
    from yade.wrapper import PyRunner
    vib = wall_bridges.GravityModulation(scene.newton, params.GRAVITY, scene.opts.vib_gamma, scene.opts.vib_freq,
                                         O.time)
    sys.modules["__main__"].__dict__[VIBRATION] = vib
    _before_newton(PyRunner(iterPeriod=1, command=f"{VIBRATION}()", label="vibration"))
    print(f"[silo] vibration on: Gamma {scene.opts.vib_gamma:g} at {scene.opts.vib_freq:g} Hz "
          f"(amplitude {1e3 * vib.amplitude_m():.3f} mm)", flush=True)


def add_bridges(scene):
    """bridges_on for the silo scene (its engine handles refreshed)."""
    from yade import O
    _, scene.menisci = bridges_on(scene.opts.cstar, scene.cal, scene.opts.threads)
    scene.engine = {e.label: e for e in O.engines if e.label}
    scene.steps += len(scene.sphere_ids)


def restore_friction(mat_particle, sphere_ids, c_star, mat_wall=None, mu=None, phi_w=None):
    """After the low-friction fill: mu_st(c*) (Sect. 4) on the particle material and on every
    existing sphere-sphere contact; phi_w(c*) (Table 1) on the wall material and, when mat_wall
    is given, on every existing sphere-wall contact (YADE's Ip2 gives a pair the smaller of
    the two friction angles, so a wall contact made during the fill carries FILL_MU until it
    is restored here). mu, phi_w (deg): overrides of mu_st(c*) and phi_w(c*). Returns mu_st."""
    from yade import O
    tan_mu = params.mu_st(c_star) if mu is None else mu
    mat_particle.frictionAngle = math.atan(tan_mu)
    spheres = set(sphere_ids)
    tan_w = None
    if mat_wall is not None:
        mat_wall.frictionAngle = math.radians(params.phi_w_deg(c_star) if phi_w is None else phi_w)
        tan_w = math.tan(min(mat_wall.frictionAngle, mat_particle.frictionAngle))
    for i in O.interactions:
        if not i.isReal:
            continue
        if i.id1 in spheres and i.id2 in spheres:
            i.phys.tangensOfFrictionAngle = tan_mu
        elif tan_w is not None:
            i.phys.tangensOfFrictionAngle = tan_w
    return tan_mu


def set_damping(ip2, betan):
    """Hertz-Mindlin damping ratio betan = betas (eq. 2's Hc) on the Ip2 functor (new contacts)
    and on every existing contact (YADE's Law2 reads it per contact)."""
    from yade import O
    ip2.betan = ip2.betas = betan
    for i in O.interactions:
        if i.isReal:
            i.phys.betan = i.phys.betas = betan


def fill(scene):
    """From the saved fill: bridges on (c* > 0), mu_st and phi_w restored on every contact,
    damping off, re-settle. Returns (h_bed, fill simulated time, re-settle simulated time)."""
    if scene.opts.law == "hertz-adhesion" and scene.opts.cstar > 0:
        wet_contacts(scene.ip2, scene.law2, params.gamma_eff(scene.opts.cstar, scene.cal))
    if scene.opts.law == "scholtes" and scene.opts.cstar > 0:
        add_bridges(scene)
    if scene.opts.law == "viscel-cap" and scene.opts.cstar > 0:
        viscel_bridges_on(scene)
    if scene.opts.walls == "wet" and params.gamma_eff(scene.opts.cstar, scene.cal) > 0:
        wall_bridges_on(scene)        # c* = 0 (or K = 0): no liquid, no wall bridge
    restore_friction(scene.mat_p, scene.sphere_ids, scene.opts.cstar, scene.mat_w, scene.opts.mu, scene.opts.phi_w)
    if scene.opts.betan is not None:
        set_damping(scene.ip2, scene.opts.betan)
    scene.newton.damping = 0.0            # no artificial damping from here on
    t_rest = settle(scene, params.FILL_V_SETTLED, params.RESETTLE_T_MIN, params.FILL_T_MAX, label="re-settle")
    pos, rad, _, _, _ = spheres_state(scene.sphere_ids)
    return (free_surface_height(pos, rad, hopper=scene.opts.hopper, outlet=scene.opts.outlet, scale=scene.opts.scale),
            scene.fill_sim_s, t_rest)


def wall_stress_sample(walls):
    """Per-facet inward normal stress (Pa) now: -(F . n_in) / area, F the force on the facet."""
    from yade import O
    return np.array([-np.dot(np.array(tuple(O.forces.f(fid))), n) / area for fid, _, _, n, area in walls])


class WallStressSampler:
    """Fig. 5 wall stress sampled inside the run loop: a labelled PyRunner every
    WALL_STRESS_EVERY steps calls this object while w0 <= t <= w1 (t from the opening at
    t_open), so the discharge needs no O.run restarts. The PyRunner's command names the
    object in __main__ (where YADE evaluates PyRunner commands)."""

    NAME = "_silo_wall_stress_sampler"

    def __init__(self, walls, t_open, w0, w1):
        from yade import O
        from yade.wrapper import PyRunner
        self.walls, self.t_open, self.w0, self.w1, self.samples = walls, t_open, w0, w1, []
        sys.modules["__main__"].__dict__[self.NAME] = self
        self.runner = PyRunner(iterPeriod=params.WALL_STRESS_EVERY, command=f"{self.NAME}()",
                               label="wall_stress")
        O.engines = O.engines + [self.runner]

    def __call__(self):
        from yade import O
        if self.w0 <= O.time - self.t_open <= self.w1 + 1e-12:
            self.samples.append(wall_stress_sample(self.walls))


def wall_stress_profile(walls, samples, scale=1.0):
    """Rows (z_m, sigma_n_Pa, area_m2): time-averaged stress, area-weighted per height bin."""
    mean = np.mean(samples, axis=0)
    bins = {}
    for (fid, z0, z1, n, area), s in zip(walls, mean):
        if z1 > scale * params.H_TOTAL + 1e-9:
            continue
        b = bins.setdefault(round(0.5 * (z0 + z1), 6), [0.0, 0.0])
        b[0] += s * area
        b[1] += area
    return [(z, f / a, a) for z, (f, a) in sorted(bins.items())]


class Snapshots:
    """What a reader needs to SEE a case (snapshots, velocity profile), collected from the discharge loop's own
    record frames (no extra steps): the spheres of the slice |y| < SNAPSHOT_SLICE (x, y, z,
    radius, speed, v_z) at the opening, at each SNAPSHOT_FRACTIONS of the mass discharged and
    at the end; and the profile of v_z across x at the PROFILE_Z heights, averaged over
    PROFILE_FRAMES record frames from the first fraction (mass flow: flat; funnel: peaked)."""

    def __init__(self, opts):
        self.opts, self.frames, self.todo = opts, [], list(params.SNAPSHOT_FRACTIONS)
        w = opts.scale * params.SECTION_W
        self.x_edges = np.linspace(-0.5 * w, 0.5 * w, params.PROFILE_BINS + 1)
        self.z = np.array(params.PROFILE_Z) * opts.scale
        self.vz_sum = np.zeros((len(self.z), params.PROFILE_BINS))
        self.count = np.zeros_like(self.vz_sum)
        self.profile_t, self.profile_left = [], 0

    def frame(self, name, t, fraction, pos, rad, vel):
        sel = (np.abs(pos[:, 1]) < params.SNAPSHOT_SLICE) & (pos[:, 2] > -params.DELETE_BELOW)
        cols = np.column_stack([pos[sel], rad[sel], np.linalg.norm(vel[sel], axis=1), vel[sel, 2]])
        self.frames.append((name, t, fraction, cols.astype(np.float32).reshape(-1, 6)))

    def __call__(self, t, fraction, pos, rad, vel):
        """One record frame (t from the opening, s; fraction of the mass discharged)."""
        if not self.frames:
            self.frame("opened", t, fraction, pos, rad, vel)
        while self.todo and fraction >= self.todo[0]:
            if self.todo[0] == params.SNAPSHOT_FRACTIONS[0]:
                self.profile_left = params.PROFILE_FRAMES
            self.frame(f"{100 * self.todo.pop(0):g} % discharged", t, fraction, pos, rad, vel)
        if self.profile_left > 0:
            self.profile_left -= 1
            self.profile_t.append(t)
            b = np.digitize(pos[:, 0], self.x_edges) - 1
            ok = (b >= 0) & (b < params.PROFILE_BINS)
            for k, z in enumerate(self.z):
                sel = ok & (np.abs(pos[:, 2] - z) < params.PROFILE_BAND)
                np.add.at(self.vz_sum[k], b[sel], vel[sel, 2])
                np.add.at(self.count[k], b[sel], 1)

    def arrays(self):
        """The contents of snapshots.npz (units: m, m/s, s)."""
        o = self.opts
        out = {"frame_names": np.array([f[0] for f in self.frames]),
               "frame_t_s": np.array([f[1] for f in self.frames]),
               "frame_fraction": np.array([f[2] for f in self.frames]),
               "columns": np.array(["x_m", "y_m", "z_m", "r_m", "speed_m_s", "vz_m_s"]),
               "slice_half_m": np.array(params.SNAPSHOT_SLICE),
               "hopper": np.array(o.hopper),
               "geometry_m": np.array([o.scale * o.outlet, o.scale * params.SECTION_W,
                                       o.scale * params.H_HOPPER, o.scale * params.H_TOTAL]),
               "profile_z_m": self.z, "profile_x_edges_m": self.x_edges,
               "profile_t_s": np.array(self.profile_t),
               "profile_vz_m_s": np.divide(self.vz_sum, self.count, out=np.full_like(self.vz_sum, np.nan),
                                           where=self.count > 0),
               "profile_count": self.count.astype(np.int32)}
        for k, f in enumerate(self.frames):
            out[f"frame{k}"] = f[3]
        return out


def write_npz(path, arrays):
    """np.load-able .npz written atomically with fixed zip dates, so that the same arrays give
    the same bytes (np.savez stamps the wall clock)."""
    write_bytes_atomic(path, npz_bytes(arrays))


def npz_bytes(arrays):
    """The bytes of write_npz's file (made in memory)."""
    import io
    import zipfile
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, buf.getvalue())
    return out.getvalue()


def add_vtk(opts):
    """YADE's VTKRecorder: spheres (radius, velocity, id) and the wall facets every
    opts.vtk_every simulated s into opts.vtk/silo-<iteration>.*.vtu (ParaView)."""
    from yade import O
    from yade.wrapper import VTKRecorder
    os.makedirs(opts.vtk, exist_ok=True)
    O.engines = O.engines + [VTKRecorder(fileName=os.path.join(opts.vtk, "silo-"), label="vtk",
                                         recorders=["spheres", "velocity", "id", "facets"],
                                         iterPeriod=max(1, int(round(opts.vtk_every / O.dt))), initRun=True)]


VTK_BYTES_PER_SPHERE = 400      # a spheres .vtu frame (radius, velocity, id; ASCII-free XML): an upper bound


def check_vtk_room(opts, n_spheres, dt_chunk):
    """EnvironmentProblem (one line) unless the --vtk disk has room for the frames of the next dt_chunk s:
    VTK's own writer, on a full disk, prints an error per failed write and goes on."""
    frames = math.ceil(dt_chunk / opts.vtk_every) + 1
    sizes = [e.stat().st_size for e in os.scandir(opts.vtk) if e.name.endswith(".vtu")]
    per_frame = 2 * max(sizes) if sizes else VTK_BYTES_PER_SPHERE * n_spheres
    check_space(opts.vtk, frames * per_frame, "--vtk")


def progress_line(t, t_max, rows, mass_total, wall):
    """One discharge progress line: simulated time against t_max, mass left, rate and ETA."""
    rate = t / wall if wall > 0 else float("nan")          # simulated s per wall s
    m_left = rows[-1][2] / mass_total if mass_total else 0.0
    eta_cap = (t_max - t) / rate if rate > 0 else float("inf")
    k = max(0, len(rows) - 11)                              # outflow over the last 0.1 s simulated
    dm = (rows[k][2] - rows[-1][2]) / max(rows[-1][0] - rows[k][0], 1e-9)
    if dm > 1e-9 and rate > 0:
        eta = f"ETA {min(rows[-1][2] / dm / rate, eta_cap):.0f} s wall (empty at this rate; t_max in {eta_cap:.0f} s)"
    else:
        eta = f"no outflow now; t_max in {eta_cap:.0f} s wall at most"
    return (f"[silo] discharge: t {t:.2f} / {t_max:g} s, mass left {100 * m_left:.1f} % ({rows[-1][3]} spheres), "
            f"h {rows[-1][1]:.4f} m, {rate:.3f} sim-s per wall-s, {eta}")


class LeavingClock:
    """When the last sphere left the silo (simulated s), for the stop rule and the T_d of a residue.

    A sphere has left when the count of sphere centres above the outlet plane falls to a new low: one that
    crosses z = 0 and hangs there on a bridge to the rim or to other spheres has left the silo, and one
    that flickers back and forth across z = 0 counts once. Its erasure DELETE_BELOW under the outlet
    (t_erased_s) comes later, or never for a sphere held under the outlet."""

    def __init__(self, n_in):
        self.n_low, self.t_crossed_s, self.t_erased_s = n_in, 0.0, 0.0

    def update(self, t, n_in, erased):
        """t: simulated time (s); n_in: sphere centres above z = 0; erased: spheres erased at this frame."""
        if n_in < self.n_low:
            self.n_low, self.t_crossed_s = n_in, t
        if erased:
            self.t_erased_s = t

    @property
    def t_last_s(self):
        return max(self.t_crossed_s, self.t_erased_s)


def discharge(scene, record=True, progress_every=PROGRESS_WALL_S, snapshots=None):
    """Open the lock at t = 0 and discharge. Returns (rows, outcome dict, wall-stress rows);
    snapshots (a Snapshots) is given every record frame and the last one.

    record=False (for the overhead benchmark) runs to t_max in one O.run call:
    no rows, no deletion, no stopping test, no wall stress.
    """
    from yade import O
    opts = scene.opts
    for fid in scene.lock_ids:
        O.bodies.erase(fid)
    if opts.vib_gamma > 0:
        vibration_on(scene)
    if not record:
        scene.run(opts.t_max)
        return [], {"T_d_s": None, "blocked": False, "outcome": "no-record", "sim_end_s": opts.t_max}, []
    rows = []
    t, left = 0.0, LeavingClock(len(scene.sphere_ids))
    dt_rec = params.RECORD_DT
    w0, w1 = params.WALL_STRESS_WINDOW
    sampler = WallStressSampler(scene.walls, O.time, w0, w1)
    stress = sampler.samples
    outcome = None
    wall_t0, run_wall0 = time.time(), scene.run_wall
    shown = wall_t0
    while True:
        pos, rad, mass, vel, ids = spheres_state(scene.sphere_ids)
        inside = pos[:, 2] > 0.0 if len(ids) else np.zeros(0, bool)
        n_in = int(np.sum(inside))
        rows.append((round(t, 6), free_surface_height(pos, rad, hopper=opts.hopper, outlet=opts.outlet,
                                                      scale=opts.scale),
                     float(np.sum(mass[inside])), n_in))
        if snapshots is not None:
            snapshots(t, 1.0 - rows[-1][2] / scene.mass_total, pos, rad, vel)
        gone = [i for i, p in zip(ids, pos) if p[2] < -params.DELETE_BELOW]
        for i in gone:
            O.bodies.erase(i)
        if gone:                              # fallen DELETE_BELOW under the outlet: erased
            scene.sphere_ids = [i for i in scene.sphere_ids if O.bodies[i] is not None]
        left.update(t, n_in, len(gone))
        if n_in == 0:
            outcome = {"T_d_s": round(t, 6), "blocked": False, "outcome": "empty", "n_left": 0}
            break
        if t - left.t_last_s >= opts.stall_t and rms_speed(vel[inside]) < params.V_DEAD:
            if arched(pos, rad, opts.outlet, opts.scale):
                outcome = {"T_d_s": None, "blocked": True, "outcome": "arched"}
            else:
                outcome = {"T_d_s": round(left.t_last_s, 6), "blocked": False, "outcome": "empty-with-residue"}
            outcome["n_left"] = n_in
            break
        if t >= opts.t_max - 1e-9:
            outcome = {"T_d_s": None, "blocked": False, "outcome": "t_max reached while flowing", "n_left": n_in}
            break
        if opts.vtk is not None:
            check_vtk_room(opts, len(scene.sphere_ids), dt_rec)
        scene.run(dt_rec)
        t = round(t + dt_rec, 9)
        if t > w1 and not sampler.runner.dead:
            sampler.runner.dead = True        # window over: the PyRunner costs nothing from here
        if time.time() - shown >= progress_every:
            shown = time.time()
            print(progress_line(t, opts.t_max, rows, scene.mass_total, shown - wall_t0), flush=True)
    outcome["sim_end_s"] = round(t, 6)
    outcome["t_last_crossed_s"], outcome["t_last_erased_s"] = round(left.t_crossed_s, 6), round(left.t_erased_s, 6)
    if snapshots is not None:
        snapshots.frame("end", t, 1.0 - rows[-1][2] / scene.mass_total, pos, rad, vel)
    wall = time.time() - wall_t0
    outcome["discharge_python_fraction"] = round(1.0 - (scene.run_wall - run_wall0) / wall, 4) if wall > 0 else None
    return rows, outcome, (wall_stress_profile(scene.walls, stress, opts.scale) if stress else [])


# ----------------------------------------------------------------------------- output
def git_commit():
    """HEAD commit of the repository (case_io.git_commit); None if unknown."""
    return case_io.git_commit(REPO)


def scripts_sha256():
    """sha256 of silo.py and params.py as run (provenance beside the git commit)."""
    return case_io.scripts_sha256(case_io.SCENE_SCRIPTS, HERE)


def write_bytes_atomic(path, data, option="--out", publish=True):
    """Write `data` (bytes) to path + ".tmp" and rename it to path (publish=False: write `path`
    itself, a temporary name). The free space is checked first; an OSError (full disk,
    read-only) removes what was written and becomes an EnvironmentProblem naming `option`."""
    check_space(path, len(data), option)
    try:
        case_io.write_atomic(path, data, publish)
    except OSError as err:
        raise os_problem(err, path, option) from None


def write_atomic(path, text, option="--out"):
    """Text file written atomically (write_bytes_atomic)."""
    write_bytes_atomic(path, text.encode(), option)


def csv_text(header, rows, fmt):
    return ",".join(header) + "\n" + "".join(",".join(f % v for f, v in zip(fmt, r)) + "\n" for r in rows)


def input_differences(old, new, prefix=""):
    """'key: old -> new' for every leaf where two inputs dicts differ (JSON-normalised)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            out += input_differences(old.get(key, "<absent>"), new.get(key, "<absent>"), f"{prefix}{key}.")
        return out
    return [] if old == new else [f"{prefix[:-1]}: {old!r} (record) -> {new!r} (this run)"]


def existing_case(out):
    """(meta, complete) of the case folder `out`: meta None when there is no readable meta.json."""
    try:
        with open(os.path.join(out, "meta.json")) as f:
            meta = json.load(f)
    except (OSError, ValueError):
        return None, False
    return meta, meta.get("status") == "complete"


LOCK_NAME = ".silo.lock"


def take_lock(out):
    """One writer per case folder: an flock on out/.silo.lock holding "pid host" of this run,
    taken before any work. ValueError naming the holder when another live run holds it; the
    lock file of a run that died (no flock on it) is taken over with a message. Returns the
    handle release_lock takes."""
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as err:
        raise os_problem(err, out, "--out") from None
    path = os.path.join(out, LOCK_NAME)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise os_problem(err, path, "--out") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 200).decode(errors="replace").split()
            os.close(fd)
            raise ValueError(f"--out {out} is being written by another run (pid {' on '.join(holder) or '?'}, "
                             f"lock {path}): wait for it to end, or give another --out") from None
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:                                # else the holder removed it meanwhile: lock the new one
            break
        os.close(fd)
    old = os.read(fd, 200).decode(errors="replace").split()
    if old:
        print(f"[silo] {path}: stale lock of pid {' on '.join(old)} (that run is no longer running) "
              "taken over", flush=True)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()} {socket.gethostname()}\n".encode(), 0)
    return fd, path


def release_lock(lock):
    """Remove the lock file taken by take_lock and release it."""
    fd, path = lock
    with contextlib.suppress(OSError):
        os.remove(path)
    os.close(fd)


def prepare_out(opts, inputs):
    """Decide what to do with the case folder before any work (no file touched on refusal).

    Returns the meta of a complete record made by the same inputs (skip), else None after
    removing every file of an earlier run. A complete record made by other inputs is
    replaced only with --force; without it: ValueError naming the differing inputs.
    """
    meta, complete = existing_case(opts.out)
    new = json.loads(json.dumps(inputs))
    if complete and case_io.same_inputs(meta.get("inputs"), new) and not opts.force:
        return meta                                     # (a reworded provenance sentence is not an input)
    if complete and not opts.force:
        diff = input_differences(case_io.without_prose(meta.get("inputs", {})), case_io.without_prose(new))
        raise ValueError(f"--out {opts.out} holds a complete record made with other inputs ("
                         + "; ".join(diff[:6]) + (f"; and {len(diff) - 6} more" if len(diff) > 6 else "")
                         + "): nothing was touched; give --force to replace it, or another --out")
    try:
        os.makedirs(opts.out, exist_ok=True)
        for name in os.listdir(opts.out):               # meta.json first: from here on not complete
            if name in OUTPUT_FILES or name.endswith(".tmp"):
                os.remove(os.path.join(opts.out, name))
    except OSError as err:
        raise os_problem(err, opts.out, "--out") from None
    return None


def run_case(opts):
    """Build, fill, discharge and write one case (holding the folder's lock); returns the meta dict."""
    inputs = run_inputs(opts)
    made = not os.path.exists(opts.out)
    lock = take_lock(opts.out)
    try:
        return _run_locked(opts, inputs)
    finally:
        release_lock(lock)
        if made:                                        # a failed run leaves no empty folder behind
            with contextlib.suppress(OSError):
                os.rmdir(opts.out)


def _run_locked(opts, inputs):
    """run_case once the case folder's lock is held."""
    import yade.config
    from yade import O
    done = prepare_out(opts, inputs)
    if done is not None:
        print(f"[silo] {opts.out}: complete with the same inputs, skipped", flush=True)
        return done
    meta_path = os.path.join(opts.out, "meta.json")
    wall0, cpu0 = time.time(), time.process_time()
    scene = Scene(opts)
    h_bed, t_fill, t_rest = fill(scene)
    wall_fill, cpu_fill = time.time() - wall0, time.process_time() - cpu0
    steps_fill = scene.steps
    print(f"[silo] filled: h_bed={h_bed:.4f} m after {t_fill:.2f}+{t_rest:.2f} s simulated "
          f"({'fill made here' if scene.fill_made else 'saved fill loaded'}), {wall_fill:.0f} s wall", flush=True)
    if opts.vtk is not None:
        add_vtk(opts)
    snapshots = Snapshots(opts)
    rows, outcome, stress = discharge(scene, snapshots=snapshots)
    wall, cpu = time.time() - wall0, time.process_time() - cpu0
    files = {"record.csv": csv_text(("t_s", "h_m", "mass_in_silo_kg", "n_in_silo"), rows,
                                    ("%.4f", "%.6f", "%.6f", "%d")).encode(),
             "snapshots.npz": npz_bytes(snapshots.arrays())}
    if stress:
        files["wall_stress.csv"] = csv_text(("z_m", "sigma_n_Pa", "area_m2"), stress, ("%.4f", "%.3f", "%.6e")).encode()
    meta = {
        "case": os.path.basename(os.path.normpath(opts.out)),
        "inputs": inputs,
        # flat copies of the contract's keys (the same values as in inputs)
        "cstar": opts.cstar, "n_particles": opts.particles, "seed": opts.seed, "dt_s": opts.dt,
        "hopper": opts.hopper, "contact_law": opts.law, "calibration": inputs["capillary"] and
        inputs["capillary"]["calibration"]["name"],
        "h_bed_m": round(h_bed, 6), **outcome,
        "mass_total_kg": scene.mass_total,
        "fill_sim_s": round(t_fill + t_rest, 4),
        "fill_file": os.path.basename(scene.fill_file), "fill_made_here": scene.fill_made,
        "fill_saved_wall_s": scene.fill_wall_s, "fill_saved_cpu_s": scene.fill_cpu_s,
        "wall_s": round(wall, 2), "fill_wall_s": round(wall_fill, 2),
        # CPU time of this process (s): the cost measure that a loaded machine does not inflate
        "cpu_s": round(cpu, 2), "fill_cpu_s": round(cpu_fill, 2),
        "particle_steps_per_s": round(scene.steps / wall) if wall > 0 else None,
        "discharge_particle_steps_per_s": (round((scene.steps - steps_fill) / (wall - wall_fill))
                                           if wall > wall_fill else None),
        "engines": [type(e).__name__ for e in O.engines],
        "iphys": sorted({type(i.phys).__name__ for i in O.interactions if i.isReal}),
        "menisci": getattr(scene, "menisci", None),
        **({"wall_bridges_counts": {"formed": scene.wall_bridges.formed, "ruptured": scene.wall_bridges.ruptured,
                                    "standing_at_end": scene.wall_bridges.count()}}
           if getattr(scene, "wall_bridges", None) else {}),
        "snapshots": {"file": "snapshots.npz", "frames": [f[0] for f in snapshots.frames],
                      "slice_half_m": params.SNAPSHOT_SLICE, "profile_z_m": [float(z) for z in snapshots.z]},
        "threads": opts.threads, "yade_version": yade.config.revision,
        "git_commit": git_commit(), "scripts_sha256": scripts_sha256(),
        "physics_version": case_io.PHYSICS_VERSION,
        "options": options_in_effect(opts),
        "wall_stress_window_s": list(params.WALL_STRESS_WINDOW),
        "status": "complete",
    }
    if opts.vtk is not None:
        meta["vtk"] = {"folder": opts.vtk, "every_s": opts.vtk_every,
                       "files": len([f for f in os.listdir(opts.vtk) if f.endswith(".vtu")])}
    files["meta.json"] = (json.dumps(meta, indent=1, sort_keys=False) + "\n").encode()
    check_space(opts.out, sum(map(len, files.values())), "--out")    # every file, before the first
    written = []
    for name, data in files.items():                                 # meta.json last
        written.append(os.path.join(opts.out, name))
        write_bytes_atomic(written[-1], data)
    left = rows[-1][3] if rows else 0
    print(f"[silo] done {meta['case']}: h_bed {h_bed:.4f} m, {outcome['outcome']}, T_d "
          f"{'%.2f s' % outcome['T_d_s'] if outcome['T_d_s'] is not None else 'none'}, {left} spheres left, "
          f"simulated {outcome['sim_end_s']:.2f} s, wall {wall:.0f} s; wrote {', '.join(written)}", flush=True)
    O.reset()
    return meta


def interrupted_line(opts):
    """The one line of a Ctrl-C: what of the run was kept and what was removed."""
    if opts is None:
        return "silo.py: interrupted before the case started; nothing written"
    kept = ("the complete record there from an earlier run is untouched"
            if os.path.exists(os.path.join(opts.out, "meta.json")) else "no partial file is left")
    line = f"silo.py: interrupted: no record of this run written to {opts.out} ({kept})"
    if opts.vtk is not None and os.path.isdir(opts.vtk):
        frames = len([f for f in os.listdir(opts.vtk) if f.endswith(".vtu")])
        line += f"; the {frames} VTK files written so far are kept in {opts.vtk}"
    return line


def main(argv):
    opts = None
    try:
        opts = parse_options(argv)
        run_case(opts)
    except KeyboardInterrupt:           # Ctrl-C: one line, the shell's status for SIGINT
        print(interrupted_line(opts), file=sys.stderr, flush=True)
        sys.exit(130)
    except ValueError as err:       # every refusal comes before the scene is built
        print(f"silo.py: error: {err}", file=sys.stderr, flush=True)
        sys.exit(2)
    except EnvironmentProblem as err:   # disk full, not writable, corrupt saved fill
        print(f"silo.py: error: {err}", file=sys.stderr, flush=True)
        sys.exit(1)
    except OSError as err:              # any other file problem: one line, not a traceback
        print(f"silo.py: error: {err.filename or ''}: {err.strerror or err}", file=sys.stderr, flush=True)
        sys.exit(1)


if __name__ == "__main__":
    main(sys.argv[1:])
