"""The ONE source of truth for every physical parameter of the silo study (SI units).

Paper: Leszczynski et al., "Modeling the transition between stable and unstable
operation while emptying a silo" (spec in ../shared/seed). Each constant names
the paper's section, table or equation it comes from; values the paper leaves
open are marked CHOICE (with the reason) or sit in the CALIBRATION block.

Importable from any YADE script (``sys.path`` must hold this folder):

    import params
    mat_p, mat_w = params.materials(c_star)          # add to O.materials yourself
    engines = params.contact_engines(c_star)         # [collider, InteractionLoop, ...]
    radii = params.sample_radii(3000, seed=1)        # Rosin-Rammler, eq. in Sect. 2

The builder functions import YADE lazily, so the pure-number part (constants,
``mu_st``, ``phi_w_deg``, ``sample_radii``, ``inputs``) also imports in plain
Python for tests and analysis.

Contact-law mapping (Sect. 2, eq. 1-2):
  * law "hertz" (c* = 0 only: no capillary machinery at all): YADE's
    Hertz-Mindlin ``Ip2_FrictMat_FrictMat_MindlinPhys`` + ``Law2_ScGeom_MindlinPhys_Mindlin``.
    Its normal stiffness F = k~ delta^1.5 with k~ = 4/3 E* sqrt(r~) is exactly eq. (1)
    (E* = 1/((1-nu_i^2)/E_i + (1-nu_j^2)/E_j), r~ the reduced radius). Eq. (2) is a
    viscous dashpot proportional to sqrt(m~ k) with the empirical constant Hc; we map
    Hc onto YADE's damping ratio ``betan`` (c_n = 2 betan sqrt(m~ k_n), k_n the
    tangent Hertz stiffness), i.e. betan = Hc = 0.1, and the same for ``betas``.
  * law "viscel" (any c*; the only law with YADE's own capillary bridge): linear
    spring-dashpot ``ViscElCapMat`` (``Capillar=False`` at c* = 0). YADE derives
    k_n, c_n per pair from a contact time ``tc`` and restitution ``en``; we take
    tc = the Hertz (eq. 1) contact duration of two d63 spheres at the impact speed
    V_IMPACT, and en = exp(-pi Hc / sqrt(1 - Hc^2)), the restitution coefficient of
    a dashpot with damping ratio Hc (eq. 2). So both laws share contact time and
    dissipation at the design impact; they differ at other speeds (see bench/dem_speed_accuracy.py).

Capillary bridge (Sect. 2, eq. 3-7, and Sect. 4), what c* means in the scene: YADE's Scholtes liquid bridge,
law "scholtes" (CALIBRATION["wet_law"]): Law2_ScGeom_CapillaryPhys_Capillarity on
Hertz-Mindlin, with the project's own Laplace-Young tables (yade_scripts/capillary_tables/,
made by capillary_tables.py in ~25 s; capillary.py reads and checks them). It is driven by a
constant suction; u* = uc R / gamma fixes the bridge (U* = 9.44: 1e-9 m^3 at contact between
two d63 spheres, rupture 0.34 mm). The c* scaling of Sect. 4 ("10 times less") multiplies
surface tension and suction together (scholtes_parameters), so F(D; c*) = c* F(D; 1) at every
separation D with bridge shape, volume and rupture fixed. No bridge on the walls (facets).
The bridges are switched on after the fill (scene/laws.py bridges_on). The eq. (3)-(7) model itself,
as printed and corrected, is analysis/sweep/bridge_force.py. Named alternatives: "hertz-adhesion"
(YADE's constant contact adhesion, the first sweep's law) and "viscel" (ViscElCapMat with
YADE's Weigert bridge; pulls only between separated spheres, chatters at large factors).
run_inputs()'s fill "bridges" entry says so ("after-fill"); records made before 2026-12-15
said "on during fill" there (a provenance slip of the text only: the code always switched
the bridges on after the fill), and the committed ones were corrected in place.
"""
import math

