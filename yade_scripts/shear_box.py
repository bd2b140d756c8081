"""Virtual direct shear test of the DEM pea material (paper Sect. 2, Fig. 2).

Run:  yade -n -x yade_scripts/shear_box.py --cstar C --load-kg 50 --out DIR
          [--box-mm 100] [--height-mm 44] [--travel-mm 12] [--v-mm-s 20]
          [--seed 1] [--dt 2e-5] [--preshear-kg P [--preshear-mm 8]]

The machine (27-T2160 direct/residual shear machine, Controls): a square split
box, box-mm x box-mm (default 100 x 100 mm, the machine's large box; 10 particle
diameters wide), filled with the silo's spheres and contact laws (both from
yade_scripts/params.py, the one parameter source), settled under gravity,
consolidated by a dead-load top plate of mass --load-kg (normal force
F_n = load_kg * g, Sect. 2: 25, 50, 75, 100 kg), then sheared by moving the
upper half-box (with the plate) along +x at --v-mm-s, quasi-static.
The fill follows the silo's (silo.py fill()): settled at params.FILL_MU with the
hertz-adhesion bridges off (params.FILL_BRIDGES), then bridges on and mu_st restored.
The split plane is put at half the consolidated height. Horizontal flanges at
the split plane close the gaps the displacement opens.

Yield-locus point (Jenike / ring shear procedure, ASTM D6128): with --preshear-kg P the sample
is consolidated and pre-sheared under the dead load P (> --load-kg) for --preshear-mm, to steady
flow; the shear stops, the normal load is lowered to --load-kg (an upward support force on the
plate), and the sample is sheared on, in the same direction, to failure. The peak of that second
stage is the yield-locus point (sigma_n, tau) of the consolidation P; the pre-shear's steady shear
stress is in meta.json's "preshear" and its rows in preshear.csv (same columns as shear.csv).
Areas use the total displacement; --preshear-mm + --travel-mm must fit in 0.3 box.
The pre-shear is the same for every failure load of a consolidation (same packing, load and travel), so it
runs once: its end state is saved with YADE's O.sceneToString in --preshear-cache (a file per key of every
option but --load-kg and --out, and of the scene scripts), and every test of that consolidation, the one
that made it included, goes on from O.stringToScene of it (meta.json "preshear_state"); not with --walls wet
or the viscel laws, whose state a saved scene does not carry whole (each such test runs its own). The reloaded scene
goes on as the uninterrupted one would but for round-off, which the shear then grows as any change of
machine or build does: in a small box (bench/shear_preshear.py) the failure peaks of one locus moved
by 0.00 %, 0.02 % and 5.6 %, and its tests took 0.49 of the time.

Wall yield locus (Jenike's wall friction test): with --wall-plate the bottom of the box is a plate of
the silo's wall material (params' wall material and friction phi_w) and the whole sample, in the
upper box (from WALL_GAP_M above the plate), slides over it: tau is the plate's horizontal force over
L^2, sigma_n the load over L^2 plus the whole sample's weight (sigma_overburden_Pa), and the plate's
own normal stress (less: the side walls carry part of the weight) is in meta.json as
sigma_wall_at_peak_Pa / sigma_wall_residual_Pa. (tau, sigma_wall) are points of the wall yield locus.
--walls wet adds liquid bridges between the spheres and the plate: the silo's --walls wet engine
(wall_bridges.WallBridges, the same liquid and c* K scaling), for the wet-wall designs' phi_x.

Outputs (SI units), written atomically (temporary name, then rename):
  DIR/shear.csv   t_s, disp_m, tau_Pa, sigma_n_Pa, sigma_plate_Pa, plate_z_m
                  tau = shear force on the upper half / A(disp),
                  sigma_n = F_n / A(disp), A(disp) = L (L - disp) (corrected area);
                  sigma_plate = measured plate contact force / A(disp).
  DIR/meta.json   inputs, tau_peak_Pa (peak of a 1 mm running mean),
                  sigma_overburden_Pa (weight of the spheres above the split plane / L^2,
                  to be added to sigma_n at low loads),
                  disp_peak_m, tau_residual_Pa (mean over the last 30 % of
                  the travel) and its standard error, status "complete".
Progress goes to stdout every few hundred steps.
"""
import argparse
import contextlib
import gzip
import hashlib
import io
import json
import math
import os
import sys
import time

import numpy as np
from yade import O, utils
from yade.wrapper import (Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, Ig2_Facet_Sphere_ScGeom,
                          Ig2_Wall_Sphere_ScGeom, NewtonIntegrator, PyRunner, Sphere)

HERE = os.path.dirname(os.path.abspath(__file__ if __file__.endswith(".py") else sys.argv[0]))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
import capillary  # noqa: E402  (this folder: the Scholtes engine and its tables)
import case_io  # noqa: E402  (this folder, put on the path just above)
import params  # noqa: E402  (the one source of physical parameters)
from scene.fill import CorruptFill, load_fill, move_aside, settle  # noqa: E402  (the silo's fill steps, shared)
from scene.files import EnvironmentProblem, os_problem, write_atomic, write_bytes_atomic  # noqa: E402  (its files)
from scene.laws import _before_newton, bridges_on, restore_friction, viscel_bridges_on, wet_contacts  # noqa: E402

