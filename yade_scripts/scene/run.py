"""One case from options to files: build and fill, open the lock, the discharge loop and its stop rule,
the meta.json, main (the exit statuses)."""
import contextlib
import json
import math
import os
import sys
import time

import numpy as np

import params
from scene.files import EnvironmentProblem, check_space, csv_text, npz_bytes, write_bytes_atomic
from scene.fill import PROGRESS_WALL_S, Scene, fill
from scene.laws import call_from_pyrunner, vibration_on
from scene.measures import LeavingClock, Overlaps, Snapshots, WallStressSampler, arched, free_surface_height, rms_speed, \
    spheres_state, wall_stress_profile
from scene.options import parse_options
from scene.record import case_meta, prepare_out, release_lock, take_lock
from scene.spec import case_inputs, resolve


def add_vtk(rec):
    """YADE's VTKRecorder: spheres (radius, velocity, id) and the wall facets every
    rec.vtk_every_s simulated s into rec.vtk/silo-<iteration>.*.vtu (ParaView); rec: the spec's Record."""
    from yade import O
    from yade.wrapper import VTKRecorder
    os.makedirs(rec.vtk, exist_ok=True)
    O.engines = O.engines + [VTKRecorder(fileName=os.path.join(rec.vtk, "silo-"), label="vtk",
                                         recorders=["spheres", "velocity", "id", "facets"],
                                         iterPeriod=max(1, int(round(rec.vtk_every_s / O.dt))), initRun=True)]


VTK_BYTES_PER_SPHERE = 400      # a spheres .vtu frame (radius, velocity, id; ASCII-free XML): an upper bound


def check_vtk_room(rec, n_spheres, dt_chunk):
    """EnvironmentProblem (one line) unless the --vtk disk has room for the frames of the next dt_chunk s:
    VTK's own writer, on a full disk, prints an error per failed write and goes on."""
    frames = math.ceil(dt_chunk / rec.vtk_every_s) + 1
    sizes = [e.stat().st_size for e in os.scandir(rec.vtk) if e.name.endswith(".vtu")]
    per_frame = 2 * max(sizes) if sizes else VTK_BYTES_PER_SPHERE * n_spheres
    check_space(rec.vtk, frames * per_frame, "--vtk")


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


def discharge(scene, record=True, progress_every=PROGRESS_WALL_S, snapshots=None):
    """Open the lock at t = 0 and discharge. Returns (rows, outcome dict, wall-stress rows);
    snapshots (a Snapshots) is given every record frame and the last one.

    record=False (for the overhead benchmark) runs to t_max in one O.run call:
    no rows, no deletion, no stopping test, no wall stress.
    """
    from yade import O
    g, rec = scene.spec.geometry, scene.spec.record
    for fid in scene.lock_ids:
        O.bodies.erase(fid)
    if scene.spec.vibration.Gamma > 0:
        vibration_on(scene)
    if not record:
        scene.run(rec.t_max_s)
        return [], {"T_d_s": None, "blocked": False, "outcome": "no-record", "sim_end_s": rec.t_max_s}, []
    rows = []
    t, left = 0.0, LeavingClock(len(scene.sphere_ids))
    dt_rec = rec.record_dt_s
    w0, w1 = rec.wall_stress_window_s
    sampler = WallStressSampler(scene.walls, O.time, w0, w1)
    call_from_pyrunner(scene, sampler.NAME, sampler)
    stress = sampler.samples
    outcome, overlaps = None, Overlaps()
    wall_t0, run_wall0, py_wall0 = time.time(), scene.run_wall, scene.pyrunner_wall
    shown = wall_t0
    while True:
        pos, rad, mass, vel, ids = spheres_state(scene.sphere_ids)
        inside = pos[:, 2] > 0.0 if len(ids) else np.zeros(0, bool)
        n_in = int(np.sum(inside))
        rows.append((round(t, 6), free_surface_height(pos, rad, hopper=g.hopper, outlet=g.outlet_w_m, scale=g.scale),
                     float(np.sum(mass[inside])), n_in))
        if snapshots is not None:
            snapshots(t, 1.0 - rows[-1][2] / scene.mass_total, pos, rad, vel)
        gone = [i for i, p in zip(ids, pos) if p[2] < -params.DELETE_BELOW]
        for i in gone:
            O.bodies.erase(i)
        if gone:                              # fallen DELETE_BELOW under the outlet: erased
            scene.sphere_ids = [i for i in scene.sphere_ids if O.bodies[i] is not None]
        left.update(t, n_in, len(gone))
        if len(rows) % params.OVERLAP_EVERY == 1:
            overlaps.sample()
        if n_in == 0:
            outcome = {"T_d_s": round(t, 6), "blocked": False, "outcome": "empty", "n_left": 0}
            break
        if t - left.t_last_s >= rec.stall_t_s and rms_speed(vel[inside]) < params.V_DEAD:
            if arched(pos, rad, g.outlet_w_m, g.scale):
                outcome = {"T_d_s": None, "blocked": True, "outcome": "arched"}
            else:
                outcome = {"T_d_s": round(left.t_last_s, 6), "blocked": False, "outcome": "empty-with-residue"}
            outcome["n_left"] = n_in
            break
        if t >= rec.t_max_s - 1e-9:
            outcome = {"T_d_s": None, "blocked": False, "outcome": "t_max reached while flowing", "n_left": n_in}
            break
        if rec.vtk is not None:
            check_vtk_room(rec, len(scene.sphere_ids), dt_rec)
        scene.run(dt_rec)
        t = round(t + dt_rec, 9)
        if t > w1 and not sampler.runner.dead:
            sampler.runner.dead = True        # window over: the PyRunner costs nothing from here
        if time.time() - shown >= progress_every:
            shown = time.time()
            print(progress_line(t, rec.t_max_s, rows, scene.mass_total, shown - wall_t0), flush=True)
    outcome["sim_end_s"] = round(t, 6)
    outcome["overlap_rel_d63"] = overlaps.summary()
    outcome["t_last_crossed_s"], outcome["t_last_erased_s"] = round(left.t_crossed_s, 6), round(left.t_erased_s, 6)
    if snapshots is not None:
        snapshots.frame("end", t, 1.0 - rows[-1][2] / scene.mass_total, pos, rad, vel)
    wall = time.time() - wall_t0
    # the Python shares of the discharge's wall time: outside O.run (the record loop), and inside it
    # in the scene's PyRunners (wall bridges, vibration, wall stress)
    outcome["discharge_python_fraction"] = round(1.0 - (scene.run_wall - run_wall0) / wall, 4) if wall > 0 else None
    outcome["discharge_pyrunner_fraction"] = round((scene.pyrunner_wall - py_wall0) / wall, 4) if wall > 0 else None
    return rows, outcome, (wall_stress_profile(scene.walls, stress, g.scale) if stress else [])


