"""Two fixed spheres: the normal force of YADE's bridge laws against the gap (the bridge model's
check against the analytic force).

Run:  yade -n -x yade_scripts/two_spheres.py --law scholtes [viscel hertz-adhesion] \
          --gaps=-2e-5,0,1e-4,... --out file.json [--u-star 9.44] [--vb 1e-9] [--radius 3.55e-3]

Two spheres of radius R (default d63/2 = 3.55 mm, params.D63_M), gamma = params.GAMMA, E, nu of
the peas, are held fixed; the upper one is put at each gap (m, surface to surface; negative =
overlap) in ascending order after a first approach to overlap (-1e-7 m), since the Scholtès and
ViscElCap bridges form on first contact. At each gap two steps are run and the z force on the
upper sphere is recorded (fz < 0: attraction). The collider and contact laws are the silo's
(params.contact_engines at c* = 1, the options' force factor and Vb). Laws:
  scholtes        Ip2_FrictMat_FrictMat_MindlinCapillaryPhys + Mindlin(neverErase=True)
                  + capillary.capillary_law at suction u* (uc = u* gamma / R); the JSON adds the
                  force the tables give (YADE's interpolation re-done in Python) and the direct
                  Laplace-Young force at that gap;
  viscel          ViscElCapMat, CapillarType "Willett_numeric", bridge volume Vb, theta 0;
  viscel-cap      the same (silo.py's constant-volume law; its name in the JSON);
  wall            one sphere beside a vertical wall facet (Hertz-Mindlin contact) with silo.py's wall
                  bridge (wall_bridges.WallBridges, Vb, theta 0); the JSON adds the analytic force
                  (wall_bridges.sphere_plane_force) and the rupture gap (wall_bridges.rupture_gap);
  hertz-adhesion  Ip2_FrictMat_FrictMat_MindlinPhys(gamma) + Mindlin(includeAdhesion=True);
  wall-viscel     YADE's own sphere-facet bridge: the sphere and the wall facet ViscElCapMat
                  (Capillar, "Willett_numeric", Vb, gamma), the silo's viscel-cap contact engines, no
                  Python engine. YADE gives the pair R = the sphere's radius (ViscoelasticCapillarPM.cpp:
                  R is a plain C++ member set when the bridge forms, not a Python attribute; sCrit is
                  recomputed from it every step) and no capillary force while the sphere overlaps;
  wall-viscel-corrected  the same, and when the bridge forms its Vb, gamma, theta (the writable
                  attributes of ViscElCapPhys) are rewritten to the values that bring YADE's
                  equal-sphere form nearest the sphere-plane force with the same rupture gap
                  (viscel_wall_correction);
  wall-sphere     the wall as a fixed ViscElCap sphere of radius WALL_SPHERE_R = 1 km (mass 0, as a
                  facet's): YADE's harmonic R = 2 r Rw / (r + Rw) is then 2r, the Derjaguin radius.
  wall-pass       the "wall" scene with the sphere moved at a constant normal speed v (--wall-speed)
                  from PASS_START_GAP onto the wall to an overlap delta (--wall-overlap) and back out
                  to PASS_END_GAP, one gap per step at the silo's dt (params.DT), with the engine called
                  every K steps (--every K1,K2,...; K > 1 holds each force as a permanent force
                  between calls, silo.py's --wall-bridge-every) and the contact starting at every
                  phase 0 .. K-1 of the calls: per (v, K) the formation and rupture gaps, their lag
                  in steps, the impulse of the pull against K = 1 at the same phase, the force
                  history of phase 0;
The wall laws first visit FORMATION_GAPS (never touched: no bridge may exist), then touch
(APPROACH_GAP), then the gaps; f_bridge_N is the bridge's pull towards the wall (the total x force
minus the contact's own normal force while overlapping). --gaps wall-dense: WALL_DENSE_GAPS, contact
to past both rupture gaps in 0.5 um steps there. With "wall" and a native wall law, the JSON's
"wall_comparison" gives per native law the largest deviation from the Python engine's force (gaps
> 0 and <= 0 apart) and the gaps where each bridge formed and broke.
Output: one JSON with, per law, the inputs and a list of points {gap_m, fz_N, f_attr_N, ...}.
Bad options: exit 2 with a one-line message.
"""
import argparse
import json
import math
import os
import sys
import time

# under `yade -x` __file__ is /usr/bin/yade and argv[0] the script (as in silo.py)
_SELF = __file__ if __file__.endswith(".py") else sys.argv[0]
HERE = os.path.dirname(os.path.abspath(_SELF))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
import params  # noqa: E402
import capillary  # noqa: E402
import capillary_tables  # noqa: E402