G = params.GRAVITY        # m/s2
SAMPLE_EVERY = 50         # steps between records and controller checks
NEWTON_DAMPING = 0.2      # Cundall local damping of the TEST (quasi-static loading), not of the material
SOLID_FRACTION_GUESS = 0.58  # used only to choose the particle count for --height-mm
RESIDUAL_FRACTION = 0.3   # residual = mean tau over the last 30 % of the travel
PEAK_WINDOW_M = 1e-3      # running mean over 1 mm of displacement before taking the peak
LOAD_RAMP_S = 0.1         # the dead load is applied over this time (s)
PLATE_OMEGA = 60.0        # rad/s: the loading frame's dashpot is critical for this plate mode
WALL_GAP_M = 0.5e-3       # --wall-plate: the upper box ends this far above the wall plate (below every radius)
#: the controller's state at the end of the pre-shear that a saved pre-sheared state carries (JSON)
PRESHEAR_STATE = ("pre_rows", "bottom_sigma", "t_phase", "x_upper0", "upper_ids", "lower_ids", "side_ids", "plate_id",
                  "H_wall", "bottom_ids", "sphere_ids", "n_particles", "gamma_wet", "fill_bridges", "menisci", "h_c",
                  "z_s", "sigma_overburden", "support")
PRESHEAR_SCRIPTS = ("shear_box.py", "capillary.py", *case_io.SCENE_SCRIPTS)   # the silo's fill steps are shared


