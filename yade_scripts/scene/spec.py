"""One case resolved once: the frozen specification that every part of the scene reads (SI units).

resolve(opts) turns validated options into a CaseSpec (law, materials, bridges, geometry, vibration,
record settings); case_inputs(spec) is the record's `inputs`; meta.json carries spec.as_json() as
"case_spec". Every physical value comes from params.py; here they are only chosen for the case.
"""
import dataclasses
import math
from dataclasses import dataclass

import params
from scene.options import calibration

#: the laws whose bridges fill() switches on after the dry fill, and how (viscel keeps its own from the start)
AFTER_FILL = {"hertz-adhesion": "adhesion", "scholtes": "scholtes", "viscel-cap": "viscel-cap"}
#: option -> the key of the inputs it overrides, in the order the inputs list them
OVERRIDES = (("mu", "mu_st"), ("phi_w", "phi_w_deg"), ("betan", "betan"))


@dataclass(frozen=True)
class Geometry:
    """The Fig. 1 silo at scale S, m: outlet_w_m before S (--outlet), the other lengths times S."""
    hopper: str
    outlet_w_m: float
    scale: float
    section_w_m: float
    h_hopper_m: float
    h_vertical_m: float
    h_total_m: float
    h_fill_top_m: float

    @property
    def outlet_m(self):
        """The outlet width times S, m."""
        return self.scale * self.outlet_w_m


@dataclass(frozen=True)
class Materials:
    """Friction, damping and stiffness of the contacts: fill_mu during the fill; mu_st (Sect. 4) and phi_w_deg
    (Table 1, deg) after it; betan = betas = Hc of eq. (2) set after the fill, None: as built; e_scale."""
    fill_mu: float
    mu_st: float
    phi_w_deg: float
    betan: float | None
    overrides: tuple          # the inputs' keys that options override (mu_st, phi_w_deg, betan)
    e_scale: float = 1.0      # Young's modulus of spheres and walls: params.E_P x e_scale (--e-scale)


@dataclass(frozen=True)
class Bridges:
    """Liquid bridges (Sect. 4: the force at c* is c* K the physical one). after_fill: what fill()
    switches on ("adhesion", "scholtes", "viscel-cap" or None); calibration: params.CALIBRATION with
    the overrides, as (key, value) pairs; gamma_eff_N_m = c* K gamma; walls: dry or wet;
    wall_bridge_every: steps between the wall-bridge engine's calls (forces held in between)."""
    after_fill: str | None
    calibration: tuple
    gamma_eff_N_m: float
    Vb_m3: float
    theta_deg: float
    dcap: float
    walls: str
    wall_bridge_every: int = 1

    @property
    def cal(self):
        """The calibration as a dict (what params' builders take)."""
        return dict(self.calibration)

    @property
    def wet_walls(self):
        """Sphere-wall bridges on: --walls wet with a bridge force."""
        return self.walls == "wet" and self.gamma_eff_N_m > 0


@dataclass(frozen=True)
class Vibration:
    """Vertical vibration from the opening: Gamma = A omega^2 / g (0: none) at freq_Hz."""
    Gamma: float
    freq_Hz: float


@dataclass(frozen=True)
class Record:
    """What is recorded and when it stops: t_max_s, the stall window stall_t_s, the record period
    record_dt_s, the Fig. 5 wall-stress window (s after the opening), the VTK folder and period (s)."""
    t_max_s: float
    stall_t_s: float
    record_dt_s: float
    wall_stress_window_s: tuple
    vtk: str | None
    vtk_every_s: float


@dataclass(frozen=True)
class CaseSpec:
    """One case, resolved from its options once (resolve)."""
    c_star: float
    law: str
    n_particles: int
    seed: int
    dt_s: float
    threads: int
    geometry: Geometry
    materials: Materials
    bridges: Bridges
    vibration: Vibration
    record: Record
    fill_cache: str           # where the saved fills are kept (not part of the case: left out of as_json)

    def as_json(self):
        """The spec as a JSON-able dict (meta.json "case_spec")."""
        out = dataclasses.asdict(self)
        out.pop("fill_cache")
        out["bridges"]["calibration"] = self.bridges.cal
        return out


