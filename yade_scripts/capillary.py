"""YADE's Scholtès liquid-bridge law, made safe to use (right tables, checked menisci). Imports yade lazily.

The law is three engines' worth of YADE, used together from step 0:

    Ip2_FrictMat_FrictMat_MindlinCapillaryPhys  (in the InteractionLoop, from the first step:
                                                 the capillary engine static_casts every IPhys)
    Law2_ScGeom_MindlinPhys_Mindlin(neverErase=True)   (Hertz-Mindlin, eq. (1)-(2); the capillary
                                                 engine, not Mindlin, erases separated pairs)
    capillary_law(surface_tension, capillary_pressure)  (after the InteractionLoop)

What it does (read from Law2_ScGeom_CapillaryPhys_Capillarity.cpp, checked with two_spheres.py):
  * a bridge (meniscus) forms on a sphere-sphere pair when it first touches (gap <= 0); while the
    spheres overlap it pulls with its contact value (gap clipped to 0); apart it follows the
    constant-suction solution of the tables, F = F*(d/R2, u*) 2 pi gamma R2 with u* = uc R2/gamma,
    its volume shrinking with the gap, and it breaks (pair erased) past the tables' rupture gap;
  * the suction uc (``capillaryPressure``, Pa) is fixed for the whole scene: no volume
    conservation, so it breaks earlier than a constant-volume (Willett) bridge;
  * WALLS: no bridge on a facet or any non-sphere: a sphere-facet pair gets the Hertz force only
    and is erased as soon as it separates. Wall adhesion (phi_w(c*), wall residue) must be
    stood in for by other means (the lead decides: wall friction phi_w(c*) only, or a separate
    adhesive wall law); with this law the wall carries NO capillary force;
  * the tables are read from the current directory by name ``M(r=...)`` whenever the engine's
    postLoad runs: at construction with keyword arguments, at ``updateAttrs``, and at
    ``O.load``/``O.loadTmp``/``O.stringToScene`` of a scene holding the engine. Missing files: one
    warning, then zero force (a silently dry run). ``capillary_law``, ``reload_tables``,
    ``load_scene`` and ``tables_folder`` change into TABLES_DIR around those moments;
    ``check_menisci`` proves forces exist.

c* scaling (Sect. 4): ``law_parameters`` maps c* in [0, 1] and a force factor K to
surfaceTension = c* K gamma and capillaryPressure = c* K uc1, uc1 = u* gamma / R_ref; the engine
uses u* = capillaryPressure R2 / surfaceTension = uc1 R2 / gamma, so bridge shape, volume and
rupture do not depend on c*, and F(D; c*) = c* F(D; 1) at every gap D. At c* = 0 it returns
surfaceTension = K gamma and capillaryPressure = 0 (u* = 0/0 would be NaN in the engine); the
force is then 0, BUT measured (two spheres): a pair that separates at zero suction is never
erased (its meniscus flag is cleared while overlapping, so the erase branch is skipped), so with
neverErase=True separated pairs pile up. At c* = 0 run dry: dead=True and neverErase=False.

When to flip ``dead`` / ``neverErase``: during a dry fill, build the capillary engine with
dead=True and Mindlin with neverErase=False (otherwise every pair that ever touched stays as a
zero-force interaction); when the bridges switch on, set Mindlin's neverErase=True and the
capillary engine's dead=False in the same step, then call check_menisci after one step
(measured: dead during approach, then alive at c* = 0.5, K = 10: 6.928 mN = 5 x 1.3864 mN less
the Hertz force). Menisci form only on pairs that touch while the engine is alive.
"""
import math
import os

import capillary_tables  # pure numpy/scipy: the Laplace-Young solutions
import params  # GAMMA, the one source of physical parameters

HERE = os.path.dirname(os.path.abspath(__file__))

# the committed tables; $CAPILLARY_TABLES points elsewhere (e.g. tables of another grid)
TABLES_DIR = os.environ.get("CAPILLARY_TABLES") or os.path.join(HERE, "capillary_tables")
MAKE_TABLES = "python3 yade_scripts/capillary_tables.py generate --out yade_scripts/capillary_tables"
# Recommended dimensionless suction (NEW constant; should move to params.py): u* = 9.44 gives a
# contact bridge of 1.0e-9 m^3 between two d63 = 7.1 mm spheres (Laplace-Young, r = 1):
# F = 0.857 x 2 pi gamma R, rupture gap 0.338 mm (constant suction). See bridge_properties.
U_STAR_VB_1E9 = 9.44