# --------------------------------------------------------------------------- particles
N_PARTICLES = 3000          # Sect. 2: "3,000 particles of peas"
D63_M = 0.0071              # Sect. 2: Rosin-Rammler d63 = 0.0071 m
RR_N = 18.0                 # Sect. 2: Rosin-Rammler spread n = 18
PSD_QUANTILES = (0.01, 0.99)  # CHOICE: RR truncated to its 1-99 % quantiles (5.5-7.7 mm)
RHO_P = 1300.0              # Sect. 2: particle density, kg/m^3
E_P = 4.0e6                 # Sect. 2: Young's modulus, Pa
NU_P = 0.2                  # Sect. 2: Poisson's ratio
E_WALL = E_P                # CHOICE: paper gives no wall material; walls get the pea's E, nu
NU_WALL = NU_P              #         (so eq. 1 uses the same E* for walls as for pairs)
HC = 0.1                    # Sect. 2, eq. (2): empirical damping constant -> damping ratio
V_IMPACT = 1.0              # CHOICE: design impact speed (m/s) for the viscel law's tc

# --------------------------------------------------------------------------- friction
MU_ST_DRY = 0.92            # Sect. 2 / Sect. 4: mu_st = 0.92 - 0.11 c*
MU_ST_SLOPE = 0.11
PHI_W_DRY_DEG = 21.0        # Table 1: phi_w = 21.0 deg (dry w = 0 % and natural wet 11.06 %)
PHI_W_WET_DEG = 18.0        # Table 1: phi_w = 18.0 deg (wet w = 27.40 %, i.e. c* = 1)
# CHOICE: phi_w linear in c*, 21 deg at c* = 0 to 18 deg at c* = 1 (the paper's own
# linear rule for mu_st); Table 1 has 21 deg also at c* = 5.5/10.6 = 0.52, a
# piecewise reading would differ by < 1.6 deg there.
MU_DY = 0.05                # Sect. 2: "coefficient of kinetic friction mu_dy = 0.05".
# NOT USED: YADE's Coulomb slider (Mindlin and ViscEl) has one friction coefficient
# for sticking and sliding. mu_dy = 0.05 as the sliding coefficient would make peas
# flow like lubricated beads; we keep mu_st for both and record mu_dy as unused.
FILL_NEWTON_DAMPING = 0.2   # CHOICE: YADE's non-viscous damping during the fill only (0 after)
FILL_V_SETTLED = 0.01       # the fill has settled when the rms sphere speed is below this (m/s)
FILL_T_MAX = 4.0            # give up the fill after this simulated time (s)
FILL_T_MIN = 0.3            # the fill runs at least this simulated time before it counts as settled (s)
RESETTLE_T_MIN = 0.1        # the re-settle after mu_st and the bridges are restored: at least this (s)
FILL_BRIDGES = "after-fill" # CHOICE: capillary bridges (hertz-adhesion law) are switched on after
# the fill has settled, on every existing contact, before mu_st is restored. With the bridges on
# during the fill (at the provisional force factor) the bed builds like a cohesive powder,
# h_bed = 0.290 m at c* = 0.35 (measured), far above the paper's wet DEM 0.225 m / experiment
# 0.23 m; with them switched on after a dry fill the wet bed starts as dense as the dry one.
# (The viscel law keeps its Weigert bridges on during the fill: they form only on contact.)
FILL_MU = 0.1               # CHOICE: inter-particle friction during the fill (Sect. 3 of
# DESIGN: a fill at mu = 0.92 is loose, h_bed 0.239 m). Peas poured into a box pack
# densely; the fill runs at FILL_MU, then mu_st is restored on every contact and the
# bed re-settles before the lock opens. Walls keep phi_w during the fill.

# --------------------------------------------------------------------------- capillarity
GAMMA = 0.0725              # Sect. 2: surface tension gamma = 0.0725 J/m^2
CAPILLARY_TYPE = "Weigert"  # law "viscel": YADE's Weigert bridge (volume-driven)
CAPILLARY_TYPE_CV = "Willett_numeric"  # law "viscel-cap": constant-volume bridge closest to the corrected
#                             eq. (3)-(7) (4-5 %), Willett/Lian rupture S_c ~ Vb^(1/3) (1.0 mm at 1e-9 m^3)
WALLS = ("dry", "wet")      # silo.py --walls: wet adds sphere-wall bridges (wall_bridges.py), any wet law
VIB_GAMMA_RANGE = (0.0, 1.0)   # silo.py --vib-gamma: Gamma = A omega^2 / g of the vertical vibration
VIB_FREQ_RANGE = (1.0, 200.0)  # silo.py --vib-freq, Hz
C_MAX_PA = 10.6e3           # Sect. 2: c_max = 10.6 kPa at c* = 1 (c* = c / c_max, Sect. 4)