WALL_NATIVE = ("wall-viscel", "wall-viscel-corrected", "wall-sphere")
WALL_LAWS = ("wall",) + WALL_NATIVE
LAWS = ("scholtes", "viscel", "viscel-cap", "hertz-adhesion") + WALL_LAWS + ("wall-pass",)
PASS_START_GAP = 2e-4       # wall-pass: the gap the sphere starts at (m), moving towards the wall
PASS_END_GAP = 1.3e-3       # wall-pass: the gap it is moved out to (m), past the rupture gap (1.014 mm)
HISTORY_NEAR, HISTORY_EVERY = 40, 20     # wall-pass --history thin: steps kept near the events, stride elsewhere
DEFAULT_GAPS = (-2e-5, -5e-6, 0.0, 1e-5, 5e-5, 1e-4, 2e-4, 3e-4, 3.3e-4, 3.5e-4, 5e-4, 8e-4,
                1.0e-3, 1.2e-3)
APPROACH_GAP = -1e-7        # first contact that creates the bridges (m)
FORMATION_GAPS = (5e-4, 1e-5, 1e-9)     # visited before the first contact: no bridge may form (m)
WALL_DENSE_GAPS = tuple(sorted(set(
    [-2e-5, -5e-6, -1e-6, 0.0, 1e-7, 1e-6, 5e-6, 1e-5, 2e-5, 5e-5, 7.5e-5]
    + [round(k * 5e-5, 12) for k in range(2, 21)]                       # 0.1 .. 1.0 mm
    + [round(1.0e-3 + k * 5e-7, 12) for k in range(1, 81)]              # 1.0005 .. 1.04 mm: both rupture gaps
    + [1.05e-3, 1.1e-3])))
WALL_SPHERE_R = 1.0e3       # wall-sphere: radius of the sphere that stands for the plane (m)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"two_spheres.py: error: {message}", file=sys.stderr)
        sys.exit(2)