def check_tables(tables_dir=TABLES_DIR):
    """Raise FileNotFoundError / ValueError naming the bad file unless all ten tables are intact."""
    if not os.path.isdir(tables_dir):
        raise FileNotFoundError(f"capillary tables folder {tables_dir!r} does not exist; make it with: {MAKE_TABLES}")
    problems = capillary_tables.check(tables_dir)
    missing = [p for p in problems if p.endswith("is missing") and "M(r=" in p]
    if missing:
        raise FileNotFoundError(f"capillary tables incomplete: {'; '.join(missing)}; make them with: {MAKE_TABLES}")
    if problems:
        raise ValueError(f"capillary tables unusable: {'; '.join(problems)}; regenerate with: {MAKE_TABLES}")
    return tables_dir


class _InFolder:
    """Context manager: chdir into a folder, restore the previous cwd on exit."""

    def __init__(self, folder):
        self.folder, self.old = folder, None

    def __enter__(self):
        self.old = os.getcwd()
        os.chdir(self.folder)
        return self

    def __exit__(self, *exc):
        os.chdir(self.old)
        return False


def _check_positive(name, value, allow_zero=False):
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {value}")


def capillary_law(surface_tension, capillary_pressure, tables_dir=TABLES_DIR, label="capillary",
                  dead=False, **kw):
    """Law2_ScGeom_CapillaryPhys_Capillarity with its tables really read (N/m, Pa).

    Checks the tables, constructs the engine inside tables_dir (construction with keyword
    arguments reads them) and restores the cwd. kw: other engine attributes."""
    _check_positive("surface_tension (N/m)", surface_tension)
    _check_positive("capillary_pressure (Pa)", capillary_pressure, allow_zero=True)
    for bad in ("surfaceTension", "capillaryPressure"):
        if bad in kw:
            raise ValueError(f"pass {bad} as the positional argument, not in kw")
    tables_dir = os.path.abspath(check_tables(tables_dir))
    from yade.wrapper import Law2_ScGeom_CapillaryPhys_Capillarity
    with _InFolder(tables_dir):
        return Law2_ScGeom_CapillaryPhys_Capillarity(surfaceTension=surface_tension,
                                                     capillaryPressure=capillary_pressure,
                                                     label=label, dead=dead, **kw)


def reload_tables(law, tables_dir=TABLES_DIR):
    """Re-read the tables into an existing engine (updateAttrs runs its postLoad)."""
    tables_dir = os.path.abspath(check_tables(tables_dir))
    with _InFolder(tables_dir):
        law.updateAttrs({"capillaryPressure": law.capillaryPressure})
    return law


def tables_folder(tables_dir=TABLES_DIR):
    """Context manager: the cwd is tables_dir (checked) inside it, so that a saved capillary engine loaded
    there (O.load, O.stringToScene) reads its tables; loaded elsewhere, its postLoad finds none and YADE
    warns that "all forces will be null"."""
    return _InFolder(os.path.abspath(check_tables(tables_dir)))


def load_scene(path, tables_dir=TABLES_DIR):
    """O.load(path) from inside tables_dir, so a saved capillary engine finds its tables."""
    from yade import O
    path = os.path.abspath(path)
    with tables_folder(tables_dir):
        O.load(path)


def find_law():
    """The scene's Law2_ScGeom_CapillaryPhys_Capillarity engine, or None."""
    from yade import O
    from yade.wrapper import Law2_ScGeom_CapillaryPhys_Capillarity
    found = [e for e in O.engines if isinstance(e, Law2_ScGeom_CapillaryPhys_Capillarity)]
    return found[0] if found else None


