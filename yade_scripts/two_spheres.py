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
  hertz-adhesion  Ip2_FrictMat_FrictMat_MindlinPhys(gamma) + Mindlin(includeAdhesion=True).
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

LAWS = ("scholtes", "viscel", "viscel-cap", "hertz-adhesion", "wall")
DEFAULT_GAPS = (-2e-5, -5e-6, 0.0, 1e-5, 5e-5, 1e-4, 2e-4, 3e-4, 3.3e-4, 3.5e-4, 5e-4, 8e-4,
                1.0e-3, 1.2e-3)
APPROACH_GAP = -1e-7        # first contact that creates the bridges (m)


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
                   help="comma-separated gaps, m (write --gaps=-2e-5,0,... when the first is negative)")
    p.add_argument("--out", required=True, help="output JSON file")
    p.add_argument("--radius", type=float, default=params.D63_M / 2, help="sphere radius, m")
    p.add_argument("--u-star", type=float, default=capillary.U_STAR_VB_1E9,
                   help="Scholtès dimensionless suction uc R / gamma")
    p.add_argument("--vb", type=float, default=params.CALIBRATION["Vb_m3"], help="ViscElCap bridge volume, m^3")
    p.add_argument("--force-factor", type=float, default=1.0, help="multiplies gamma (and the suction)")
    p.add_argument("--tables-dir", default=capillary.TABLES_DIR, help="folder of the M(r=...) files")
    a = p.parse_args(argv)
    try:
        a.gaps = [float(x) for x in a.gaps.split(",") if x.strip()]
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
    if law == "wall":
        return _wall_scene(a, gamma)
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


def _wall_scene(a, gamma):
    """A fixed sphere at the vertical wall x = WALL_X (two facets) with the wall-bridge engine."""
    import wall_bridges
    from yade import O, utils
    from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Facet_Aabb, InteractionLoop,
                              Ig2_Facet_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys,
                              Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, PyRunner, FrictMat)
    mat = FrictMat(young=params.E_P, poisson=params.NU_P, density=params.RHO_P,
                   frictionAngle=math.atan(params.MU_ST_DRY))
    O.materials.append(mat)
    x, h = WALL_X, 0.02
    corners = [(x, -h, -h), (x, h, -h), (x, h, h), (x, -h, h)]
    for tri in ((corners[0], corners[1], corners[2]), (corners[0], corners[2], corners[3])):
        O.bodies.append(utils.facet(tri, fixed=True, material=mat))
    sid = O.bodies.append(utils.sphere((x - a.radius - APPROACH_GAP, 0, 0), a.radius, fixed=True, material=mat))
    lines = {"+x": [((x, -1.0), (x, 1.0))]}
    engine = wall_bridges.WallBridges([sid], lines, gamma, a.vb)
    sys.modules["__main__"].__dict__["_two_body_wall"] = engine
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
                 InteractionLoop([Ig2_Facet_Sphere_ScGeom(hertzian=True)],
                                 [Ip2_FrictMat_FrictMat_MindlinPhys(betan=params.HC, betas=params.HC)],
                                 [Law2_ScGeom_MindlinPhys_Mindlin()]),
                 PyRunner(iterPeriod=1, command="_two_body_wall()"), NewtonIntegrator(gravity=(0, 0, 0))]
    O.dt = params.DT_PAPER
    return engine


def _measure_wall(a, gaps):
    """Force on the sphere (x component; > 0 towards the wall) against its gap to the wall."""
    import wall_bridges
    from yade import O
    engine = _scene("wall", a)
    O.step()
    O.step()
    sid = len(O.bodies) - 1
    gamma = a.force_factor * params.GAMMA
    points = []
    for g in gaps:
        O.bodies[sid].state.pos = (WALL_X - a.radius - g, 0, 0)
        O.step()
        O.step()
        fx = O.forces.f(sid)[0]
        analytic = float(wall_bridges.sphere_plane_force(g, a.radius, a.vb, gamma))
        ruptured = g >= float(wall_bridges.rupture_gap(a.radius, a.vb))
        points.append({"gap_m": g, "fx_N": fx, "f_attr_N": fx, "bridges": engine.count(),
                       "analytic_N": 0.0 if ruptured else analytic})
    return {"law": "wall", "points": points, "vb_m3": a.vb, "gamma_N_m": gamma, "theta_deg": 0.0,
            "rupture_gap_m": float(wall_bridges.rupture_gap(a.radius, a.vb)),
            "contact_force_plane_N": float(wall_bridges.sphere_plane_force(0.0, a.radius, a.vb, gamma)),
            "sign": "fx_N is the x force on the sphere (> 0: towards the wall, attraction)"}


def _measure(law, a, gaps):
    from yade import O
    if law == "wall":
        return _measure_wall(a, gaps)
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