def _fail(message):
    print(f"two_spheres.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def parse(argv):
    p = _Parser(description=__doc__.split("\n")[0])
    p.add_argument("--law", nargs="+", required=True, help=f"one or more of {LAWS}")
    p.add_argument("--gaps", default=",".join(f"{g:g}" for g in DEFAULT_GAPS),
                   help="comma-separated gaps, m (write --gaps=-2e-5,0,... when the first is negative), "
                        "or wall-dense")
    p.add_argument("--out", required=True, help="output JSON file")
    p.add_argument("--radius", type=float, default=params.D63_M / 2, help="sphere radius, m")
    p.add_argument("--u-star", type=float, default=capillary.U_STAR_VB_1E9,
                   help="Scholtès dimensionless suction uc R / gamma")
    p.add_argument("--vb", type=float, default=params.CALIBRATION["Vb_m3"], help="ViscElCap bridge volume, m^3")
    p.add_argument("--force-factor", type=float, default=1.0, help="multiplies gamma (and the suction)")
    p.add_argument("--tables-dir", default=capillary.TABLES_DIR, help="folder of the M(r=...) files")
    p.add_argument("--every", default="1,5,10,25", help="wall-pass: steps K between the engine's calls, "
                   "comma-separated integers in [1, 100] (1 is always run: the reference)")
    p.add_argument("--wall-speed", default="0.01,0.1", help="wall-pass: normal speeds v of the sphere, m/s, "
                   "comma-separated, in (0, 10]")
    p.add_argument("--wall-overlap", type=float, default=1e-5, help="wall-pass: overlap delta at the turn, m")
    p.add_argument("--history", choices=("thin", "full"), default="thin", help="wall-pass: the phase-0 force "
                   "histories at every step (full), or every step within HISTORY_NEAR steps of K = 1's formation "
                   "and rupture and every HISTORY_EVERY-th step elsewhere (thin, the default)")
    a = p.parse_args(argv)
    try:
        a.every = sorted({1} | {int(x) for x in a.every.split(",") if x.strip()})
        a.wall_speed = [float(x) for x in a.wall_speed.split(",") if x.strip()]
    except ValueError:
        _fail(f"--every must be comma-separated integers and --wall-speed numbers, got {a.every!r}, {a.wall_speed!r}")
    if not all(1 <= k <= 100 for k in a.every):
        _fail(f"--every must be in [1, 100], got {a.every}")
    if not a.wall_speed or not all(0 < v <= 10 for v in a.wall_speed):
        _fail(f"--wall-speed must be in (0, 10] m/s, got {a.wall_speed}")
    if not 0 < a.wall_overlap <= 0.05 * a.radius:
        _fail(f"--wall-overlap must be in (0, {0.05 * a.radius:.3g}] m, got {a.wall_overlap}")
    try:
        a.gaps = list(WALL_DENSE_GAPS) if a.gaps == "wall-dense" else \
            [float(x) for x in a.gaps.split(",") if x.strip()]
    except ValueError:
        _fail(f"--gaps must be comma-separated numbers (m), got {a.gaps!r}")
    if not a.gaps:
        _fail("--gaps must list at least one gap (m)")
    for law in a.law:
        if law not in LAWS:
            _fail(f"--law must be in {LAWS}, got {law!r}")
    if not 1e-4 <= a.radius <= 0.1:
        _fail(f"--radius must be in [1e-4, 0.1] m, got {a.radius}")
    for g in a.gaps:
        if not -0.05 * a.radius <= g <= 2 * a.radius:
            _fail(f"--gaps must be in [{-0.05 * a.radius:.3g}, {2 * a.radius:.3g}] m (-5 % .. 200 % of R), got {g}")
    if not 0 < a.u_star <= capillary_tables.UC_MAX[1.0]:
        _fail(f"--u-star must be in (0, {capillary_tables.UC_MAX[1.0]}], got {a.u_star}")
    if not 0 < a.vb <= 0.1 * a.radius ** 3:
        _fail(f"--vb must be in (0, {0.1 * a.radius ** 3:.3g}] m^3, got {a.vb}")
    if not 0 < a.force_factor <= 1e4:
        _fail(f"--force-factor must be in (0, 1e4], got {a.force_factor}")
    return a


def _scene(law, a):
    """Reset O and build the two spheres and engines of `law`; returns the capillary engine or None."""
    from yade import O, utils
    from yade.wrapper import ForceResetter, NewtonIntegrator, FrictMat, ViscElCapMat
    O.reset()
    gamma = a.force_factor * params.GAMMA
    cap = None
    if law in WALL_LAWS:
        return _wall_scene(a, gamma, law)
    # the silo's own collider and contact laws (params.contact_engines) at c* = 1 with the force
    # factor and Vb of the options, so gamma_eff = force factor x gamma
    cal = params.calibration_with(bridge_force_factor=a.force_factor, Vb_m3=a.vb)
    collider, loop = params.contact_engines(1.0, law, calibration=cal)
    if law in ("viscel", "viscel-cap"):
        mat = ViscElCapMat(tc=params.hertz_contact_time(), en=params.restitution(), et=params.restitution(),
                           density=params.RHO_P, frictionAngle=math.atan(params.MU_ST_DRY), Capillar=True,
                           CapillarType="Willett_numeric", Vb=a.vb, gamma=gamma, theta=0.0, dcap=0.0)
    else:
        mat = FrictMat(young=params.E_P, poisson=params.NU_P, density=params.RHO_P,
                       frictionAngle=math.atan(params.MU_ST_DRY))
        if law == "scholtes":
            lp = capillary.law_parameters(1.0, a.force_factor, a.u_star, a.radius)
            cap = capillary.capillary_law(lp["surfaceTension"], lp["capillaryPressure"], tables_dir=a.tables_dir)
    O.materials.append(mat)
    O.bodies.append(utils.sphere((0, 0, 0), a.radius, fixed=True, material=mat))
    O.bodies.append(utils.sphere((0, 0, 2 * a.radius + APPROACH_GAP), a.radius, fixed=True, material=mat))
    O.engines = [ForceResetter(), collider, loop] + \
                ([cap] if cap is not None else []) + [NewtonIntegrator(gravity=(0, 0, 0))]
    O.dt = params.DT_PAPER
    return cap


WALL_X = 0.05               # the wall facet of the "wall" geometry: the plane x = WALL_X (m)
#: where the native wall laws put the sphere on the wall (y, z), m: inside one facet, 10 mm from every
#: facet edge (on an edge the sphere bridges to both facets); the "wall" law keeps (0, 0), its record
WALL_SPOT = {"wall": (0.0, 0.0), "on-edge": (0.0, 0.0)}
WALL_SPOT_NATIVE = (0.01, -0.005)


def viscel_wall_correction(radius, vb, gamma, theta=0.0, n=400):
    """The per-interaction (Vb', gamma' N/m, theta' rad) that bring YADE's equal-sphere Willett bridge
    (R = radius, m) nearest the sphere-plane bridge of wall_bridges (R_eff = 2 radius, Vb m^3, gamma,
    theta) with the same rupture gap: theta' from Willett's eq. (15) at each Vb', gamma' the best scale,
    Vb' the smallest largest deviation over [0, S_c). Returns (Vb', gamma', theta', that deviation)."""
    import numpy as np
    import wall_bridges
    s_c = float(wall_bridges.rupture_gap(radius, vb, theta))
    # gaps from 1 nm (Willett's fit with theta' != 0 changes its small-gap limit) to S_c
    s = np.unique(np.concatenate([np.geomspace(1e-9, s_c, 200), np.linspace(0.0, s_c, 400)[1:]])) * (1 - 1e-6)
    f_plane = wall_bridges.sphere_plane_force(s, radius, vb, gamma, theta)

    def fit(vb2):
        v = vb2 / radius ** 3
        th2 = 2.0 * (s_c / ((v ** (1 / 3) + 0.1 * v ** (2 / 3)) * radius) - 1.0)
        with np.errstate(invalid="ignore", over="ignore"):
            ln = np.log(wall_bridges.willett_force(s, radius, vb2, 1.0, th2) / f_plane)
        if not np.all(np.isfinite(ln)):
            return np.inf, vb2, np.nan, th2
        return float(np.expm1(0.5 * (ln.max() - ln.min()))), vb2, float(np.exp(-0.5 * (ln.max() + ln.min()))), th2

    coarse = min((fit(v) for v in np.geomspace(vb / 50, 2 * vb, n)), key=lambda r: r[0])
    fine = min((fit(v) for v in np.geomspace(coarse[1] / 1.05, coarse[1] * 1.05, n)), key=lambda r: r[0])
    dev, vb2, g_scale, th2 = fine
    return vb2, g_scale, th2, dev


def _wall_materials(kind, gamma, vb):
    """(sphere material, wall material) of a wall law: FrictMat for the Python engine ("wall"), the
    viscel-cap law's ViscElCapMat with the bridge on both (YADE's Ip2 demands equal Vb, gamma, theta)."""
    from yade.wrapper import FrictMat, ViscElCapMat
    if kind == "wall":
        mat = FrictMat(young=params.E_P, poisson=params.NU_P, density=params.RHO_P,
                       frictionAngle=math.atan(params.MU_ST_DRY))
        return mat, mat
    mat = ViscElCapMat(tc=params.hertz_contact_time(), en=params.restitution(), et=params.restitution(),
                       density=params.RHO_P, frictionAngle=math.atan(params.MU_ST_DRY), Capillar=True,
                       CapillarType=params.CAPILLARY_TYPE_CV, Vb=vb, gamma=gamma, theta=0.0, dcap=0.0)
    return mat, mat


def _wall_scene(a, gamma, kind="wall", spot=None, gap=APPROACH_GAP, every=1):
    """A fixed sphere at the vertical wall x = WALL_X, its centre at (y, z) = spot: two facets and the
    wall-bridge engine ("wall", called every `every` steps as silo.py's --wall-bridge-every), two
    ViscElCap facets (wall-viscel*) or one ViscElCap sphere of radius WALL_SPHERE_R (wall-sphere);
    the sphere starts at `gap`. Returns the Python engine or None."""
    import wall_bridges
    from yade import O, utils
    from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Facet_Aabb, InteractionLoop,
                              Ig2_Facet_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys,
                              Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, PyRunner)
    O.reset()
    mat_s, mat_w = _wall_materials(kind, gamma, a.vb)
    O.materials.append(mat_s)
    y, z = spot if spot is not None else WALL_SPOT.get(kind, WALL_SPOT_NATIVE)
    x, h = WALL_X, 0.02
    if kind == "wall-sphere":
        wid = O.bodies.append(utils.sphere((x + WALL_SPHERE_R, y, z), WALL_SPHERE_R, fixed=True, material=mat_w))
        O.bodies[wid].state.mass = 0.0          # as a facet's: YADE's ViscEl Ip2 then takes the sphere's mass twice
    else:
        corners = [(x, -h, -h), (x, h, -h), (x, h, h), (x, -h, h)]
        for tri in ((corners[0], corners[1], corners[2]), (corners[0], corners[2], corners[3])):
            O.bodies.append(utils.facet(tri, fixed=True, material=mat_w))
    sid = O.bodies.append(utils.sphere((x - a.radius - gap, y, z), a.radius, fixed=True, material=mat_s))
    O.dt = params.DT_PAPER
    if kind != "wall":
        cal = params.calibration_with(bridge_force_factor=a.force_factor, Vb_m3=a.vb)
        collider, loop = params.contact_engines(1.0, "viscel-cap", calibration=cal)   # the silo's VW engines
        O.engines = [ForceResetter(), collider, loop, NewtonIntegrator(gravity=(0, 0, 0))]
        return None
    lines = {"+x": [((x, -1.0), (x, 1.0))]}
    engine = wall_bridges.WallBridges([sid], lines, gamma, a.vb, every=every)
    sys.modules["__main__"].__dict__["_two_body_wall"] = engine
    runner = (PyRunner(iterPeriod=1, command="_two_body_wall()") if every == 1 else
              PyRunner(iterPeriod=every, initRun=True, command="_two_body_wall()"))    # as scene.laws does
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
                 InteractionLoop([Ig2_Facet_Sphere_ScGeom(hertzian=True)],
                                 [Ip2_FrictMat_FrictMat_MindlinPhys(betan=params.HC, betas=params.HC)],
                                 [Law2_ScGeom_MindlinPhys_Mindlin()]),
                 runner, NewtonIntegrator(gravity=(0, 0, 0))]
    return engine


