"""The option set of a case, shared by the command line and by yade-batch / sweep tables, and its checks."""
import argparse
import os

import params
from scene import REPO
from scene.files import check_out
from scene.geometry import max_particles

USAGE = """The Fig. 1 silo in YADE: fill, open the lock at t = 0, discharge, record (paper Sect. 2, 4).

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
format are case_io.py's. The scene is the package yade_scripts/scene/ (options, geometry,
laws, fill, measures, record, run); silo.py is its entry point.
"""

# THE option set of a case, shared by the command line and by yade-batch / sweep tables
# (a table column is an option name, `t_max` for --t-max): one default for each, so the
# same case has the same inputs either way. (name, type, default, help); ranges in validate().
# THE option set of a case, shared by the command line and by yade-batch / sweep tables
# (a table column is an option name, `t_max` for --t-max): one default for each, so the
# same case has the same inputs either way. (name, type, default, help); ranges in validate().
SCALE_RANGE = (0.5, 4.0)     # --scale: allowed geometry scale factors S
WALL_BRIDGE_EVERY_RANGE = (1, 100)   # --wall-bridge-every: steps between wall-bridge calls
OPTIONS = (
    ("cstar", float, 0.0, "dimensionless capillary cohesion c* = c / c_max in [0, 1] (Sect. 4)"),
    ("particles", int, params.N_PARTICLES, "number of spheres"),
    ("seed", int, 1, "seed of the radii and of the fill lattice jitter (0 .. 2**32-1)"),
    ("dt", float, None, "time step, s; default %g s at --e-scale 1, otherwise scaled with the Hertz contact "
                        "time: %g e_scale^(-2/5) s" % (params.DT, params.DT)),
    ("e_scale", float, 1.0, "contact stiffness scale: Young's modulus of spheres and walls %g MPa x e_scale "
                            "(Hertz laws) or the Hertz contact time at that modulus (viscel laws), in [1/64, 1]; "
                            "softer contacts allow a longer --dt (the speed/accuracy trade of "
                            "bench/dem_stiffness.py)" % (params.E_P / 1e6)),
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
    ("wall_bridge_every", int, 1, "K: the sphere-wall bridge engine (--walls wet) runs every K steps and each "
                                  "bridge's force is held between its calls (a YADE permanent force); formation "
                                  "and rupture are seen up to K - 1 steps late. 1 = every step (the reference); "
                                  "in [%d, %d]" % WALL_BRIDGE_EVERY_RANGE),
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
    """Options from the command line or a yade-batch table (read_options), checked by validate."""
    opts = read_options(argv)
    validate(opts)
    return opts


def read_options(argv):
    """Options from the command line, or from a yade-batch table when one is active (not yet checked)."""
    if os.environ.get("YADE_BATCH"):                      # yade-batch sets YADE_BATCH=table:line
        opts = _table_options()
    else:
        p = argparse.ArgumentParser(prog="yade -n -x yade_scripts/silo.py",
                                    description=USAGE.replace("{DT}", "%g" % params.DT).replace(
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
    return opts


class _HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """--help keeps the module docstring's layout and shows every default (a None default is resolved
    from other options: its help says how)."""

    def _get_help_string(self, action):
        return action.help if action.default is None else super()._get_help_string(action)


def validate(opts, out=True):
    """Raise ValueError naming the option, its value and the allowed range. Plain Python (the
    sweep runner calls it with out=False before any case runs); under YADE it also checks
    --threads against yade -j."""
    for name, kind, _, _ in OPTIONS:
        setattr(opts, name, _convert(name, kind, getattr(opts, name)))
    params._check("--cstar", opts.cstar, 0.0, 1.0)
    if opts.hopper not in params.HOPPERS:
        raise ValueError(f"--hopper must be one of {params.HOPPERS}, got {opts.hopper!r}")
    opts.law = params.resolve_law(opts.cstar, opts.law)
    params._check("--scale", opts.scale, *SCALE_RANGE)
    params._check("--particles", opts.particles, 20, max_particles(opts.scale))
    params._check("--seed", opts.seed, 0, SEED_MAX)
    params._check("--e-scale", opts.e_scale, *params.E_SCALE_RANGE)
    if opts.dt is None:
        opts.dt = params.dt_for(opts.e_scale)
    params._check("--dt", opts.dt, 1e-8, params.dt_max(opts.law, opts.e_scale))
    if params.steps_per_record(opts.dt) is None:
        raise ValueError(f"--dt {opts.dt:g}: the record period {params.RECORD_DT:g} s must be a whole number of "
                         f"steps (e.g. {params.whole_steps(opts.dt):.6g} s)")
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
    params._check("--wall-bridge-every", opts.wall_bridge_every, *WALL_BRIDGE_EVERY_RANGE)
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
    if (opts.cstar > 0 and opts.vb is not None and opts.vb != cal["Vb_m3"] and opts.walls != "wet"
            and opts.law not in params.VISCEL_LAWS):
        raise ValueError(f"--vb {opts.vb:g}: law {opts.law} has no bridge volume (constant suction or adhesion), so "
                         "it changes nothing without --walls wet; leave it out")
    if opts.wall_bridge_every != _default("wall_bridge_every") and not (
            opts.walls == "wet" and params.gamma_eff(opts.cstar, calibration(opts)) > 0):
        raise ValueError(f"--wall-bridge-every {opts.wall_bridge_every}: no wall bridge without --walls wet, "
                         "so it changes nothing")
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