def resolve(opts):
    """The CaseSpec of validated options (validate has resolved the law)."""
    cal = calibration(opts)
    s = opts.scale
    geometry = Geometry(opts.hopper, opts.outlet, s, s * params.SECTION_W, s * params.H_HOPPER,
                        s * params.H_VERTICAL, s * params.H_TOTAL, s * params.H_FILL_TOP)
    materials = Materials(params.FILL_MU, params.mu_st(opts.cstar) if opts.mu is None else opts.mu,
                          params.phi_w_deg(opts.cstar) if opts.phi_w is None else opts.phi_w, opts.betan,
                          tuple(key for name, key in OVERRIDES if getattr(opts, name) is not None), opts.e_scale)
    bridges = Bridges(AFTER_FILL.get(opts.law) if opts.cstar > 0 else None, tuple(cal.items()),
                      params.gamma_eff(opts.cstar, cal), cal["Vb_m3"], cal["theta_deg"], cal["dcap"], opts.walls,
                      opts.wall_bridge_every)
    record = Record(opts.t_max, opts.stall_t, params.RECORD_DT, tuple(params.WALL_STRESS_WINDOW), opts.vtk,
                    opts.vtk_every)
    return CaseSpec(opts.cstar, opts.law, opts.particles, opts.seed, opts.dt, opts.threads, geometry, materials,
                    bridges, Vibration(opts.vib_gamma, opts.vib_freq), record, opts.fill_cache)


def run_inputs(opts):
    """Every input that decides the run of validated options (case_inputs of their CaseSpec)."""
    return case_inputs(resolve(opts))


def case_inputs(spec):
    """Every input that decides the run (physics from params.py + the case), for meta.json "inputs"."""
    g, m, b, r = spec.geometry, spec.materials, spec.bridges, spec.record
    out = params.inputs(spec.c_star, law=spec.law, fill_mu=m.fill_mu, calibration=b.cal, e_scale=m.e_scale)
    out.update({
        "n_particles": spec.n_particles, "seed": spec.seed, "dt_s": spec.dt_s, "hopper": g.hopper,
        "t_max_s": r.t_max_s,
        "geometry": {"outlet_w_m": g.outlet_m, "section_w_m": g.section_w_m, "h_hopper_m": g.h_hopper_m,
                     "h_vertical_m": g.h_vertical_m, "h_total_m": g.h_total_m, "wall_bin_dz_m": params.WALL_BIN_DZ},
        "fill": {"method": ("jittered lattice above the hopper, settled at fill_mu (wall contacts too: the "
                            "smaller angle), saved once per fill key; then mu_st and phi_w restored on "
                            "every contact, re-settled"),
                 "newton_damping": params.FILL_NEWTON_DAMPING, "v_settled_m_s": params.FILL_V_SETTLED,
                 "fill_mu": m.fill_mu},
        "record": {"record_dt_s": r.record_dt_s, "delete_below_m": params.DELETE_BELOW,
                   "surface_grid": params.SURFACE_GRID, "surface_gap_m": params.SURFACE_GAP,
                   "surface": "median over columns of the top of the contiguous stack on the column floor",
                   "stall_t_s": r.stall_t_s, "v_dead_m_s": params.V_DEAD, "arch_min_core": params.ARCH_MIN_CORE,
                   "wall_stress_window_s": list(r.wall_stress_window_s)},
    })
    if g.scale != 1.0:                 # absent: S = 1 (records made before --scale stay valid)
        out["geometry"]["scale"] = g.scale
    if spec.c_star > 0:
        out["fill"]["bridges"] = params.FILL_BRIDGES if spec.law in AFTER_FILL else "on during fill"
    if b.walls == "wet":               # absent when dry: the records made before --walls stay valid
        out["wall_bridges"] = None if b.gamma_eff_N_m == 0 else {
            "model": ("sphere-plane constant-volume bridge, Rabinovich 2005 eq. 19-20, rupture Willett 2000 eq. 15 "
                      "with R_eff = 2R (yade_scripts/wall_bridges.py); switched on after the fill"),
            "gamma_eff_N_m": b.gamma_eff_N_m, "Vb_m3": b.Vb_m3, "theta_deg": b.theta_deg}
        if b.wall_bridge_every != 1 and out["wall_bridges"] is not None:    # absent at 1: older records stay valid
            out["wall_bridges"].update(
                every_steps=b.wall_bridge_every,
                held=("the engine runs every every_steps steps; each sphere's bridge force is a YADE permanent "
                      "force held until the next call; formation and rupture seen up to every_steps - 1 steps late"))
    v = spec.vibration
    if v.Gamma > 0:
        out["vibration"] = {"model": "vertical vibration as modulated gravity g (1 + Gamma sin(2 pi f t)), "
                                     "t from the opening", "Gamma": v.Gamma, "freq_Hz": v.freq_Hz,
                            "amplitude_m": v.Gamma * params.GRAVITY / (2 * math.pi * v.freq_Hz) ** 2}
    for key in m.overrides:            # absent unless given: older records stay valid
        if key == "betan":
            out["contact_params"].update(betan=m.betan, betas=m.betan, Hc=m.betan)
        else:
            out["friction"][key] = getattr(m, key)
        out.setdefault("overrides", []).append(key)
    return out