def _wall_state(engine, sid, gap):
    """The sphere's forces now: total x force, the bridge's pull (the contacts' own force taken out
    while overlapping), the bridges standing and, native, their sCrit and R-dependent values."""
    from yade import O
    fx = O.forces.f(sid)[0]
    contact, bridged, s_crit = 0.0, 0, []
    for i in O.interactions.withBody(sid):
        if not i.isReal:
            continue
        sign = 1.0 if i.id2 == sid else -1.0       # Mindlin's and ViscEl's Law2 give id2 +normalForce + shear
        contact += sign * (i.phys.normalForce[0] + i.phys.shearForce[0])
        if engine is None and getattr(i.phys, "liqBridgeCreated", False):
            bridged += 1
            s_crit.append(i.phys.sCrit)
    pt = {"gap_m": gap, "fx_N": fx, "f_attr_N": fx,
          "f_bridge_N": fx - contact if gap <= 0 else fx,
          "bridges": engine.count() if engine is not None else bridged}
    if engine is None:
        pt["sCrit_m"] = s_crit
    return pt


def _place(sid, radius, gap):
    """Put the sphere at surface gap `gap` (m) from the wall x = WALL_X, keeping its y and z."""
    from yade import O
    p = O.bodies[sid].state.pos
    O.bodies[sid].state.pos = (WALL_X - radius - gap, p[1], p[2])