# ============================ CALIBRATION ====================================
# The ONLY block the shear-box calibration (virtual direct shear test) edits: the knobs the
# paper leaves open. Every record's meta.json copies this block, so a record says
# which calibration made it. Keep the keys; change values and NAME together.
# CHOSEN by the shear-box calibration (yade_scripts/shear_box.py, results/shear/calibration.json and estimates.md):
# an EFFECTIVE bridge force factor of 10 on Fisher's bridge 2 pi R gamma (16 mN per contact at
# c* = 1, Bond number ~7), wet_law "hertz-adhesion". Evidence: 60 x 60 mm virtual shear box at the
# silo's stresses (0.5-1.7 kPa): c* = 1 peak phi 40.4 +- 1.8 deg, c 0.09 +- 0.07 kPa (paper 39.1 deg;
# Table 1's sigma_cp = 0.484 kPa means c ~ 0.115 kPa at that stress); dry residual phi 41.9 +- 3.0 deg,
# c 0.08 +- 0.13 kPa (paper 43 deg, c ~ 0). The paper's c_max = 10.6 kPa (25-100 kg loads) is NOT
# reproduced: physical bridges give ~40 Pa (Rumpf), and at those loads the E = 4 MPa spheres give an
# intercept of 9.6 +- 2.1 kPa already dry (curved envelope, no peak in 20 mm), 7.7 +- 1.9 kPa at a
# factor of 600. The name/source strings below are copied into every record's inputs: changing them
# makes `make dem` rerun every c* > 0 case, so they keep the text the committed sweep was run with.
CALIBRATION = {
    "name": "scholtes-K1",
    "source": ("bridge model: Scholtes liquid bridge (Laplace-Young tables), physical force (K = 1): at c* = 1 the "
               "60 mm shear box at 0.5-1.5 kPa gives peak phi 42.7 deg, c 0.21 kPa >= 0.115 kPa (criterion)"),
    "wet_law": "scholtes",
    # Scholtes law (Law2_ScGeom_CapillaryPhys_Capillarity): constant suction. The dimensionless
    # suction u* = uc R / gamma fixes the bridge: U_STAR = 9.44 holds Vb = 1.0e-9 m^3 at contact
    # between two d63 spheres (Laplace-Young, yade_scripts/capillary.py bridge_properties),
    # rupture gap 0.338 mm. Why 1e-9 m^3: see BRIDGE_VOLUME below.
    "u_star": 9.44,
    "Vb_m3": 1.0e-9,                  # bridge volume at contact that u_star gives (documentation)
    # K: force at c* = 1 is K x the physical bridge (K = 1 physical). CRITERION, stated before the
    # runs (bridge model): K is the smallest of 1, 3, 10 for which the virtual shear box at silo stresses
    # (60 mm box, 0.5-1.5 kPa, calibration.py LOW series) gives at c* = 1 a peak cohesion of at least
    # 0.115 kPa: Table 1's sigma_cp = 0.484 kPa at phi = 39.1 deg is the uniaxial strength of a
    # Mohr-Coulomb material with c = sigma_cp (1 - sin phi) / (2 cos phi) = 0.115 kPa. If none does, 10.
    # RESULT (results/shear/README.md): K = 1 gives c = 0.21 kPa at c* = 1, so K = 1 (the physical
    # bridge) by the letter of the criterion; but one packing per load scatters c by +-0.2 kPa
    # (K = 3: -0.02 +- 0.17; only K = 10, 0.50 +- 0.16 kPa, is resolved): met only nominally.
    "bridge_force_factor": 1.0,
    "theta_deg": 0.0,                 # wetting angle of the tables (fully wetting)
    "dcap": 0.0,                      # viscel only: capillary-phase damping, N s/m
}
# Earlier calibration (first shear-box calibration), kept as a named alternative and under its own name in its
# records: {"name": "regime-F10", "wet_law": "hertz-adhesion", "bridge_force_factor": 10.0,
# "Vb_m3": 1e-9, "theta_deg": 0, "dcap": 0}; select with --law hertz-adhesion --force-factor 10.
# ========================== end CALIBRATION ==================================


