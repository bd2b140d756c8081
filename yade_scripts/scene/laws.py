"""The contact laws a case switches on after its fill: liquid bridges (Scholtes, constant volume,
adhesion, sphere-wall), friction and damping restored, vibration. YADE PyRunner commands are
evaluated in __main__: the objects they call are put there, timed (`call_from_pyrunner`)."""
import math
import sys
import time

import params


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


def viscel_bridges_on(run, mat, gamma_eff, Vb, theta_deg, dcap):
    """Wet the spheres of a viscel-cap scene after its dry fill: the particle material `mat` gets the
    constant-volume bridge (CapillarType, Vb m^3, gamma_eff = c* K gamma N/m, theta_deg, dcap N s/m)
    and every interaction is dropped, so the collider rebuilds them at the next step (run(O.dt))
    through the Ip2 functor (which never updates an existing contact) with bridges. The wall
    material stays dry (wall bridges: --walls). Returns the counts {contacts, bridges}."""
    from yade import O
    mat.Capillar, mat.CapillarType = True, params.CAPILLARY_TYPE_CV
    mat.Vb, mat.gamma, mat.theta, mat.dcap = Vb, gamma_eff, theta_deg, dcap
    O.interactions.clear()
    run(O.dt)
    wet = sum(1 for i in O.interactions if i.isReal and getattr(i.phys, "Capillar", False))
    if wet == 0:
        raise RuntimeError("viscel-cap: no interaction carries a bridge after the switch-on")
    print(f"[bridges] viscel-cap on: {wet} capillary interactions", flush=True)
    return {"contacts": sum(1 for i in O.interactions if i.isReal), "bridges": wet}


WALL_BRIDGES = "_silo_wall_bridges"       # names in __main__ that the PyRunners call
VIBRATION = "_silo_vibration"


def call_from_pyrunner(scene, name, obj):
    """Put obj() in __main__ as `name` (YADE evaluates PyRunner commands there), timed: each call
    adds its wall time (s) to scene.pyrunner_wall, the Python part of the time spent inside O.run."""
    def timed():
        w0 = time.perf_counter()
        try:
            obj()
        finally:
            scene.pyrunner_wall += time.perf_counter() - w0
    sys.modules["__main__"].__dict__[name] = timed


def _before_newton(runner):
    """Insert a PyRunner right before the NewtonIntegrator (forces added there act this step)."""
    from yade import O
    engines = list(O.engines)
    at = next(k for k, e in enumerate(engines) if e.label == "newton")
    O.engines = engines[:at] + [runner] + engines[at:]


def wall_bridges_on(scene):
    """Sphere-wall bridges (--walls wet): a wall_bridges.WallBridges called every K steps
    (--wall-bridge-every K; K > 1 holds each force as a permanent force between calls)."""
    import wall_bridges
    from yade import O
    from yade.wrapper import PyRunner
    g, b = scene.spec.geometry, scene.spec.bridges
    k = b.wall_bridge_every
    lines = wall_bridges.wall_polylines(g.hopper, g.outlet_m, g.section_w_m, g.h_hopper_m, g.h_fill_top_m)
    engine = wall_bridges.WallBridges(scene.sphere_ids, lines, b.gamma_eff_N_m, b.Vb_m3, math.radians(b.theta_deg),
                                      every=k)
    call_from_pyrunner(scene, WALL_BRIDGES, engine)
    if k == 1:
        runner = PyRunner(iterPeriod=1, command=f"{WALL_BRIDGES}()", label="wall_bridges")
    else:                             # initRun: the first call at the step it is inserted, then every K
        runner = PyRunner(iterPeriod=k, initRun=True, command=f"{WALL_BRIDGES}()", label="wall_bridges")
    _before_newton(runner)
    scene.wall_bridges = engine
    scene.run(O.dt)
    print(f"[bridges] wall bridges on: {engine.count()} sphere-wall bridges", flush=True)


def vibration_on(scene):
    """--vib-gamma > 0: modulated gravity from now (the opening) on, every step."""
    import wall_bridges
    from yade import O
    from yade.wrapper import PyRunner
    v = scene.spec.vibration
    vib = wall_bridges.GravityModulation(scene.newton, params.GRAVITY, v.Gamma, v.freq_Hz, O.time)
    call_from_pyrunner(scene, VIBRATION, vib)
    _before_newton(PyRunner(iterPeriod=1, command=f"{VIBRATION}()", label="vibration"))
    print(f"[silo] vibration on: Gamma {v.Gamma:g} at {v.freq_Hz:g} Hz "
          f"(amplitude {1e3 * vib.amplitude_m():.3f} mm)", flush=True)


def add_bridges(scene):
    """bridges_on for the silo scene (its engine handles refreshed)."""
    from yade import O
    _, scene.menisci = bridges_on(scene.spec.c_star, scene.spec.bridges.cal, scene.spec.threads)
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