def _measure_wall(a, gaps, kind="wall"):
    """Force on the sphere (x component; > 0 towards the wall) against its gap to the wall: first
    FORMATION_GAPS (never touched), then a touch, then the gaps in ascending order (two steps each)."""
    import wall_bridges
    from yade import O
    gamma = a.force_factor * params.GAMMA
    engine = _scene(kind, a)
    sid = len(O.bodies) - 1
    formation = []
    for g in FORMATION_GAPS:
        _place(sid, a.radius, g)
        O.step()
        O.step()
        formation.append(_wall_state(engine, sid, g))
    _place(sid, a.radius, APPROACH_GAP)
    O.step()
    O.step()
    touch = _wall_state(engine, sid, APPROACH_GAP)
    correction = None
    if kind == "wall-viscel-corrected":
        vb2, g2, th2, dev = viscel_wall_correction(a.radius, a.vb, gamma)
        correction = {"Vb_m3": vb2, "gamma_N_m": g2, "theta_rad": th2, "predicted_max_deviation": dev}
        for i in O.interactions.withBody(sid):
            if i.isReal and i.phys.liqBridgeCreated:
                i.phys.Vb, i.phys.gamma, i.phys.theta = vb2, g2, th2
    points = []
    for g in gaps:
        _place(sid, a.radius, g)
        O.step()
        O.step()
        pt = _wall_state(engine, sid, g)
        ruptured = g >= float(wall_bridges.rupture_gap(a.radius, a.vb))
        pt["analytic_N"] = 0.0 if ruptured else float(wall_bridges.sphere_plane_force(g, a.radius, a.vb, gamma))
        pt["willett_R_N"] = float(wall_bridges.willett_force(g, a.radius, a.vb, gamma))   # YADE's form, R = r
        points.append(pt)
    out = {"law": kind, "points": points, "formation": formation, "touch": touch, "vb_m3": a.vb,
           "gamma_N_m": gamma, "theta_deg": 0.0, "rupture_gap_m": float(wall_bridges.rupture_gap(a.radius, a.vb)),
           "contact_force_plane_N": float(wall_bridges.sphere_plane_force(0.0, a.radius, a.vb, gamma)),
           "sign": "fx_N is the x force on the sphere (> 0: towards the wall, attraction)"}
    if correction is not None:
        out["correction"] = correction
    if kind in ("wall-viscel", "wall-viscel-corrected"):
        out["on_edge"] = _on_edge(a, kind)
    return out


