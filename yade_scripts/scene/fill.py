"""The fill: built once per fill key and saved, loaded by every case (Scene); then bridges, friction and
damping of the case switched on and the bed re-settled (fill)."""
import gzip
import hashlib
import json
import os
import tempfile
import time

import numpy as np

import case_io
import params
from scene.files import EnvironmentProblem, check_space, os_problem, write_atomic, write_bytes_atomic
from scene.geometry import build_walls, lattice_positions
from scene.laws import add_bridges, restore_friction, set_damping, viscel_bridges_on, wall_bridges_on, wet_contacts
from scene.measures import free_surface_height, rms_speed, spheres_state


FILL_FORMAT = 1          # bump when what a saved fill holds changes (part of the fill key)


def fill_family(law):
    """The interaction-physics class a fill must be made under for `law` (DESIGN pitfalls: a
    saved scene carries its IPhys class). hertz and hertz-adhesion share the dry MindlinPhys
    fill (adhesion is switched on after it); viscel is c*-dependent (bridges during the fill)."""
    return {"hertz": "MindlinPhys", "hertz-adhesion": "MindlinPhys",
            "scholtes": "MindlinCapillaryPhys", "viscel-cap": "ViscElCapPhys-dry"}.get(law, law)


def fill_inputs(spec):
    """Everything that decides the settled bed before the lock opens (the fill key's content).

    c* enters only through the physics family (and for viscel, whose bridges act during
    the fill). The scene-physics version (case_io.PHYSICS_VERSION) is part of it, so a change of the
    physics makes a new fill: a stale fill cannot be picked up (stale detection by key)."""
    import yade.config
    g = spec.geometry
    family = fill_family(spec.law)
    out = {"format": FILL_FORMAT, "family": family, "n_particles": spec.n_particles, "seed": spec.seed,
           "dt_s": spec.dt_s, "hopper": g.hopper, "outlet_w_m": g.outlet_w_m,
           "psd": [params.D63_M, params.RR_N, list(params.PSD_QUANTILES)],
           "material": [params.RHO_P, params.E_P * spec.materials.e_scale, params.NU_P,
                        params.E_WALL * spec.materials.e_scale, params.NU_WALL, params.HC],
           "fill": [params.FILL_MU, params.FILL_NEWTON_DAMPING, params.FILL_V_SETTLED, params.FILL_T_MAX],
           "yade_version": yade.config.revision, "physics_version": case_io.PHYSICS_VERSION}
    if g.scale != 1.0:                    # absent: S = 1 (the fill keys made before --scale)
        out["scale"] = g.scale
    if family == "viscel":
        out["cstar"], out["calibration"] = spec.c_star, spec.bridges.cal
    return out


def fill_path(spec):
    """(path of the saved fill, its inputs): FILL_CACHE/<16-hex key>.bin.gz + .json beside it."""
    import hashlib
    inputs = fill_inputs(spec)
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]
    return os.path.join(spec.fill_cache, f"fill-{key}.bin.gz"), inputs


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


def build(spec):
    """The fill scene: walls, lock, the sphere cloud and the engines of the fill family.
    Returns the Python-side description a saved fill carries in its .json."""
    from yade import O, utils
    from yade.wrapper import ForceResetter, NewtonIntegrator
    O.reset()
    g, cal = spec.geometry, spec.bridges.cal
    mat_p, mat_w = params.materials(spec.c_star, spec.law, friction=spec.materials.fill_mu, calibration=cal,
                                    e_scale=spec.materials.e_scale)
    O.materials.append(mat_p)
    O.materials.append(mat_w)
    walls, lock_ids = build_walls(g.hopper, g.outlet_w_m, mat_w, g.scale)
    radii = params.sample_radii(spec.n_particles, spec.seed)
    pos = lattice_positions(radii, spec.seed, g.scale)
    sphere_ids = [O.bodies.append(utils.sphere(tuple(p), float(r), material=mat_p)) for p, r in zip(pos, radii)]
    collider, contacts = params.contact_engines(spec.c_star, spec.law, calibration=cal, fill=True)
    newton = NewtonIntegrator(gravity=(0, 0, -params.GRAVITY), damping=params.FILL_NEWTON_DAMPING, label="newton")
    O.engines = [ForceResetter(), collider, contacts, newton]
    O.dt = spec.dt_s
    return {"walls": [[fid, z0, z1, list(map(float, n)), area] for fid, z0, z1, n, area in walls],
            "lock_ids": lock_ids, "sphere_ids": sphere_ids}


class Scene:
    """The scene from its saved fill, with ids and handles the later phases need (no global
    state). The fill (first settling at FILL_MU) is made once per fill key and saved with
    YADE's own O.save; every case, including the one that made it, starts from O.load of it."""

    def __init__(self, spec):
        from yade import O
        self.spec = spec
        self.steps = 0
        self.run_wall = 0.0      # wall time spent inside O.run (engines, PyRunners included), s
        self.pyrunner_wall = 0.0  # ... of it in the scene's PyRunner calls (scene.laws.call_from_pyrunner), s
        path, inputs = fill_path(spec)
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
            e.ompThreads = spec.threads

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
        check_space(folder, FILL_BYTES_PER_SPHERE * self.spec.n_particles, "--fill-cache")
        info = build(self.spec)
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


def fill(scene):
    """From the saved fill: the case's bridges on (c* > 0), mu_st and phi_w restored on every contact,
    damping off, re-settle. Returns (h_bed, fill simulated time, re-settle simulated time), s and m."""
    spec, b, m, g = scene.spec, scene.spec.bridges, scene.spec.materials, scene.spec.geometry
    if b.after_fill == "adhesion":
        wet_contacts(scene.ip2, scene.law2, b.gamma_eff_N_m)
    elif b.after_fill == "scholtes":
        add_bridges(scene)
    elif b.after_fill == "viscel-cap":
        scene.menisci = viscel_bridges_on(scene.run, scene.mat_p, b.gamma_eff_N_m, b.Vb_m3, b.theta_deg, b.dcap)
    if b.wet_walls:                   # c* = 0 (or K = 0): no liquid, no wall bridge
        wall_bridges_on(scene)
    restore_friction(scene.mat_p, scene.sphere_ids, spec.c_star, scene.mat_w, m.mu_st, m.phi_w_deg)
    if m.betan is not None:
        set_damping(scene.ip2, m.betan)
    scene.newton.damping = 0.0            # no artificial damping from here on
    t_rest = settle(scene, params.FILL_V_SETTLED, params.RESETTLE_T_MIN, params.FILL_T_MAX, label="re-settle")
    pos, rad, _, _, _ = spheres_state(scene.sphere_ids)
    return (free_surface_height(pos, rad, hopper=g.hopper, outlet=g.outlet_w_m, scale=g.scale),
            scene.fill_sim_s, t_rest)