def check_menisci(law=None):
    """After a step: count sphere-sphere contacts, menisci and menisci with force; raise if dry.

    Raises TypeError if a real interaction's IPhys is not MindlinCapillaryPhys, RuntimeError if
    the law is alive with a positive suction, sphere pairs touch and no meniscus carries force
    (tables not read: the silently dry run). Returns the counts as a dict."""
    from yade import O
    from yade.wrapper import MindlinCapillaryPhys, Sphere
    law = find_law() if law is None else law
    counts = {"contacts": 0, "menisci": 0, "menisci_with_force": 0}
    for i in O.interactions:
        if not i.isReal:
            continue
        if not isinstance(i.phys, MindlinCapillaryPhys):
            raise TypeError(f"interaction ({i.id1}, {i.id2}) has IPhys {type(i.phys).__name__}, the capillary law "
                            "needs MindlinCapillaryPhys from step 0 (Ip2_FrictMat_FrictMat_MindlinCapillaryPhys)")
        if not (isinstance(O.bodies[i.id1].shape, Sphere) and isinstance(O.bodies[i.id2].shape, Sphere)):
            continue
        counts["contacts"] += i.geom.penetrationDepth > 0
        counts["menisci"] += bool(i.phys.meniscus)
        counts["menisci_with_force"] += bool(i.phys.meniscus) and i.phys.fCap.norm() > 0
    if law is None:
        raise RuntimeError("no Law2_ScGeom_CapillaryPhys_Capillarity in O.engines (bridges were requested)")
    if (not law.dead and law.capillaryPressure > 0 and counts["contacts"] > 0
            and counts["menisci_with_force"] == 0):
        raise RuntimeError(f"capillary law runs dry: {counts['contacts']} sphere contacts, {counts['menisci']} "
                           f"menisci, none with force (tables not read? build it with capillary_law(), load "
                           f"scenes with load_scene(), or check u* is within the tables' range)")
    return counts


# ----------------------------------------------------------------------------- numbers
def law_parameters(c_star, force_factor, u_star=U_STAR_VB_1E9, radius=params.D63_M / 2,
                   gamma=params.GAMMA):
    """{'surfaceTension', 'capillaryPressure'} for c* in [0, 1] and force factor K (N/m, Pa).

    surfaceTension = c* K gamma, capillaryPressure = c* K uc1 with uc1 = u* gamma / radius, so
    F(D; c*) = c* F(D; 1). c* = 0 gives (K gamma, 0): no bridge, no NaN suction."""
    if not 0.0 <= c_star <= 1.0:
        raise ValueError(f"c_star must be in [0, 1], got {c_star}")
    _check_positive("force_factor", force_factor)
    _check_positive("u_star", u_star)
    _check_positive("radius (m)", radius)
    uc1 = u_star * gamma / radius
    if c_star == 0.0:
        return {"surfaceTension": force_factor * gamma, "capillaryPressure": 0.0}
    return {"surfaceTension": c_star * force_factor * gamma, "capillaryPressure": c_star * force_factor * uc1}


def bridge_properties(u_star, radius=params.D63_M / 2, gamma=params.GAMMA, r=1.0):
    """Laplace-Young bridge at suction u* between spheres of radii radius/r and radius (m).

    Returns SI values: volume_contact_m3, force_contact_N, rupture_gap_m, delta1_contact_deg,
    suction_Pa (uc = u* gamma / radius)."""
    _check_positive("u_star", u_star)
    _check_positive("radius (m)", radius)
    branch = capillary_tables.stable_branch(r, u_star)
    b = capillary_tables.bridge_at_gap(r, u_star, 0.0, branch)
    return {"u_star": u_star, "volume_contact_m3": b["V"] * radius ** 3,
            "force_contact_N": b["F"] * 2 * math.pi * gamma * radius, "rupture_gap_m": branch[1] * radius,
            "delta1_contact_deg": b["delta1"], "suction_Pa": u_star * gamma / radius}


def suction_for_volume(volume, radius=params.D63_M / 2, r=1.0, gap=0.0):
    """u* whose bridge at surface gap `gap` (m) holds `volume` (m^3) between spheres of radii radius/r
    and radius (m): the suction of a constant-volume bridge. ValueError where no u* in the tables'
    range [1e-3, UC_MAX] holds it (at large gaps its suction turns negative)."""
    from scipy import optimize
    _check_positive("volume (m^3)", volume)
    v_star = volume / radius ** 3
    lo, hi = 1e-3, capillary_tables.UC_MAX[1.0]

    def f(u):
        b = capillary_tables.bridge_at_gap(r, u, gap / radius)
        return (0.0 if b is None else b["V"]) - v_star
    if not f(hi) < 0 < f(lo):
        raise ValueError(f"volume {volume} m^3 (V* = {v_star:.3g}) at gap {gap} m is outside the Laplace-Young "
                         f"bridges for u* in [{lo}, {hi}] at radius {radius} m")
    return optimize.brentq(f, lo, hi, xtol=1e-10)


def constant_volume_force(volume, radius, gap, gamma=params.GAMMA):
    """Laplace-Young force (N) of a bridge of fixed `volume` (m^3) between two spheres of radius
    `radius` (m) at surface gap `gap` (m): the reference for Willett's constant-volume bridge."""
    u = suction_for_volume(volume, radius, 1.0, gap)
    return capillary_tables.bridge_at_gap(1.0, u, gap / radius)["F"] * 2 * math.pi * gamma * radius