def _on_edge(a, kind, gap=1e-4):
    """The native bridge of a sphere touching the wall on the diagonal shared by its two facets, then
    pulled to `gap`: the bridges it has and their pull (the Python engine's plane has one)."""
    from yade import O
    _wall_scene(a, a.force_factor * params.GAMMA, kind, spot=WALL_SPOT["on-edge"])
    sid = len(O.bodies) - 1
    O.step()
    O.step()
    O.bodies[sid].state.pos = (WALL_X - a.radius - gap, 0.0, 0.0)
    O.step()
    O.step()
    return _wall_state(None, sid, gap)


def wall_comparison(laws, radius):
    """Per native wall law against the Python engine ("wall") at the same gaps: the largest relative
    deviation of the bridge's pull at gaps > 0 where either bridge stands and at gaps <= 0, and the
    gaps where each formed and broke ((last gap bridged, first gap not) of the ascending gaps), and the
    range of gaps where only the native bridge stands."""
    ref = {p["gap_m"]: p for p in laws["wall"]["points"]}

    def rupture(points):
        on = [p["gap_m"] for p in points if p["bridges"] > 0]
        off = [p["gap_m"] for p in points if p["bridges"] == 0 and on and p["gap_m"] > max(on)]
        return (max(on) if on else None, min(off) if off else None)

    def formed(info):
        return {"before_touch": [p["bridges"] for p in info["formation"]], "at_touch": info["touch"]["bridges"]}

    out = {"python": {"rupture_m": rupture(laws["wall"]["points"]), "formation": formed(laws["wall"])}}
    for law in WALL_NATIVE:
        if law not in laws:
            continue
        sep, ovl, native_only = [], [], []
        for p in laws[law]["points"]:
            q = ref.get(p["gap_m"])
            if q is None or (p["bridges"] == 0 and q["bridges"] == 0):
                continue
            if q["bridges"] == 0:                    # only the native bridge stands: it breaks later
                native_only.append(p["gap_m"])
                continue
            dev = (p["f_bridge_N"] - q["f_bridge_N"]) / q["f_bridge_N"]
            (sep if p["gap_m"] > 0 else ovl).append((abs(dev), dev, p["gap_m"]))
        worst = max(sep) if sep else (None, None, None)
        worst_o = max(ovl) if ovl else (None, None, None)
        out[law] = {"max_abs_deviation_gap_gt_0": worst[0], "deviation_there": worst[1], "at_gap_m": worst[2],
                    "max_abs_deviation_gap_le_0": worst_o[0], "at_gap_le_0_m": worst_o[2],
                    "native_only_gaps_m": [min(native_only), max(native_only)] if native_only else None,
                    "rupture_m": rupture(laws[law]["points"]), "formation": formed(laws[law]),
                    "within_5pct": bool(sep and ovl and not native_only and worst[0] <= 0.05 and worst_o[0] <= 0.05)}
    out["note"] = ("deviation = (native - python) / python of the bridge's pull where the Python bridge stands; "
                   "native_only_gaps_m: the range of gaps where only the native bridge stands (it breaks later); "
                   "rupture_m = (last gap bridged, first gap not)")
    return out


def _pass_gaps(v, dt, delta, phase):
    """The gaps (m) of one pass, one per step: from PASS_START_GAP + phase v dt onto the wall at speed v
    (m/s) to the overlap -delta, then out at v to PASS_END_GAP."""
    import numpy as np
    step = v * dt
    n_in = int(math.ceil((PASS_START_GAP + phase * step + delta) / step))
    g_in = PASS_START_GAP + phase * step - step * np.arange(n_in + 1)
    g_in[-1] = -delta
    g_out = -delta + step * np.arange(1, int(math.ceil((PASS_END_GAP + delta) / step)) + 1)
    return np.concatenate([g_in, g_out])


def _one_pass(a, every, v, phase):
    """One wall pass (see _pass_gaps) with the engine every `every` steps: per step the gap (m), the
    bridge's pull towards the wall (N; the contact's own normal force taken out while overlapping), the
    bridges standing."""
    from yade import O
    gamma = a.force_factor * params.GAMMA
    engine = _wall_scene(a, gamma, "wall", gap=PASS_START_GAP, every=every)
    O.dt = params.DT
    sid = len(O.bodies) - 1
    gaps, pull, standing = _pass_gaps(v, O.dt, a.wall_overlap, phase), [], []
    for g in gaps:
        _place(sid, a.radius, float(g))
        O.step()
        pt = _wall_state(engine, sid, float(g))
        pull.append(pt["f_bridge_N"])
        standing.append(pt["bridges"])
    return gaps, pull, standing