def calibration_with(**overrides):
    """CALIBRATION with command-line overrides applied (a value of None keeps the block's).

    Each override appends "+override" to the name, so a record made with one says so."""
    cal = dict(CALIBRATION)
    for key, value in overrides.items():
        if value is not None:
            if key not in cal:
                raise ValueError(f"calibration override {key!r} is not a CALIBRATION key: {sorted(cal)}")
            cal[key] = value
            cal["name"] += "+override"
    return cal

# --------------------------------------------------------------------------- geometry
# Fig. 1: H11 = H21 = 0.0425 m (outlet), H12 = H22 = 0.073 m (section),
# H31 = 0.299 m (vertical section), H32 = 0.399 m (total height), so the hopper is
# H32 - H31 = 0.100 m tall; this matches h_si = 13.9 cm from the outlet to the
# virtual apex (Sect. 2, Table 1 text). z = 0 is the outlet plane.
OUTLET_W = 0.0425           # Fig. 1 H11 = H21, also "square outlet b_si = 4.25 cm" (Sect. 2)
SECTION_W = 0.073           # Fig. 1 H12 = H22
H_VERTICAL = 0.299          # Fig. 1 H31
H_TOTAL = 0.399             # Fig. 1 H32
H_HOPPER = H_TOTAL - H_VERTICAL   # 0.100 m
HOPPERS = ("pyramid", "wedge")
# pyramid: all four walls converge 7.3 -> 4.25 cm (square outlet, as Table 1's text says);
# wedge: two walls converge, the other two stay vertical 7.3 cm apart (slot 4.25 x 7.3 cm).
HOPPER_DEFAULT = "pyramid"  # evidence in yade_scripts/README.md (h_bed, T_d vs paper)
WALL_BIN_DZ = 0.01          # facet strip height = wall-stress bin (m), Fig. 5
H_FILL_TOP = 0.80           # CHOICE: side walls extended to 0.8 m only to hold the fill cloud

# --------------------------------------------------------------------------- run control
DT_PAPER = 2.0e-5           # Sect. 2: "time step Delta t = 2e-5 s"
DT = 4.0e-5                 # CHOICE (time-step study): the measured trade, results/bench/dt-study (3,000
#                             spheres, dry and c* = 1, 3 seeds each, paired): 4e-5 s (0.81 of the
#                             P-wave bound) moves h_bed by < 1.1 mm and T_d by <= 0.03 s (3 %), the
#                             same outcome in every pair, at half the cost; results/dem keeps 2e-5
GRAVITY = 9.81
RECORD_DT = 0.01            # record period of h(t), s (DESIGN data contract)
OVERLAP_EVERY = 10          # the contact overlaps (meta.json overlap_rel_d63) every 10 record frames (0.1 s)
DELETE_BELOW = 0.06         # spheres deleted once 6 cm below the outlet plane (have left)
SURFACE_GRID = 5            # free surface: 5 x 5 columns over the section (see scene/measures.py)
SURFACE_GAP = D63_M         # ... a column's stack ends at the first vertical gap wider than this (m)
VTK_EVERY = 0.05            # silo.py --vtk: ParaView output period, simulated s (to see the silo)
SNAPSHOT_FRACTIONS = (0.25, 0.5, 0.75)   # snapshots.npz: at the opening, these discharged mass
#                             fractions and the end ...
SNAPSHOT_SLICE = 0.5 * D63_M  # ... of the spheres whose centre is within this of the plane y = 0 (m)
PROFILE_Z = (0.11, 0.14)    # vertical-velocity profile across x at these heights (m, times --scale),
PROFILE_BAND = 0.5 * D63_M  # ... spheres with |z - z_k| below this (all y), in PROFILE_BINS bins
PROFILE_BINS = 8            # ... of x over the section, averaged over PROFILE_FRAMES record frames
PROFILE_FRAMES = 5          # ... (5 x RECORD_DT = 0.05 s) from the first SNAPSHOT_FRACTIONS
STALL_T = 1.0               # blocked if no sphere left the silo (scene.measures.LeavingClock) for this long (s) ...
V_DEAD = 0.005              # ... and the rms speed of the spheres in the silo below this (m/s),
#                             i.e. their kinetic energy has died out ...
ARCH_MIN_CORE = 3           # ... then arched if at least this many sphere centres stand over the
#                             outlet's core (|x|, |y| < outlet/2 - d_max: no wall contact possible),
#                             else the silo emptied with a wall residue (scene.measures.arched)
T_MAX = 60.0                # default cap on simulated discharge time (s)
WALL_STRESS_WINDOW = (0.02, 0.12)  # s after opening: window of the Fig. 5 wall stress
WALL_STRESS_EVERY = 25      # ... sampled every this many steps (a PyRunner inside the loop)