def parse_args(argv):
    """Parse and check the options; every bad value fails here, before any DEM work."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cstar", type=float, required=True, help="dimensionless capillary cohesion c*, [0, 1]")
    p.add_argument("--load-kg", type=float, required=True, help="dead load on the plate, kg, (0, 500]")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--box-mm", type=float, default=100.0, help="box side, mm, [30, 300] (default 100)")
    p.add_argument("--height-mm", type=float, default=44.0,
                   help="settled sample height the particle count aims at, mm, [20, 120] (default 44)")
    p.add_argument("--travel-mm", type=float, default=12.0, help="shear displacement, mm, (1, 0.3 box]")
    p.add_argument("--v-mm-s", type=float, default=20.0, help="shear velocity, mm/s, (0, 100] (default 20)")
    p.add_argument("--seed", type=int, default=1, help="seed of the packing, >= 0")
    p.add_argument("--preshear-kg", type=float, default=None,
                   help="pre-shear (consolidation) dead load, kg, (--load-kg, 500]: a yield-locus point (module doc)")
    p.add_argument("--preshear-mm", type=float, default=8.0,
                   help="pre-shear displacement, mm (default 8; with --preshear-kg)")
    p.add_argument("--wall-plate", action="store_true",
                   help="wall friction test: the sample slides over a plate of the wall material (module doc)")
    p.add_argument("--walls", choices=("dry", "wet"), default="dry",
                   help="with --wall-plate: wet = liquid bridges between the spheres and the plate, the silo's "
                        "--walls wet engine (wall_bridges.py: same liquid, c* K scaling); default dry")
    p.add_argument("--mu", type=float, default=None,
                   help="sphere-sphere friction coefficient after the fill, [0, 2] (default mu_st(c*), Sect. 4; "
                        "the dry-T_d sensitivity: which contact mu gives the measured angle)")
    p.add_argument("--dt", type=float, default=None, help="time step, s (default: params.DT_PAPER, the paper's 2e-5 s, which the committed shear results used)")
    p.add_argument("--law", default=None, help="contact law: hertz (c* = 0 only), scholtes, hertz-adhesion, viscel-cap or "
                                               "viscel; default params.default_law")
    p.add_argument("--force-factor", type=float, default=None,
                   help="override CALIBRATION bridge_force_factor (calibration scans; recorded in meta)")
    p.add_argument("--vb", type=float, default=None, help="override CALIBRATION Vb_m3, m3 (calibration scans)")
    p.add_argument("--dcap", type=float, default=None, help="override CALIBRATION dcap, N s/m (calibration scans)")
    p.add_argument("--preshear-cache", default=os.environ.get("SHEAR_PRESHEAR_CACHE") or
                   os.path.join(os.path.dirname(HERE), ".cache", "preshear"),
                   help="folder of the saved pre-sheared states (module doc; default $SHEAR_PRESHEAR_CACHE, else "
                        ".cache/preshear in the repository); '' runs every pre-shear")
    a = p.parse_args(argv)
    checks = [
        ("--cstar", a.cstar, 0.0 <= a.cstar <= 1.0, "[0, 1]"),
        ("--load-kg", a.load_kg, 0.0 < a.load_kg <= 500.0, "(0, 500]"),
        ("--box-mm", a.box_mm, 30.0 <= a.box_mm <= 300.0, "[30, 300]"),
        ("--height-mm", a.height_mm, 20.0 <= a.height_mm <= 120.0, "[20, 120]"),
        # the peak is a running mean over PEAK_WINDOW_M of displacement: a shorter travel has no peak
        ("--travel-mm", a.travel_mm, PEAK_WINDOW_M * 1e3 < a.travel_mm <= 0.3 * a.box_mm,
         f"({PEAK_WINDOW_M * 1e3:g}, {0.3 * a.box_mm:g}]"),
        ("--v-mm-s", a.v_mm_s, 0.0 < a.v_mm_s <= 100.0, "(0, 100]"),
        ("--seed", a.seed, a.seed >= 0, ">= 0"),
    ]
    if a.mu is not None:
        checks.append(("--mu", a.mu, 0.0 <= a.mu <= 2.0, "[0, 2]"))
    if a.preshear_kg is not None:
        room = 0.3 * a.box_mm - a.travel_mm
        checks += [("--preshear-kg", a.preshear_kg, a.load_kg < a.preshear_kg <= 500.0, f"(--load-kg = {a.load_kg:g}, 500]"),
                   ("--preshear-mm", a.preshear_mm, 0.0 < a.preshear_mm <= room,
                    f"(0, 0.3 box - travel] = (0, {room:g}]")]
    if a.law is None and 0.0 <= a.cstar <= 1.0:
        a.law = params.default_law(a.cstar)
    if a.dt is None:
        a.dt = params.DT_PAPER
    if a.law in params.LAWS:
        checks.append(("--dt", a.dt, 0.0 < a.dt <= params.dt_max(a.law), f"(0, {params.dt_max(a.law):.3g}]"))
    if a.force_factor is not None:
        checks.append(("--force-factor", a.force_factor, 0.0 <= a.force_factor <= 1e6, "[0, 1e6]"))
    if a.vb is not None:
        checks.append(("--vb", a.vb, 1e-15 <= a.vb <= 4e-8, "[1e-15, 4e-8] (Weigert needs Vb < 0.12 d^3)"))
    if a.dcap is not None:
        checks.append(("--dcap", a.dcap, 0.0 <= a.dcap <= 10.0, "[0, 10]"))
    for name, value, ok, allowed in checks:
        if not (ok and math.isfinite(float(value))):
            sys.exit(f"shear_box: {name} must be in {allowed}, got {value}")
    if a.walls == "wet" and not a.wall_plate:
        sys.exit("shear_box: --walls wet needs --wall-plate (the plate is the only wall a bridge is made to)")
    if a.walls == "wet":
        a.preshear_cache = ""       # the plate's bridges are Python-side state a saved scene does not carry
    if a.law in ("viscel", "viscel-cap"):
        # ViscElCapPhys keeps its bridge's effective radius R as a plain C++ member that O.sceneToString does not
        # save: a reloaded scene's bridges give NaN forces, so each test runs its own pre-shear
        a.preshear_cache = ""
    try:
        params.check_law(a.cstar, a.law)
    except ValueError as err:
        sys.exit(f"shear_box: --law: {err}")
    return a


def calibration(a):
    """params.CALIBRATION with the command-line overrides applied (as silo.py does)."""
    return params.calibration_with(bridge_force_factor=a.force_factor, Vb_m3=a.vb, dcap=a.dcap)


def rect(corners, material):
    """Two facets covering the planar quadrilateral `corners` (in order)."""
    c0, c1, c2, c3 = corners
    return [utils.facet([c0, c1, c2], fixed=True, material=material),
            utils.facet([c0, c2, c3], fixed=True, material=material)]


def jittered_lattice(diameters, L, seed):
    """Non-overlapping centres for `diameters` on a jittered cubic lattice inside [-L/2, L/2]^2 x [0, inf)."""
    rng = np.random.default_rng(seed + 7919)
    s = 1.05 * float(np.max(diameters))
    n_side = int(L // s)
    if n_side < 2:
        raise ValueError(f"box {L} m narrower than two lattice cells of {s} m")
    centres = []
    for k, d in enumerate(diameters):
        layer, rest = divmod(k, n_side * n_side)
        i, j = divmod(rest, n_side)
        slack = 0.5 * (s - d)
        jitter = rng.uniform(-slack, slack, size=3)
        centres.append(((i + 0.5) * s - n_side * s / 2 + jitter[0],
                        (j + 0.5) * s - n_side * s / 2 + jitter[1],
                        (layer + 0.5) * s + jitter[2]))
    return np.array(centres)


class DirectShear:
    """The test: the silo's settle loop (silo.settle) for the fill and the re-settle, then a small
    state machine driven by a labelled PyRunner: load -> shear -> done."""

    def __init__(self, a):
        self.options(a)
        self.pre_rows = []
        self.bottom_sigma = []                   # --wall-plate: normal stress on the wall plate, per row (Pa)
        self.phase = "fill"
        self.t_phase = 0.0
        self.x_upper0 = 0.0
        self.upper_ids, self.lower_ids, self.side_ids = [], [], []
        self.plate_id = None
        self.build()

    @classmethod
    def after_preshear(cls, a, state):
        """The controller of a scene just loaded from a saved pre-sheared state (O.stringToScene): the options
        of `a` (its own --load-kg), the saved PRESHEAR_STATE, YADE handles found again in the scene."""
        self = cls.__new__(cls)
        self.options(a)
        self.__dict__.update(state)
        self.cal = calibration(a)
        self.mat_particle, self.mat_wall = O.materials[0], O.materials[1]      # build()'s order
        self.ip2 = engine("contacts").physDispatcher.functors[0]
        self.phase = "unload"                # the pre-shear was saved as the unload began (step)
        return self

    def options(self, a):
        """What the options alone set (the failure load's F_n among them)."""
        self.a = a
        self.L = a.box_mm * 1e-3
        self.travel = a.travel_mm * 1e-3
        self.overhang = self.travel + 0.01       # reach of the bottom plate and y-walls beyond the box in x (m)
        self.v = a.v_mm_s * 1e-3
        self.F_n = a.load_kg * G                 # the normal force of the (failure) shear stage
        self.pre_travel = 0.0 if a.preshear_kg is None else a.preshear_mm * 1e-3
        self.M = a.load_kg if a.preshear_kg is None else a.preshear_kg   # the plate's mass: the first load
        self.support = 0.0                       # fraction of M g the loading frame holds up
        self.rows = []
        self.wall_clock0 = time.time()

    # ---------------- scene ----------------
    def build(self):
        a, L = self.a, self.L
        self.cal = calibration(a)
        # the silo's fill recipe (silo.py fill()): settle at params.FILL_MU, then restore mu_st
        self.mat_particle, self.mat_wall = params.materials(a.cstar, a.law, friction=params.FILL_MU,
                                                            calibration=self.cal)
        for m in (self.mat_particle, self.mat_wall):
            O.materials.append(m)
        radii = sample_radii(a, L)
        centres = jittered_lattice(2 * radii, L, a.seed)
        self.H_wall = float(centres[:, 2].max() + 2 * radii.max())
        # bottom (rough: particle material, like the machine's grooved plate) and full-height side walls
        e = self.overhang
        self.bottom_ids = O.bodies.append(rect([(-L / 2 - e, -L / 2, 0), (L / 2 + e, -L / 2, 0),
                                                (L / 2 + e, L / 2, 0), (-L / 2 - e, L / 2, 0)],
                                               self.mat_wall if a.wall_plate else self.mat_particle))
        self.side_ids = O.bodies.append(self.side_walls(0.0, self.H_wall, 0.0))
        self.sphere_ids = [O.bodies.append(utils.sphere(tuple(c), float(r), material=self.mat_particle))
                           for c, r in zip(centres, radii)]
        self.n_particles = len(radii)
        # [collider, InteractionLoop]; scholtes: MindlinCapillaryPhys, neverErase off until the bridges
        engines = params.contact_engines(a.cstar, a.law, calibration=self.cal, fill=a.law == "scholtes")
        adapt_engines(engines, a.cstar, self.cal, a.law)
        # as the silo (params.FILL_BRIDGES): hertz-adhesion bridges off during the fill, on after it
        self.ip2 = next(e for e in engines if e.label == "contacts").physDispatcher.functors[0]
        self.gamma_wet = getattr(self.ip2, "gamma", 0.0)
        self.fill_bridges = params.FILL_BRIDGES if a.law == "hertz-adhesion" else "on during fill"
        if a.law == "hertz-adhesion" and params.FILL_BRIDGES == "after-fill":
            self.ip2.gamma = 0.0
        O.engines = [ForceResetter(), *engines,
                     NewtonIntegrator(gravity=(0, 0, -params.GRAVITY), damping=params.FILL_NEWTON_DAMPING,
                                      label="newton"),
                     PyRunner(command="shear_test.step()", iterPeriod=SAMPLE_EVERY, label="controller")]
        O.dt = a.dt

    def side_walls(self, z0, z1, dx, flange=None):
        """Four vertical side walls between z0 and z1, shifted by dx in x; y-walls are long in x."""
        L, e = self.L, self.overhang
        m, b = self.mat_wall, []
        xm, xp = -L / 2 + dx, L / 2 + dx
        b += rect([(xm, -L / 2, z0), (xm, L / 2, z0), (xm, L / 2, z1), (xm, -L / 2, z1)], m)
        b += rect([(xp, -L / 2, z0), (xp, L / 2, z0), (xp, L / 2, z1), (xp, -L / 2, z1)], m)
        for y in (-L / 2, L / 2):
            b += rect([(xm - e, y, z0), (xp + e, y, z0), (xp + e, y, z1), (xm - e, y, z1)], m)
        if flange == "lower":   # lower box: flange beyond its +x wall, under the upper box's leading part
            b += rect([(xp, -L / 2, z1), (xp + e, -L / 2, z1), (xp + e, L / 2, z1), (xp, L / 2, z1)], m)
        elif flange == "upper":  # upper box: flange behind its -x wall, over the lower box's uncovered part
            b += rect([(xm - e, -L / 2, z0), (xm, -L / 2, z0), (xm, L / 2, z0), (xm - e, L / 2, z0)], m)
        return b

    # ---------------- controller ----------------
    def run(self, t):
        """Advance by simulated time t (s) (what silo.settle drives)."""
        O.run(max(1, int(round(t / O.dt))), True)

    def fill_and_load(self):
        """The silo's fill (silo.settle at FILL_MU; mu_st and the bridges restored; re-settle), then
        the dead load is put on. RuntimeError when the bed does not settle within FILL_T_MAX."""
        settle(self, params.FILL_V_SETTLED, params.FILL_T_MIN, params.FILL_T_MAX, label="shear_box fill")
        self.restore_friction()
        settle(self, params.FILL_V_SETTLED, params.RESETTLE_T_MIN, params.FILL_T_MAX, label="shear_box re-settle")
        if getattr(self, "capillary", None) is not None:
            self.menisci = capillary.check_menisci(self.capillary)   # bridges really pull (not dry)
            print(f"shear_box: bridges on: {self.menisci}", flush=True)
        self.start_load()

    def step(self):
        if self.phase == "load":
            self.ramp_load()
        elif self.phase == "preshear":
            self.record(self.pre_rows, self.M * G)
            if self.disp() >= self.pre_travel:
                self.start_unload()
                if self.a.preshear_cache:        # main() saves the scene at the end of this step, goes on from it
                    O.pause()
        elif self.phase == "unload":
            self.ramp_unload()
        elif self.phase == "shear":
            self.record(self.rows, self.F_n)
            if self.disp() - self.pre_travel >= self.travel:
                self.finish()

    def restore_friction(self):
        """As the silo's fill: mu_st (Sect. 4) back on the material and on every sphere-sphere contact."""
        if self.gamma_wet > 0 and self.ip2.gamma == 0.0:   # silo.py's own wetting of every existing contact
            wet_contacts(self.ip2, engine("contacts").lawDispatcher.functors[0], self.gamma_wet)
        if self.a.law == "scholtes" and self.a.cstar > 0:     # silo.py's own Scholtes bridges, after the fill
            self.capillary, _ = bridges_on(self.a.cstar, self.cal, check=False)   # menisci checked after the re-settle
        # --wall-plate: phi_w also back on the wall material and on every sphere-wall contact of the fill
        # (YADE gives a contact the smaller friction of its two materials: FILL_MU during the fill)
        tan_mu = restore_friction(self.mat_particle, self.sphere_ids, self.a.cstar, mu=self.a.mu,
                                  mat_wall=self.mat_wall if self.a.wall_plate else None)
        if self.a.law == "viscel-cap" and self.a.cstar > 0:   # the silo's own switch-on of the constant-volume bridges
            cal = self.cal
            self.menisci = viscel_bridges_on(self.run, self.mat_particle, params.gamma_eff(self.a.cstar, cal),
                                             cal["Vb_m3"], cal["theta_deg"], cal["dcap"])
        if self.a.walls == "wet":
            self.plate_bridges_on()
        self.phase, self.t_phase = "resettle", O.time
        print(f"shear_box: filled at t = {O.time:.3f} s (mu = {params.FILL_MU}); mu_st = {tan_mu:.3f} restored",
              flush=True)

    def plate_bridges_on(self):
        """--walls wet: the silo's sphere-wall bridge (wall_bridges.WallBridges, gamma_eff = c* K gamma, the
        calibration's volume and contact angle) between the spheres and the plate at z = 0: one horizontal
        segment over the plate's length in x (the engine's side "+x", normal pulling down), a PyRunner
        every step before the NewtonIntegrator. None at c* = 0 (no liquid)."""
        import wall_bridges
        gamma = params.gamma_eff(self.a.cstar, self.cal)
        self.wall_bridges = None
        if gamma <= 0.0:
            return
        e = self.overhang
        plate = {"+x": [((-self.L / 2 - e, 0.0), (self.L / 2 + e, 0.0))]}
        self.wall_bridges = wall_bridges.WallBridges(self.sphere_ids, plate, gamma, self.cal["Vb_m3"],
                                                     math.radians(self.cal["theta_deg"]))
        sys.modules["__main__"].__dict__["_shear_plate_bridges"] = self.wall_bridges
        _before_newton(PyRunner(iterPeriod=1, command="_shear_plate_bridges()", label="plate_bridges"))

    def top_of_bed(self):
        return max(b.state.pos[2] + b.shape.radius for b in O.bodies if isinstance(b.shape, Sphere))

    def start_load(self):
        z_top = self.top_of_bed()
        plate = utils.wall((0, 0, z_top + 1e-4), axis=2, sense=-1, material=self.mat_particle)
        self.plate_id = O.bodies.append(plate)
        plate.dynamic = True                   # (resets blockedDOFs, so it comes first)
        plate.state.blockedDOFs = "xyXYZ"      # free in z only; its x velocity is prescribed when shearing
        plate.state.mass = self.M              # the dead load: its weight M g is the normal force
        plate.state.inertia = (1.0, 1.0, 1.0)  # rotations are blocked; non-zero avoids 0/0
        engine("newton").damping = NEWTON_DAMPING
        self.t_phase = O.time
        self.phase = "load"
        print(f"shear_box: settled at t = {O.time:.3f} s, bed top {z_top * 1e3:.1f} mm; loading {self.M:g} kg")
        self.ramp_load()

    def ramp_load(self):
        """Dead load M g applied over LOAD_RAMP_S (an upward support force falling linearly to 0), then held
        until the plate has come to rest (|v_z| < 2 mm/s after the ramp + 0.05 s) or 0.5 s at most."""
        t = O.time - self.t_phase
        self.plate_force(max(0.0, 1.0 - t / LOAD_RAMP_S))
        v_z = O.bodies[self.plate_id].state.vel[2]
        if O.iter % (20 * SAMPLE_EVERY) == 0:
            print(f"shear_box: load t = {t:.2f} s, plate z {O.bodies[self.plate_id].state.pos[2] * 1e3:.2f} mm, "
                  f"v_z {v_z * 1e3:.2f} mm/s", flush=True)
        if self.plate_at_rest(t):
            self.start_shear()

    def plate_at_rest(self, t):
        """After a load change begun t s ago: True once the ramp (+ 0.05 s) is over and the plate moves
        at |v_z| < 2 mm/s, or after 0.5 s at most."""
        return (t > LOAD_RAMP_S + 0.05 and abs(O.bodies[self.plate_id].state.vel[2]) < 2e-3) or t > 0.5

    def plate_force(self, support):
        """External force on the plate: `support` x M g upward (load ramp) and the loading frame's
        dashpot -c_p v_z, c_p = 2 M omega_p (critically damps a plate-sample mode of period ~0.1 s;
        at the ~1 mm/s dilation rates of shearing it takes < 1 % of the load)."""
        c_p = 2.0 * self.M * PLATE_OMEGA
        v_z = O.bodies[self.plate_id].state.vel[2]
        O.forces.setPermF(self.plate_id, (0, 0, support * self.M * G - c_p * v_z))

    def start_shear(self):
        """Cut the side walls at half the consolidated height into a fixed lower and a moving upper box."""
        self.h_c = O.bodies[self.plate_id].state.pos[2]
        self.z_s = WALL_GAP_M if self.a.wall_plate else 0.5 * self.h_c
        for i in self.side_ids:
            O.bodies.erase(i)
        if not self.a.wall_plate:
            self.lower_ids = O.bodies.append(self.side_walls(0.0, self.z_s, 0.0, flange="lower"))
        self.upper_ids = O.bodies.append(self.side_walls(self.z_s, self.H_wall, 0.0, flange="upper"))
        self.set_shear_velocity(self.v)
        self.x_upper0 = O.bodies[self.upper_ids[0]].state.pos[0]
        # weight of the spheres above the shear plane adds to the plate's normal stress on it
        self.sigma_overburden = sum(O.bodies[i].state.mass for i in self.sphere_ids
                                    if O.bodies[i].state.pos[2] > self.z_s) * G / self.L ** 2
        self.t_phase = O.time
        self.phase = "shear" if self.a.preshear_kg is None else "preshear"
        print(f"shear_box: consolidated height {self.h_c * 1e3:.2f} mm at t = {O.time:.3f} s, "
              f"split at {self.z_s * 1e3:.2f} mm; {self.phase} at {self.v * 1e3:g} mm/s")

    def set_shear_velocity(self, v):
        """The upper box and the plate move along +x at v (m/s)."""
        for i in self.upper_ids:
            O.bodies[i].state.vel = (v, 0, 0)
        O.bodies[self.plate_id].state.vel = (v, 0, O.bodies[self.plate_id].state.vel[2])

    def start_unload(self):
        """End of the pre-shear: stop the shear and lower the normal load to --load-kg."""
        self.set_shear_velocity(0.0)
        self.t_phase, self.phase = O.time, "unload"
        print(f"shear_box: pre-shear done at disp {self.disp() * 1e3:.2f} mm; load {self.M:g} -> {self.a.load_kg:g} kg",
              flush=True)

    def ramp_unload(self):
        """The support force rises linearly to (1 - load/preshear) M g over LOAD_RAMP_S; then, once the plate is
        at rest (as ramp_load), the shear goes on at v to failure."""
        t = O.time - self.t_phase
        self.support = (1.0 - self.a.load_kg / self.M) * min(1.0, t / LOAD_RAMP_S)
        self.plate_force(self.support)
        if self.plate_at_rest(t):
            self.set_shear_velocity(self.v)
            self.t_phase, self.phase = O.time, "shear"

    def disp(self):
        return O.bodies[self.upper_ids[0]].state.pos[0] - self.x_upper0

    def record(self, rows, F_n):
        """One row (t in the stage, total disp, tau, sigma_n = F_n / A(disp), plate stress, plate z) to rows."""
        self.plate_force(self.support)
        d = self.disp()
        if self.a.wall_plate:      # the plate is under the whole sample: its area, its drag and its normal load
            A = self.L * self.L
            F_x = -sum(O.forces.f(i)[0] for i in self.bottom_ids)
            self.bottom_sigma.append(-sum(O.forces.f(i)[2] for i in self.bottom_ids) / A)
        else:
            A = self.L * (self.L - d)
            F_x = sum(O.forces.f(i)[0] for i in self.upper_ids) + O.forces.f(self.plate_id)[0]
        F_plate = O.forces.f(self.plate_id)[2] - O.forces.permF(self.plate_id)[2]   # contacts only (f holds permF)
        z = O.bodies[self.plate_id].state.pos[2]
        rows.append((O.time - self.t_phase, d, -F_x / A, F_n / A, F_plate / A, z))
        if len(rows) % 40 == 0:
            print(f"shear_box: {self.phase} disp {d * 1e3:6.2f} mm  tau {-F_x / A / 1e3:7.2f} kPa  "
                  f"sigma_n {F_n / A / 1e3:6.2f} kPa  plate z {z * 1e3:6.2f} mm  "
                  f"wall {time.time() - self.wall_clock0:5.0f} s", flush=True)

    def finish(self):
        self.phase = "done"
        O.pause()

    # ---------------- outputs ----------------
    def summary(self):
        """Peak (1 mm running mean) and residual (last RESIDUAL_FRACTION of the travel, with its standard
        error) of the shear stage; with a pre-shear, its steady state as "preshear" (Pa, m)."""
        n_win = max(1, int(round(PEAK_WINDOW_M / (self.v * SAMPLE_EVERY * O.dt))))
        r = np.array(self.rows)
        disp, tau = r[:, 1], r[:, 2]
        smooth = np.convolve(tau, np.ones(n_win) / n_win, mode="valid")
        k = int(np.argmax(smooth))
        tail = disp - self.pre_travel >= (1.0 - RESIDUAL_FRACTION) * self.travel
        tau_res, tau_res_se = tail_mean(tau[tail], n_win)
        out = {"tau_peak_Pa": float(smooth[k]), "disp_peak_m": float(disp[k + n_win // 2]),
               "tau_residual_Pa": tau_res, "tau_residual_se_Pa": tau_res_se,
               "sigma_n_nominal_Pa": self.F_n / self.L ** 2,
               "sigma_overburden_Pa": self.sigma_overburden,
               "sigma_n_at_peak_Pa": float(r[k + n_win // 2, 3]),
               "sigma_n_residual_Pa": float(r[tail, 3].mean()),
               "sigma_plate_mean_Pa": float(r[:, 4].mean()),
               "mean_overlap_over_radius": mean_overlap_over_radius()}
        if self.bottom_sigma:      # the wall plate's own normal stress (side-wall friction carries the rest)
            sb = np.array(self.bottom_sigma)
            out["sigma_wall_at_peak_Pa"] = float(sb[k + n_win // 2])
            out["sigma_wall_residual_Pa"] = float(sb[tail].mean())
        if self.pre_rows:
            q = np.array(self.pre_rows)
            steady = q[:, 1] >= (1.0 - RESIDUAL_FRACTION) * self.pre_travel
            tau_pre, tau_pre_se = tail_mean(q[steady, 2], n_win)
            out["preshear"] = {"load_kg": self.a.preshear_kg, "travel_m": self.pre_travel,
                               "tau_steady_Pa": tau_pre, "tau_steady_se_Pa": tau_pre_se,
                               "sigma_n_steady_Pa": float(q[steady, 3].mean()),
                               "tau_end_Pa": float(np.mean(q[-n_win:, 2]))}
        return out

    def write(self):
        out = self.a.out
        summary = self.summary()
        bad = [k for k, v in {**summary, **(summary.get("preshear") or {})}.items()
               if k.endswith("_Pa") and isinstance(v, float) and not math.isfinite(v)]
        if bad:                     # a NaN force is never a measurement: no record, and the caller sees it
            sys.exit(f"shear_box: the test gave non-finite stresses ({', '.join(sorted(bad))}): no record written")
        os.makedirs(out, exist_ok=True)
        for name, rows in (("shear.csv", self.rows), ("preshear.csv", self.pre_rows)):
            if not rows:
                continue
            text = io.StringIO()
            np.savetxt(text, np.array(rows), delimiter=",", fmt="%.8g",
                       header="t_s,disp_m,tau_Pa,sigma_n_Pa,sigma_plate_Pa,plate_z_m", comments="")
            case_io.write_atomic(os.path.join(out, name), text.getvalue())
        a = self.a
        meta = {"status": "complete", "cstar": a.cstar, "load_kg": a.load_kg, "box_m": self.L,
                "box_note": "27-T2160 square box assumed; normal force = load_kg * 9.81 N",
                "height_target_m": a.height_mm * 1e-3, "h_consolidated_m": self.h_c, "z_split_m": self.z_s,
                "travel_m": self.travel, "v_m_s": self.v, "seed": a.seed, "dt_s": O.dt,
                "n_particles": self.n_particles, "newton_damping": NEWTON_DAMPING,
                "fill_bridges": self.fill_bridges, "wall_plate": bool(a.wall_plate), "walls": a.walls,
                **({"plate_bridges": {"standing": self.wall_bridges.count(), "formed": self.wall_bridges.formed,
                                      "ruptured": self.wall_bridges.ruptured}}
                   if getattr(self, "wall_bridges", None) is not None else {}),
                "menisci": getattr(self, "menisci", None),
                **({"preshear_state": self.preshear_state} if getattr(self, "preshear_state", None) else {}),
                "physics": params.inputs(a.cstar, law=a.law, calibration=self.cal),
                **({"mu_override": a.mu} if a.mu is not None else {}),
                **summary,
                "sim_time_s": O.time, "wall_s": time.time() - self.wall_clock0,
                "yade_version": yade_version(), "git_commit": case_io.git_commit()}
        case_io.write_atomic(os.path.join(out, "meta.json"), json.dumps(meta, indent=1))
        print(f"shear_box: wrote {out}/shear.csv and meta.json: tau_peak {meta['tau_peak_Pa'] / 1e3:.2f} kPa, "
              f"tau_res {meta['tau_residual_Pa'] / 1e3:.2f} kPa at sigma_n {meta['sigma_n_nominal_Pa'] / 1e3:.2f} kPa")


def tail_mean(tau, n_win):
    """(mean, standard error) of a run of shear stresses (Pa), samples within one n_win window counted
    as one (they are correlated); se None for fewer than two samples."""
    n_eff = max(1, len(tau) // n_win)
    return float(tau.mean()), (float(tau.std(ddof=1) / math.sqrt(n_eff)) if len(tau) > 1 else None)


# ---------------- glue to params.py (the one parameter source) ----------------
def sample_radii(a, L):
    """Rosin-Rammler radii (params.sample_radii), as many as fill L x L x height at the guessed solid fraction."""
    probe = params.sample_radii(2000, a.seed)
    v_mean = float(np.mean(4.0 / 3.0 * math.pi * probe ** 3))
    n = int(round(SOLID_FRACTION_GUESS * L * L * a.height_mm * 1e-3 / v_mean))
    return params.sample_radii(n, a.seed)


def adapt_engines(engines, c_star, cal, law):
    """Let params' collider and InteractionLoop also see the top plate (a Wall), and (viscel only,
    whose Weigert bridge outlives the contact) size the sphere bounding boxes for the bridge
    rupture distance of the calibration actually used."""
    for eng in engines:
        if eng.label == "collider":
            eng.boundDispatcher.functors = list(eng.boundDispatcher.functors) + [Bo1_Wall_Aabb()]
            reach = params.bridge_rupture_distance(c_star, cal) if law == "viscel" else 0.0
            enlarge = 1.0 + 1.1 * reach / params.d_range()[0]
            for f in eng.boundDispatcher.functors:
                if isinstance(f, Bo1_Sphere_Aabb):
                    f.aabbEnlargeFactor = max(f.aabbEnlargeFactor, enlarge)
        elif eng.label == "contacts":
            facet = [f for f in eng.geomDispatcher.functors if isinstance(f, Ig2_Facet_Sphere_ScGeom)]
            wall = Ig2_Wall_Sphere_ScGeom()
            if facet and hasattr(wall, "hertzian"):
                wall.hertzian = facet[0].hertzian
            eng.geomDispatcher.functors = list(eng.geomDispatcher.functors) + [wall]


def engine(label):
    """The engine with this label."""
    return next(e for e in O.engines if e.label == label)


def mean_overlap_over_radius():
    vals = [i.geom.penetrationDepth / min(O.bodies[i.id1].shape.radius, O.bodies[i.id2].shape.radius)
            for i in O.interactions if i.isReal and isinstance(O.bodies[i.id1].shape, Sphere)
            and isinstance(O.bodies[i.id2].shape, Sphere) and i.geom.penetrationDepth > 0]
    return float(np.mean(vals)) if vals else 0.0


def yade_version():
    import yade.config
    return yade.config.revision


def preshear_path(a):
    """(path of the saved pre-sheared state, its key inputs): every option but the failure load and the output,
    the scene scripts' sha256 and YADE's version (module doc)."""
    options = {k: v for k, v in sorted(vars(a).items()) if k not in ("load_kg", "out", "preshear_cache")}
    inputs = {"options": options, "scripts": case_io.scripts_sha256(PRESHEAR_SCRIPTS, HERE), "yade": yade_version()}
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]
    return os.path.join(a.preshear_cache, f"preshear-{key}.bin.gz"), inputs


def save_preshear(test, path, inputs):
    """The scene (O.sceneToString, gzip) and the controller's PRESHEAR_STATE, written atomically: the index
    (.json, with the scene's sha256) first, the scene last (its existence is what a later test looks for)."""
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
    except OSError as err:
        raise os_problem(err, os.path.dirname(path), "--preshear-cache") from None
    data = gzip.compress(O.sceneToString(), mtime=0)
    index = {"inputs": inputs, "sha256": hashlib.sha256(data).hexdigest(),
             "state": {k: getattr(test, k) for k in PRESHEAR_STATE if hasattr(test, k)},
             "preshear_wall_s": time.time() - test.wall_clock0}
    write_atomic(path[:-len(".bin.gz")] + ".json", json.dumps(index) + "\n", "--preshear-cache")
    write_bytes_atomic(path, data, "--preshear-cache")
    print(f"shear_box: pre-sheared state saved: {path}", flush=True)


def fresh_test(args):
    """A new test: the scene built, filled and loaded (its controller in this module's globals)."""
    global shear_test                      # the PyRunner's command names it in this module's globals
    shear_test = DirectShear(args)
    print(f"shear_box: c* = {args.cstar:g}, {args.load_kg:g} kg on a {args.box_mm:g} mm box "
          f"(sigma_n = {shear_test.F_n / shear_test.L ** 2 / 1e3:.2f} kPa), {shear_test.n_particles} spheres, "
          f"dt = {O.dt:.2e} s", flush=True)
    try:
        shear_test.fill_and_load()
    except RuntimeError as err:
        sys.exit(f"shear_box: {err}")
    return shear_test


def run_until(phase, t_budget):
    """O.run for at most t_budget simulated s; exit unless the controller reached `phase`."""
    O.run(int(t_budget / O.dt), True)
    if shear_test.phase != phase:
        sys.exit(f"shear_box: stopped in phase {shear_test.phase}")


def main(argv):
    """Run one shear test (module doc) and write its record."""
    global shear_test
    t0 = time.time()
    args = parse_args(argv)
    if args.preshear_kg is None or not args.preshear_cache:
        test = fresh_test(args)
        # load and unload (<= 0.5 s each), pre-shear and shear travel, margin
        run_until("done", 1.6 + 1.2 * (test.pre_travel + test.travel) / test.v)
        test.write()
        return
    path, inputs = preshear_path(args)
    made = False
    # a saved Scholtes engine reads its capillary tables from the cwd as it loads (else: no capillary force)
    loading = capillary.tables_folder() if args.law == "scholtes" and params.gamma_eff(args.cstar, calibration(args)) > 0 \
        else contextlib.nullcontext()
    while True:
        if not os.path.exists(path):
            test = fresh_test(args)
            run_until("unload", 1.0 + 1.2 * test.pre_travel / test.v)     # load (<= 0.5 s), pre-shear, margin
            try:
                save_preshear(test, path, inputs)
            except EnvironmentProblem as err:
                sys.exit(f"shear_box: {err}")
            made = True
        try:
            with loading:
                saved = load_fill(path, inputs)      # O.stringToScene, after the checksum
            break
        except CorruptFill as why:
            if made:
                sys.exit(f"shear_box: --preshear-cache {path}: the state just saved reads back corrupt ({why}): "
                         "check the disk or give another --preshear-cache")
            print(f"shear_box: saved pre-sheared state {path} is corrupt ({why}): moved aside to "
                  f"{move_aside(path)}; making it again", flush=True)
    shear_test = test = DirectShear.after_preshear(args, saved["state"])
    test.wall_clock0 = t0
    test.preshear_state = {"key": os.path.basename(path)[len("preshear-"):-len(".bin.gz")], "made_by_this_test": made,
                           "preshear_wall_s": saved["preshear_wall_s"]}
    print(f"shear_box: going on from the pre-sheared state {path}, failure load {args.load_kg:g} kg", flush=True)
    test.plate_force(test.support)              # the frame's force of the last controller step (not in the scene)
    run_until("done", 0.6 + 1.2 * test.travel / test.v)     # unload (<= 0.5 s), shear travel, margin
    test.write()


if __name__ == "__main__":
    main(sys.argv[1:])