def _pass_events(gaps, pull, standing, dt):
    """Formation (first step bridged) and rupture (first step unbridged after it) of one pass: their steps
    and gaps (m), the gap of the last bridged step, and the impulse of the pull (N s)."""
    on = [n for n, b in enumerate(standing) if b > 0]
    if not on:
        return {"formed": False, "impulse_N_s": 0.0}
    form, last = on[0], on[-1]
    return {"formed": True, "formation_step": form, "formation_gap_m": float(gaps[form]),
            "rupture_step": last + 1, "rupture_gap_m": float(gaps[last + 1]) if last + 1 < len(gaps) else None,
            "last_bridged_gap_m": float(gaps[last]), "impulse_N_s": float(sum(pull) * dt)}


def _measure_wall_pass(a):
    """wall-pass: per speed and K, the events of every phase against K = 1 at the same phase, and the
    phase-0 force history of each K (gap m, pull N)."""
    out = {"law": "wall-pass", "dt_s": params.DT, "overlap_m": a.wall_overlap, "start_gap_m": PASS_START_GAP,
           "end_gap_m": PASS_END_GAP, "every": a.every, "speeds_m_s": a.wall_speed,
           "rupture_gap_m": float(__import__("wall_bridges").rupture_gap(a.radius, a.vb)),
           "contact_force_plane_N": float(__import__("wall_bridges").sphere_plane_force(
               0.0, a.radius, a.vb, a.force_factor * params.GAMMA)), "runs": {}}
    k_max = max(a.every)
    for v in a.wall_speed:
        ref = {}
        for phase in range(k_max):
            gaps, pull, standing = _one_pass(a, 1, v, phase)
            ref[phase] = (_pass_events(gaps, pull, standing, params.DT), pull)
            if phase == 0:
                history = {1: {"gap_m": [float(g) for g in gaps], "pull_N": pull}}
        per_k = {}
        for k in a.every:
            phases = []
            for phase in range(k):
                if k == 1:
                    ev, pull = ref[phase]
                else:
                    gaps, pull, standing = _one_pass(a, k, v, phase)
                    ev = _pass_events(gaps, pull, standing, params.DT)
                    if phase == 0:
                        history[k] = {"gap_m": [float(g) for g in gaps], "pull_N": pull}
                e1, p1 = ref[phase]
                ev = dict(ev, phase=phase)
                if ev["formed"]:
                    ev["formation_lag_steps"] = ev["formation_step"] - e1["formation_step"]
                    ev["rupture_lag_steps"] = ev["rupture_step"] - e1["rupture_step"]
                ev["impulse_rel_dev"] = ev["impulse_N_s"] / e1["impulse_N_s"] - 1.0
                ev["max_abs_pull_dev_N"] = max(abs(x - y) for x, y in zip(pull, p1))
                phases.append(ev)
            formed = [e for e in phases if e["formed"]]
            per_k[k] = {
                "phases": phases, "formed_in": f"{len(formed)} of {len(phases)} phases",
                "formation_lag_steps_max": max((e["formation_lag_steps"] for e in formed), default=None),
                "rupture_lag_steps_max": max((e["rupture_lag_steps"] for e in formed), default=None),
                "rupture_gap_m_range": ([min(e["last_bridged_gap_m"] for e in formed),
                                         max(e["last_bridged_gap_m"] for e in formed)] if formed else None),
                "impulse_rel_dev_range": [min(e["impulse_rel_dev"] for e in phases),
                                          max(e["impulse_rel_dev"] for e in phases)],
                "max_abs_pull_dev_N": max(e["max_abs_pull_dev_N"] for e in phases)}
            print(f"wall-pass v {v:g} m/s, K {k}: formed in {per_k[k]['formed_in']}, lags (steps) formation "
                  f"<= {per_k[k]['formation_lag_steps_max']}, rupture <= {per_k[k]['rupture_lag_steps_max']}, "
                  f"impulse {100 * per_k[k]['impulse_rel_dev_range'][0]:+.2f} .. "
                  f"{100 * per_k[k]['impulse_rel_dev_range'][1]:+.2f} %", flush=True)
        if a.history == "thin":
            e1 = ref[0][0]
            keep = [n for n in range(len(history[1]["gap_m"]))
                    if n % HISTORY_EVERY == 0 or min(abs(n - e1["formation_step"]), abs(n - e1["rupture_step"])) <= HISTORY_NEAR]
            history = {k: {"step": keep, **{c: [h[c][n] for n in keep] for c in ("gap_m", "pull_N")}}
                       for k, h in history.items()}
        out["runs"][repr(v)] = {"per_k": per_k, "history_phase0": history, "history": a.history,
                                "steps_in_overlap": int(math.ceil(2 * a.wall_overlap / (v * params.DT)))}
    return out


