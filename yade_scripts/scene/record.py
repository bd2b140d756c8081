"""The case folder: one writer (lock), skip a complete record with the same inputs or replace it
(--force), provenance (git commit, scene scripts' sha256)."""
import contextlib
import fcntl
import json
import os
import socket

import case_io
import params
from scene import HERE, REPO
from scene.files import os_problem
from scene.options import options_in_effect

OUTPUT_FILES = ("meta.json", "record.csv", "wall_stress.csv", "snapshots.npz")   # every file a run writes (meta last)


def git_commit():
    """HEAD commit of the repository (case_io.git_commit); None if unknown."""
    return case_io.git_commit(REPO)


def scripts_sha256():
    """sha256 of the scene's files as run (case_io.SCENE_SCRIPTS; provenance beside the git commit)."""
    return case_io.scripts_sha256(case_io.SCENE_SCRIPTS, HERE)


def input_differences(old, new, prefix=""):
    """'key: old -> new' for every leaf where two inputs dicts differ (JSON-normalised)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            out += input_differences(old.get(key, "<absent>"), new.get(key, "<absent>"), f"{prefix}{key}.")
        return out
    return [] if old == new else [f"{prefix[:-1]}: {old!r} (record) -> {new!r} (this run)"]


def existing_case(out):
    """(meta, complete) of the case folder `out`: meta None when there is no readable meta.json."""
    try:
        with open(os.path.join(out, "meta.json")) as f:
            meta = json.load(f)
    except (OSError, ValueError):
        return None, False
    return meta, meta.get("status") == "complete"


LOCK_NAME = ".silo.lock"


def take_lock(out):
    """One writer per case folder: an flock on out/.silo.lock holding "pid host" of this run,
    taken before any work. ValueError naming the holder when another live run holds it; the
    lock file of a run that died (no flock on it) is taken over with a message. Returns the
    handle release_lock takes."""
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as err:
        raise os_problem(err, out, "--out") from None
    path = os.path.join(out, LOCK_NAME)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise os_problem(err, path, "--out") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 200).decode(errors="replace").split()
            os.close(fd)
            raise ValueError(f"--out {out} is being written by another run (pid {' on '.join(holder) or '?'}, "
                             f"lock {path}): wait for it to end, or give another --out") from None
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:                                # else the holder removed it meanwhile: lock the new one
            break
        os.close(fd)
    old = os.read(fd, 200).decode(errors="replace").split()
    if old:
        print(f"[silo] {path}: stale lock of pid {' on '.join(old)} (that run is no longer running) "
              "taken over", flush=True)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()} {socket.gethostname()}\n".encode(), 0)
    return fd, path


def release_lock(lock):
    """Remove the lock file taken by take_lock and release it."""
    fd, path = lock
    with contextlib.suppress(OSError):
        os.remove(path)
    os.close(fd)


def prepare_out(opts, inputs):
    """Decide what to do with the case folder before any work (no file touched on refusal).

    Returns the meta of a complete record made by the same inputs (skip), else None after
    removing every file of an earlier run. A complete record made by other inputs is
    replaced only with --force; without it: ValueError naming the differing inputs.
    """
    meta, complete = existing_case(opts.out)
    new = json.loads(json.dumps(inputs))
    if complete and case_io.same_inputs(meta.get("inputs"), new) and not opts.force:
        return meta                                     # (a reworded provenance sentence is not an input)
    if complete and not opts.force:
        diff = input_differences(case_io.without_prose(meta.get("inputs", {})), case_io.without_prose(new))
        raise ValueError(f"--out {opts.out} holds a complete record made with other inputs ("
                         + "; ".join(diff[:6]) + (f"; and {len(diff) - 6} more" if len(diff) > 6 else "")
                         + "): nothing was touched; give --force to replace it, or another --out")
    try:
        os.makedirs(opts.out, exist_ok=True)
        for name in os.listdir(opts.out):               # meta.json first: from here on not complete
            if name in OUTPUT_FILES or name.endswith(".tmp"):
                os.remove(os.path.join(opts.out, name))
    except OSError as err:
        raise os_problem(err, opts.out, "--out") from None
    return None


def case_meta(opts, spec, inputs, scene, snapshots, outcome, cost):
    """meta.json of a finished case: its inputs, its case_spec as resolved, every outcome (outcome: the
    discharge's, with h_bed_m and fill_sim_s), the costs (cost: wall and CPU s of the run and of its fill,
    steps of the fill), the scene's engines and bridges, provenance."""
    import yade.config
    from yade import O
    wall, wall_fill = cost["wall"], cost["wall_fill"]
    h_bed, fill_sim = outcome.pop("h_bed_m"), outcome.pop("fill_sim_s")
    meta = {
        "case": os.path.basename(os.path.normpath(opts.out)),
        "inputs": inputs,
        # flat copies of the contract's keys (the same values as in inputs)
        "cstar": spec.c_star, "n_particles": spec.n_particles, "seed": spec.seed, "dt_s": spec.dt_s,
        "hopper": spec.geometry.hopper, "contact_law": spec.law, "calibration": inputs["capillary"] and
        inputs["capillary"]["calibration"]["name"],
        "h_bed_m": round(h_bed, 6), **outcome,
        "mass_total_kg": scene.mass_total,
        "fill_sim_s": round(fill_sim, 4),
        "fill_file": os.path.basename(scene.fill_file), "fill_made_here": scene.fill_made,
        "fill_saved_wall_s": scene.fill_wall_s, "fill_saved_cpu_s": scene.fill_cpu_s,
        "wall_s": round(wall, 2), "fill_wall_s": round(wall_fill, 2),
        # CPU time of this process (s): the cost measure that a loaded machine does not inflate
        "cpu_s": round(cost["cpu"], 2), "fill_cpu_s": round(cost["cpu_fill"], 2),
        "particle_steps_per_s": round(scene.steps / wall) if wall > 0 else None,
        "discharge_particle_steps_per_s": (round((scene.steps - cost["steps_fill"]) / (wall - wall_fill))
                                           if wall > wall_fill else None),
        "engines": [type(e).__name__ for e in O.engines],
        "iphys": sorted({type(i.phys).__name__ for i in O.interactions if i.isReal}),
        "menisci": getattr(scene, "menisci", None),
        **({"wall_bridges_counts": {"formed": scene.wall_bridges.formed, "ruptured": scene.wall_bridges.ruptured,
                                    "standing_at_end": scene.wall_bridges.count()}}
           if getattr(scene, "wall_bridges", None) else {}),
        "snapshots": {"file": "snapshots.npz", "frames": [f[0] for f in snapshots.frames],
                      "slice_half_m": params.SNAPSHOT_SLICE, "profile_z_m": [float(z) for z in snapshots.z]},
        "threads": spec.threads, "yade_version": yade.config.revision,
        "git_commit": git_commit(), "scripts_sha256": scripts_sha256(),
        "physics_version": case_io.PHYSICS_VERSION,
        "options": options_in_effect(opts),
        "case_spec": spec.as_json(),
        "wall_stress_window_s": list(spec.record.wall_stress_window_s),
        "status": "complete",
    }
    rec = spec.record
    if rec.vtk is not None:
        meta["vtk"] = {"folder": rec.vtk, "every_s": rec.vtk_every_s,
                       "files": len([f for f in os.listdir(rec.vtk) if f.endswith(".vtu")])}
    return meta