def _check(name, value, lo, hi):
    """Raise ValueError naming `name` unless lo <= value <= hi."""
    if not (lo <= value <= hi):
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value}")


def mu_st(c_star):
    """Inter-particle static friction coefficient, Sect. 4: mu_st = 0.92 - 0.11 c*."""
    _check("c_star", c_star, 0.0, 1.0)
    return MU_ST_DRY - MU_ST_SLOPE * c_star


def phi_w_deg(c_star):
    """Wall friction angle (deg), Table 1, linear in c* (21 deg dry -> 18 deg wet)."""
    _check("c_star", c_star, 0.0, 1.0)
    return PHI_W_DRY_DEG + (PHI_W_WET_DEG - PHI_W_DRY_DEG) * c_star


def gamma_eff(c_star, calibration=None):
    """Surface tension handed to YADE (N/m): c* x force factor x gamma (Sect. 4 scaling)."""
    cal = CALIBRATION if calibration is None else calibration
    _check("c_star", c_star, 0.0, 1.0)
    return c_star * cal["bridge_force_factor"] * GAMMA


LAWS = ("hertz", "viscel", "hertz-adhesion", "scholtes", "viscel-cap")   # wet default: CALIBRATION["wet_law"]
VISCEL_LAWS = ("viscel", "viscel-cap")      # linear ViscElCapMat contact (tc, en from eq. 1-2)


def default_law(c_star):
    """'hertz' at c* = 0 (plain frictional Hertz-Mindlin: no capillary machinery at all),
    CALIBRATION["wet_law"] ('scholtes', YADE's liquid-bridge law) above."""
    return "hertz" if c_star == 0 else CALIBRATION["wet_law"]


def check_law(c_star, law):
    """Reject a law that cannot carry the requested c*."""
    if law not in LAWS:
        raise ValueError(f"law must be one of {LAWS}, got {law!r}")
    if law == "hertz" and c_star != 0:
        raise ValueError(f"law 'hertz' has no capillary bridge: c_star must be 0 with it, got {c_star}")


def resolve_law(c_star, law=None):
    """The contact law of a case: `law`, or default_law(c*) when None; checked (check_law)."""
    law = default_law(c_star) if law is None else law
    check_law(c_star, law)
    return law


def scholtes_parameters(c_star, calibration=None):
    """Scholtes law engine values at c* (Sect. 4 scaling): surfaceTension = c* K gamma (N/m) and
    capillaryPressure = c* K uc1 (Pa), uc1 = u* gamma / (d63 / 2), so u* = uc R / gamma, hence
    bridge shape, volume and rupture, do not depend on c*, and F(D; c*) = c* F(D; 1) at every
    separation D."""
    cal = CALIBRATION if calibration is None else calibration
    _check("c_star", c_star, 0.0, 1.0)
    scale = c_star * cal["bridge_force_factor"]
    uc1 = cal["u_star"] * GAMMA / (0.5 * D63_M)
    return {"surface_tension_N_m": scale * GAMMA, "capillary_pressure_Pa": scale * uc1,
            "u_star": cal["u_star"], "force_factor": cal["bridge_force_factor"]}