def _measure(law, a, gaps):
    from yade import O
    if law == "wall-pass":
        return _measure_wall_pass(a)
    if law in WALL_LAWS:
        return _measure_wall(a, gaps, law)
    cap = _scene(law, a)
    O.step()
    O.step()
    checked = capillary.check_menisci(cap) if cap is not None else None
    points = []
    tab = None
    if cap is not None:
        tab = capillary_tables.YadeTable(os.path.join(a.tables_dir, capillary_tables.table_name(1.0)))
        u_eff = cap.capillaryPressure * a.radius / cap.surfaceTension   # u* the engine sees
        branch = capillary_tables.stable_branch(1.0, u_eff)
    for g in gaps:
        O.bodies[1].state.pos = (0, 0, 2 * a.radius + g)
        O.step()
        O.step()
        real = O.interactions.has(0, 1) and O.interactions[0, 1].isReal
        fz = O.forces.f(1)[2]
        pt = {"gap_m": g, "fz_N": fz, "f_attr_N": -fz, "interaction": bool(real)}
        if real and law == "scholtes":
            ph = O.interactions[0, 1].phys
            pt.update(meniscus=bool(ph.meniscus), f_cap_N=ph.fCap.norm(), v_meniscus_m3=ph.vMeniscus,
                      delta1_deg=ph.Delta1, f_hertz_N=ph.normalForce.norm())
        if cap is not None:
            pt["table_force_N"] = tab.force(a.radius, a.radius, g, cap.capillaryPressure, cap.surfaceTension)
            ly = capillary_tables.bridge_at_gap(1.0, u_eff, max(g, 0.0) / a.radius, branch)
            pt["ly_force_N"] = 0.0 if ly is None else ly["F"] * 2 * math.pi * cap.surfaceTension * a.radius
            pt["ly_volume_m3"] = None if ly is None else ly["V"] * a.radius ** 3
        points.append(pt)
    info = {"law": law, "points": points}
    if law == "scholtes":
        info.update(u_star=a.u_star, surface_tension_N_m=cap.surfaceTension, capillary_pressure_Pa=cap.capillaryPressure,
                    rupture_gap_ly_m=branch[1] * a.radius, menisci_after_approach=checked,
                    bridge=capillary.bridge_properties(a.u_star, a.radius, cap.surfaceTension),
                    tables_dir=os.path.relpath(os.path.abspath(a.tables_dir), os.path.dirname(HERE)))
    elif law in ("viscel", "viscel-cap"):
        info.update(capillar_type="Willett_numeric", vb_m3=a.vb, gamma_N_m=a.force_factor * params.GAMMA, theta_deg=0.0)
    else:
        info.update(gamma_N_m=a.force_factor * params.GAMMA,
                    expected_contact_force_N=2 * math.pi * a.radius * a.force_factor * params.GAMMA)
    return info


def main(argv):
    a = parse(argv)
    if "scholtes" in a.law:
        try:
            capillary.check_tables(a.tables_dir)
        except (FileNotFoundError, ValueError) as err:
            _fail(str(err))
    gaps = sorted(a.gaps)
    t0 = time.time()
    out = {"script": "yade_scripts/two_spheres.py", "argv": list(argv), "radius_m": a.radius,
           "gamma_N_m": params.GAMMA, "force_factor": a.force_factor, "E_Pa": params.E_P, "nu": params.NU_P,
           "approach_gap_m": APPROACH_GAP, "gaps_m": gaps,
           "sign": "fz_N is the z force on the upper sphere (< 0 attraction); f_attr_N = -fz_N",
           "laws": {law: _measure(law, a, gaps) for law in a.law}}
    if "wall" in a.law and set(a.law) & set(WALL_NATIVE):
        out["wall_comparison"] = wall_comparison(out["laws"], a.radius)
    import yade.config
    out["yade_version"] = yade.config.version
    out["wall_s"] = round(time.time() - t0, 2)
    folder = os.path.dirname(os.path.abspath(a.out))
    os.makedirs(folder, exist_ok=True)
    tmp = a.out + ".part"
    with open(tmp, "w") as fh:
        json.dump(out, fh, indent=1)
    os.replace(tmp, a.out)
    print(f"wrote {a.out}: {len(gaps)} gaps x {len(a.law)} laws in {out['wall_s']} s")


main(sys.argv[1:])