def run_case(opts):
    """Build, fill, discharge and write one case (holding the folder's lock); returns the meta dict.
    The case is resolved from the options once, here (resolve); every phase reads that spec."""
    spec = resolve(opts)
    inputs = case_inputs(spec)
    made = not os.path.exists(opts.out)
    lock = take_lock(opts.out)
    try:
        return _run_locked(opts, spec, inputs)
    finally:
        release_lock(lock)
        if made:                                        # a failed run leaves no empty folder behind
            with contextlib.suppress(OSError):
                os.rmdir(opts.out)


def _run_locked(opts, spec, inputs):
    """run_case once the case folder's lock is held."""
    from yade import O
    done = prepare_out(opts, inputs)
    if done is not None:
        print(f"[silo] {opts.out}: complete with the same inputs, skipped", flush=True)
        return done
    wall0, cpu0 = time.time(), time.process_time()
    scene = Scene(spec)
    h_bed, t_fill, t_rest = fill(scene)
    cost = {"wall_fill": time.time() - wall0, "cpu_fill": time.process_time() - cpu0, "steps_fill": scene.steps}
    print(f"[silo] filled: h_bed={h_bed:.4f} m after {t_fill:.2f}+{t_rest:.2f} s simulated "
          f"({'fill made here' if scene.fill_made else 'saved fill loaded'}), {cost['wall_fill']:.0f} s wall",
          flush=True)
    if spec.record.vtk is not None:
        add_vtk(spec.record)
    snapshots = Snapshots(spec)
    rows, outcome, stress = discharge(scene, snapshots=snapshots)
    cost.update(wall=time.time() - wall0, cpu=time.process_time() - cpu0)
    files = {"record.csv": csv_text(("t_s", "h_m", "mass_in_silo_kg", "n_in_silo"), rows,
                                    ("%.4f", "%.6f", "%.6f", "%d")).encode(),
             "snapshots.npz": npz_bytes(snapshots.arrays())}
    if stress:
        files["wall_stress.csv"] = csv_text(("z_m", "sigma_n_Pa", "area_m2"), stress, ("%.4f", "%.3f", "%.6e")).encode()
    meta = case_meta(opts, spec, inputs, scene, snapshots, dict(outcome, h_bed_m=h_bed, fill_sim_s=t_fill + t_rest),
                     cost)
    files["meta.json"] = (json.dumps(meta, indent=1, sort_keys=False) + "\n").encode()
    check_space(opts.out, sum(map(len, files.values())), "--out")    # every file, before the first
    written = []
    for name, data in files.items():                                 # meta.json last
        written.append(os.path.join(opts.out, name))
        write_bytes_atomic(written[-1], data)
    left = rows[-1][3] if rows else 0
    print(f"[silo] done {meta['case']}: h_bed {h_bed:.4f} m, {outcome['outcome']}, T_d "
          f"{'%.2f s' % outcome['T_d_s'] if outcome['T_d_s'] is not None else 'none'}, {left} spheres left, "
          f"simulated {outcome['sim_end_s']:.2f} s, wall {cost['wall']:.0f} s; wrote {', '.join(written)}", flush=True)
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