def tables_checksum():
    """sha256 of the capillary tables' SHA256SUMS (which tables a record used), or None."""
    import hashlib
    import os
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "capillary_tables", "SHA256SUMS")
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()[:16]
    except OSError:
        return None


def restitution(hc=HC):
    """Normal restitution of a linear dashpot with damping ratio Hc (eq. 2 mapping)."""
    return math.exp(-math.pi * hc / math.sqrt(1.0 - hc * hc))


def hertz_contact_time(d=D63_M, v=V_IMPACT, e_scale=1.0):
    """Hertz (eq. 1) collision duration (s) of two equal spheres of diameter d at speed v, Young's
    modulus E_P e_scale (it scales as e_scale^(-2/5))."""
    r_red = d / 4.0
    m_red = RHO_P * math.pi * d ** 3 / 12.0
    e_star = e_scale / (2.0 * (1.0 - NU_P ** 2) / E_P)
    return 2.868 * (m_red ** 2 / (r_red * e_star ** 2 * v)) ** 0.2


#: --e-scale: allowed stiffness scales (Young's modulus E_P x e_scale; 1 = the paper's 4 MPa)
E_SCALE_RANGE = (1.0 / 64.0, 1.0)


def dt_for(e_scale=1.0):
    """Default time step (s) at stiffness scale e_scale: DT times the ratio of the Hertz contact
    times, e_scale^(-2/5), shortened to a whole number of steps per RECORD_DT (the record's clock
    counts steps); DT exactly at 1."""
    return DT if e_scale == 1.0 else whole_steps(DT * e_scale ** -0.4)


def whole_steps(dt):
    """The longest time step (s) at most dt that makes RECORD_DT a whole number of steps."""
    return RECORD_DT / math.ceil(RECORD_DT / dt - 1e-9)


def steps_per_record(dt):
    """RECORD_DT / dt if it is a whole number (to 1e-6), else None: the record's clock advances
    a whole number of steps per frame, so any other dt would drift from the recorded t."""
    n = RECORD_DT / dt
    return round(n) if abs(n - round(n)) <= 1e-6 * n and round(n) >= 1 else None


def d_range():
    """(d_min, d_max) of the truncated Rosin-Rammler PSD (m)."""
    return tuple(D63_M * (-math.log(1.0 - q)) ** (1.0 / RR_N) for q in PSD_QUANTILES)


def dt_max(law, e_scale=1.0):
    """Stable time-step bound (s) for the contact stiffness of `law` at Young's modulus E_P e_scale.

    hertz: the P-wave time r_min sqrt(rho/E) of the smallest sphere (YADE's
    PWaveTimeStep, conservative for Hertz at small overlaps); viscel: tc/10
    (ten steps per collision).
    """
    if law not in VISCEL_LAWS:
        return 0.5 * d_range()[0] * math.sqrt(RHO_P / (E_P * e_scale))
    return hertz_contact_time(e_scale=e_scale) / 10.0


def sample_radii(n, seed, d63=D63_M, rr_n=RR_N):
    """n sphere radii (m) from the Rosin-Rammler PSD F(d) = 1 - exp(-(d/d63)^n), Sect. 2.

    Inverse-CDF sampling of quantiles uniform in PSD_QUANTILES; numpy Generator
    seeded with `seed`, so the same seed gives the same radii.
    """
    import numpy as np
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    q = np.random.default_rng(seed).uniform(*PSD_QUANTILES, size=n)
    return 0.5 * d63 * (-np.log1p(-q)) ** (1.0 / rr_n)


def inputs(c_star, law=None, fill_mu=FILL_MU, calibration=None, e_scale=1.0):
    """Every physical input that decides a run, as a JSON-able dict (for meta.json); e_scale: the
    stiffness scale (E_P and E_WALL times it; recorded only when it is not 1)."""
    law = resolve_law(c_star, law)
    cal = dict(CALIBRATION if calibration is None else calibration)
    out = {
        "cstar": c_star,
        "psd": {"kind": "Rosin-Rammler", "d63_m": D63_M, "n": RR_N,
                "quantiles": list(PSD_QUANTILES), "d_range_m": list(d_range())},
        "rho_kg_m3": RHO_P, "E_Pa": E_P * e_scale, "nu": NU_P, "E_wall_Pa": E_WALL * e_scale, "nu_wall": NU_WALL,
        "contact_law": law,
        "friction": {"mu_st": mu_st(c_star), "phi_w_deg": phi_w_deg(c_star),
                     "mu_dy": MU_DY, "mu_dy_used": False, "fill_mu": fill_mu},
        "gravity_m_s2": GRAVITY,
    }
    if law not in VISCEL_LAWS:
        out["contact_params"] = {"model": "Hertz-Mindlin eq. (1)", "betan": HC, "betas": HC, "Hc": HC}
    else:
        out["contact_params"] = {"model": "linear ViscEl (tc, en) from eq. (1)-(2)",
                                 "tc_s": hertz_contact_time(e_scale=e_scale), "en": restitution(), "et": restitution(),
                                 "v_impact_m_s": V_IMPACT, "Hc": HC}
    if c_star > 0 and law == "scholtes":
        out["capillary"] = {"model": ("YADE Scholtes liquid bridge: Law2_ScGeom_CapillaryPhys_Capillarity "
                                      "(constant suction, Laplace-Young tables) + Hertz-Mindlin; no wall bridges"),
                            "gamma_N_m": GAMMA, **scholtes_parameters(c_star, cal),
                            "tables": tables_checksum(), "calibration": cal}
    elif c_star > 0 and law == "viscel-cap":
        out["capillary"] = {"model": (f"YADE ViscElCapMat CapillarType={CAPILLARY_TYPE_CV}: constant-volume bridge, "
                                      "Willett/Lian rupture, no capillary force while spheres overlap; bridges "
                                      "switched on after a dry fill"),
                            "gamma_N_m": GAMMA, "gamma_eff_N_m": gamma_eff(c_star, cal), "Vb_m3": cal["Vb_m3"],
                            "theta_deg": cal["theta_deg"], "rupture_gap_d63_m": bridge_rupture_distance(
                                c_star, cal, r=D63_M / 2), "calibration": cal}
    elif c_star > 0:
        model = (f"YADE ViscElCapMat CapillarType={CAPILLARY_TYPE}" if law == "viscel" else
                 "Hertz-Mindlin adhesion F = 4 pi r~ gamma_eff on every contact (Ip2 gamma, includeAdhesion)")
        out["capillary"] = {"model": model,
                            "gamma_N_m": GAMMA, "gamma_eff_N_m": gamma_eff(c_star, cal),
                            "calibration": cal}
    else:
        out["capillary"] = None
    if e_scale != 1.0:                 # absent at 1: the records made before --e-scale stay valid
        out["e_scale"] = e_scale
    return out


# --------------------------------------------------------------------------- YADE builders
def materials(c_star, law=None, friction=None, calibration=None, e_scale=1.0):
    """(particle material, wall material), not yet added to O.materials.

    friction overrides the inter-particle coefficient (used during the fill);
    the wall material always has phi_w (Table 1). YADE's Ip2 functors take the
    smaller friction angle of the two materials, so sphere-wall contacts get phi_w.
    e_scale: Young's modulus E_P e_scale (Hertz laws), or the Hertz contact time at it (viscel laws).
    """
    from yade.wrapper import FrictMat, ViscElCapMat
    law = resolve_law(c_star, law)
    mu = mu_st(c_star) if friction is None else friction
    phi_w = math.radians(phi_w_deg(c_star))
    if law not in VISCEL_LAWS:          # adhesion/bridges live in the engines
        mat_p = FrictMat(young=E_P * e_scale, poisson=NU_P, density=RHO_P, frictionAngle=math.atan(mu), label="pea")
        mat_w = FrictMat(young=E_WALL * e_scale, poisson=NU_WALL, density=RHO_P, frictionAngle=phi_w, label="wall")
        return mat_p, mat_w
    cal = CALIBRATION if calibration is None else calibration
    common = dict(tc=hertz_contact_time(e_scale=e_scale), en=restitution(), et=restitution(), density=RHO_P)
    if law == "viscel-cap":             # dry materials: scene.laws.viscel_bridges_on wets the spheres after the fill
        return (ViscElCapMat(frictionAngle=math.atan(mu), label="pea", **common),
                ViscElCapMat(frictionAngle=phi_w, label="wall", **common))
    if c_star > 0:
        common.update(Capillar=True, CapillarType=CAPILLARY_TYPE, Vb=cal["Vb_m3"],
                      gamma=gamma_eff(c_star, cal), theta=cal["theta_deg"], dcap=cal["dcap"])
    mat_p = ViscElCapMat(frictionAngle=math.atan(mu), label="pea", **common)
    mat_w = ViscElCapMat(frictionAngle=phi_w, label="wall", **common)
    return mat_p, mat_w


def bridge_rupture_distance(c_star, calibration=None, r=None):
    """Willett's rupture distance (m) YADE uses for a bridge of volume Vb (0 if dry)."""
    cal = CALIBRATION if calibration is None else calibration
    if c_star == 0:
        return 0.0
    r = d_range()[1] / 2.0 if r is None else r
    v_star = cal["Vb_m3"] / r ** 3
    theta = math.radians(cal["theta_deg"])
    return (1 + 0.5 * theta) * (v_star ** (1 / 3) + 0.1 * v_star ** (2 / 3)) * r


def contact_engines(c_star, law=None, calibration=None, fill=False):
    """[collider, InteractionLoop] with labels 'collider' and 'contacts'.

    fill=True: the engines of the (shared) fill: hertz-adhesion without adhesion, so its
    fill is the dry one (the adhesion is switched on after the fill, FILL_BRIDGES).

    At c* > 0 the sphere bounding boxes are enlarged so a bridge stretched to its
    rupture distance keeps its interaction (DESIGN pitfalls).
    """
    from yade.wrapper import (InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Facet_Aabb, InteractionLoop,
                              Ig2_Sphere_Sphere_ScGeom, Ig2_Facet_Sphere_ScGeom,
                              Ip2_FrictMat_FrictMat_MindlinPhys, Law2_ScGeom_MindlinPhys_Mindlin,
                              Ip2_ViscElCapMat_ViscElCapMat_ViscElCapPhys, Law2_ScGeom_ViscElCapPhys_Basic)
    law = resolve_law(c_star, law)
    reach = bridge_rupture_distance(c_star, calibration) if law in VISCEL_LAWS else 0.0
    enlarge = 1.0 + 1.1 * reach / d_range()[0]
    collider = InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=enlarge), Bo1_Facet_Aabb()],
                                     label="collider")
    hertz = law in ("hertz", "hertz-adhesion", "scholtes")
    geoms = [Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom(hertzian=hertz)]
    if law == "scholtes":
        # MindlinCapillaryPhys from step 0, also in the fill (the capillary engine static_casts
        # every IPhys); neverErase=False while the capillary engine is absent (fill), True with it:
        # then the capillary law erases the pairs whose bridge broke (scene.laws.add_bridges)
        from yade.wrapper import Ip2_FrictMat_FrictMat_MindlinCapillaryPhys
        loop = InteractionLoop(geoms, [Ip2_FrictMat_FrictMat_MindlinCapillaryPhys(betan=HC, betas=HC)],
                               [Law2_ScGeom_MindlinPhys_Mindlin(neverErase=not fill)], label="contacts")
    elif hertz:
        adhesive = law == "hertz-adhesion" and c_star > 0 and not fill
        ip2 = Ip2_FrictMat_FrictMat_MindlinPhys(betan=HC, betas=HC,
                                                gamma=gamma_eff(c_star, calibration) if adhesive else 0.0)
        loop = InteractionLoop(geoms, [ip2], [Law2_ScGeom_MindlinPhys_Mindlin(includeAdhesion=adhesive)],
                               label="contacts")
    else:
        loop = InteractionLoop(geoms, [Ip2_ViscElCapMat_ViscElCapMat_ViscElCapPhys()],
                               [Law2_ScGeom_ViscElCapPhys_Basic()], label="contacts")
    return [collider, loop]
