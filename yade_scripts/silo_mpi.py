"""The (scaled) Fig. 1 silo's discharge through YADE's MPI domain decomposition (yade.mpy).

Usage (SI units; as root add OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1):
  1. once per size, one process: the fill (silo.py's own Scene) and its re-settle, saved:
       yade -n -j1 -x yade_scripts/silo_mpi.py --scale 2 --particles 24000 --prepare
  2. the discharge, R ranks (rank 0 = mpy's master: the walls only; R-1 workers: the spheres):
       mpiexec --oversubscribe -n 3 yade -n -j1 -x yade_scripts/silo_mpi.py --scale 2 \\
           --particles 24000 --steps 2000 [--json out.json]
     without mpiexec the same script runs the same scene in one process (plain O.run).

The scene is silo.py's (the package scene/): scene.fill.Scene (the saved fill of the fill key, made if missing) and
scene.fill.fill (friction restored, re-settled, damping off), saved once as ready-<fill key>.bin.gz
beside the fill; c* = 0, dry Hertz-Mindlin (--law hertz). Rank 0 loads it, opens the lock,
and mpy splits the spheres over the workers by its orthogonal recursive bisection
(mpy.DOMAIN_DECOMPOSITION); facets stay on the master (subdomain 0); --realloc N lets mpy
re-balance the workers every N collider runs (median filter). The run is --steps steps in
chunks of --chunk steps; after each chunk every rank counts its own spheres, and spheres
DELETE_BELOW under the outlet plane are erased collectively (mpy.bodyErase, the parallel
O.bodies.erase), as silo.py does every RECORD_DT. Printed (and written to --json): wall time
per step, particle-steps/s, CPU time per rank, the mass that crossed the outlet plane against
time, its steady rate (least squares over t >= --t-rate) per outlet area, and Beverloo x
Rose-Tanaka (beverloo.py's constants) for the scaled silo; and the check that no sphere was
lost or duplicated (owned + erased = particles).
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

_SELF = __file__ if __file__.endswith(".py") else sys.argv[0]
HERE = os.path.dirname(os.path.abspath(_SELF))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
import beverloo  # noqa: E402  (the folder is put on the path just above)
import case_io  # noqa: E402
import params  # noqa: E402
from scene.files import write_atomic  # noqa: E402
from scene.fill import Scene, fill, fill_path  # noqa: E402
from scene.options import OPTIONS, _HelpFormatter, validate  # noqa: E402
from scene.spec import resolve  # noqa: E402

PASSED = ("cstar", "particles", "seed", "dt", "hopper", "outlet", "scale", "fill_cache")   # silo.OPTIONS used here
LAWS = ("hertz", "scholtes")     # dry Hertz-Mindlin (c* = 0), or the Scholtes bridges (c* > 0): a trial under mpy


def parse_options(argv):
    """Options (silo.py's OPTIONS for the scene, plus the run's), validated by silo.validate."""
    p = argparse.ArgumentParser(prog="yade -n -x yade_scripts/silo_mpi.py", description=__doc__,
                                formatter_class=_HelpFormatter)
    table = {name: (kind, default, text) for name, kind, default, text in OPTIONS}
    for name in PASSED:
        kind, default, text = table[name]
        p.add_argument("--" + name.replace("_", "-"), type=kind, default=default, help=text)
    p.add_argument("--law", default="hertz", help=f"contact law, one of {LAWS}")
    p.add_argument("--steps", type=int, default=1000, help="time steps after the lock opens")
    p.add_argument("--chunk", type=int, default=500, help="steps between counts/deletions (500 = RECORD_DT at 2e-5 s)")
    p.add_argument("--t-rate", type=float, default=0.1, help="the steady rate is fitted from this time (s) on")
    p.add_argument("--realloc", type=int, default=0, help="mpy.REALLOCATE_FREQUENCY: re-balance every N collider "
                                                          "runs (0: never)")
    p.add_argument("--prepare", action="store_true", help="make the ready scene (fill + re-settle) and exit")
    p.add_argument("--json", default=None, help="write the summary here (rank 0)")
    opts = p.parse_args(argv)
    for name, kind, default, _ in OPTIONS:          # the scene's other options at silo's defaults
        if not hasattr(opts, name):
            setattr(opts, name, default)
    if opts.law not in LAWS:
        raise ValueError(f"--law must be one of {LAWS}, got {opts.law!r}")
    opts.out = None
    validate(opts, out=False)
    opts.fill_cache = os.path.abspath(opts.fill_cache)
    opts.json = opts.json and os.path.abspath(opts.json)
    params._check("--steps", opts.steps, 1, 10 ** 7)
    params._check("--chunk", opts.chunk, 1, 10 ** 6)
    params._check("--t-rate", opts.t_rate, 0.0, 100.0)
    params._check("--realloc", opts.realloc, 0, 1000)
    return opts


def ready_path(opts):
    """(ready scene path, its .json): beside the fill, keyed by the fill key."""
    fill, _ = fill_path(resolve(opts))
    base = os.path.join(os.path.dirname(fill), "ready-" + os.path.basename(fill)[len("fill-"):-len(".bin.gz")])
    return base + ".bin.gz", base + ".json"


def prepare(opts):
    """Fill (Scene) and re-settle (fill) once, save the scene ready to open; returns its info."""
    from yade import O
    path, info_path = ready_path(opts)
    if os.path.exists(path):
        return json.load(open(info_path))
    w0, c0 = time.time(), time.process_time()
    scene = Scene(resolve(opts))
    h_bed, t_fill, t_rest = fill(scene)
    tmp = f"{path[:-len('.bin.gz')]}.{os.getpid()}.tmp.bin.gz"
    O.save(tmp)
    info = {"lock_ids": scene.lock_ids, "sphere_ids": scene.sphere_ids, "mass_total_kg": scene.mass_total,
            "h_bed_m": h_bed, "fill_sim_s": t_fill, "resettle_sim_s": t_rest, "fill_file": scene.fill_file,
            "fill_made_here": scene.fill_made, "prepare_wall_s": round(time.time() - w0, 2),
            "prepare_cpu_s": round(time.process_time() - c0, 2)}
    write_atomic(info_path, json.dumps(info) + "\n")
    os.replace(tmp, path)
    print(f"[silo_mpi] ready scene saved: {path} (h_bed {h_bed:.4f} m, {info['prepare_wall_s']:.0f} s wall)",
          flush=True)
    return info


def quiet_barrier(comm, poll=0.05):
    """A barrier that sleeps while it waits (a blocking MPI wait spins a core)."""
    req = comm.Ibarrier()
    while not req.Test():
        time.sleep(poll)


def beverloo_scaled(rho_b, d, hopper, outlet, scale):
    """(W_B, F, W_B F) in kg/s for the silo scaled by `scale`: beverloo.py's formula and constants,
    the outlet area of the scaled silo; Rose-Tanaka F from the hopper angle (scale-free)."""
    b = scale * outlet
    area = b * (b if hopper == "pyramid" else scale * params.SECTION_W)
    D = math.sqrt(4.0 * area / math.pi)
    w_b = beverloo.C_BEVERLOO * rho_b * math.sqrt(params.GRAVITY) * (D - beverloo.K_BEVERLOO * d) ** 2.5
    f = beverloo.beverloo_rate(rho_b, d, hopper, outlet)[1]
    return w_b, f, w_b * f, area


def local_count(mp_rank, parallel):
    """This rank's own spheres: (count, mass below z = 0, ids and mass DELETE_BELOW under the outlet)."""
    from yade import O
    from yade.wrapper import Sphere
    n, m_out, gone, m_gone = 0, 0.0, [], 0.0
    for b in O.bodies:
        if not isinstance(b.shape, Sphere) or (parallel and b.subdomain != mp_rank):
            continue
        n += 1
        z = b.state.pos[2]
        if z < 0.0:
            m_out += b.state.mass
        if z < -params.DELETE_BELOW:
            gone.append(b.id)
            m_gone += b.state.mass
    return n, m_out, gone, m_gone


def menisci_with_force(mp_rank, parallel):
    """Sphere pairs of this rank's interactions with a capillary force (Scholtes law)."""
    from yade import O
    n = 0
    for i in O.interactions:
        if i.isReal and getattr(i.phys, "meniscus", False) and i.phys.fCap.norm() > 0:
            n += 1
    return n


def run(opts):
    """The discharge on every rank; rank 0 returns the summary dict."""
    from yade import O, mpy as mp
    rank, size = mp.rank, mp.numThreads
    if opts.law == "scholtes":                             # tables opened by relative name at every postLoad
        import capillary
        os.chdir(capillary.TABLES_DIR)                     # (rank 0's O.load, the workers' received scene)
    parallel = size > 1
    info = None
    if rank == 0:
        info = prepare(opts)
        O.load(ready_path(opts)[0])
        for e in O.engines:
            e.ompThreads = 1
        for fid in info["lock_ids"]:                       # open the lock at t = 0
            O.bodies.erase(fid)
    if parallel:
        quiet_barrier(mp.comm)
        mp.DOMAIN_DECOMPOSITION = True                     # mpy's orthogonal recursive bisection
        mp.REALLOCATE_FREQUENCY = opts.realloc
        mp.VERBOSE_OUTPUT = False
        mp.YADE_TIMING = False
        info = mp.comm.bcast(info, root=0)
    n0 = len(info["sphere_ids"])
    t_open = None
    rows, erased, m_erased, menisci = [], 0, 0.0, []
    wall_run, cpu0 = 0.0, time.process_time()
    done = 0
    split_wall = None
    while done < opts.steps:
        n = min(opts.chunk, opts.steps - done)
        w0 = time.time()
        mp.mpirun(n, size, False)
        dw = time.time() - w0
        if split_wall is None:
            split_wall = dw                                # the first chunk holds mpy's split: timed apart
            runs0 = next(e for e in O.engines if e.label == "collider").numAction
        else:
            wall_run += dw
        done += n
        if t_open is None:
            t_open = O.time - n * O.dt
        cnt, m_out, gone, m_gone = local_count(rank, parallel)
        if parallel:
            every = mp.comm.allgather((cnt, m_out, gone, m_gone))
            cnt, m_out = sum(e[0] for e in every), sum(e[1] for e in every)
            gone, m_gone = sorted(i for e in every for i in e[2]), sum(e[3] for e in every)
        if gone:
            if parallel:
                mp.bodyErase(gone)                          # collective: every rank, the same ids
            else:
                for i in gone:
                    O.bodies.erase(i)
        rows.append((round(O.time - t_open, 6), m_erased + m_out, cnt + erased))
        if opts.law == "scholtes":
            men = menisci_with_force(rank, parallel)
            menisci.append(sum(mp.comm.allgather(men)) if parallel else men)
        erased += len(gone)
        m_erased += m_gone
    cpu = time.process_time() - cpu0
    cpus = mp.comm.gather(cpu, root=0) if parallel else [cpu]
    runs = next(e for e in O.engines if e.label == "collider").numAction - runs0   # collider runs in the timed steps
    runs = mp.comm.gather(runs, root=0) if parallel else [runs]
    if rank != 0:
        return None
    steps_timed = opts.steps - min(opts.chunk, opts.steps)
    t = np.array([r[0] for r in rows])
    m = np.array([r[1] for r in rows])
    sel = t >= opts.t_rate - 1e-9
    rate = float(np.polyfit(t[sel], m[sel], 1)[0]) if sel.sum() >= 3 else None
    radii = params.sample_radii(opts.particles, opts.seed)
    d_mean = 2.0 * float(np.mean(radii))
    s = opts.scale
    rho_b = info["mass_total_kg"] / (s ** 3 * beverloo.silo_volume_below(info["h_bed_m"] / s, opts.hopper,
                                                                           opts.outlet))
    w_b, f_rt, w_bf, area = beverloo_scaled(rho_b, d_mean, opts.hopper, opts.outlet, s)
    out = {
        "scale": s, "particles": opts.particles, "seed": opts.seed, "hopper": opts.hopper, "dt_s": opts.dt,
        "ranks": size, "workers": max(size - 1, 1), "mode": "mpy" if parallel else "one process (O.run)",
        "steps": opts.steps, "chunk": opts.chunk, "realloc": opts.realloc,
        "first_chunk_wall_s": round(split_wall, 3),
        "wall_s_timed": round(wall_run, 3), "steps_timed": steps_timed,
        "wall_per_step_s": wall_run / steps_timed if steps_timed else None,
        "particle_steps_per_s": n0 * steps_timed / wall_run if wall_run > 0 else None,
        "cpu_s_per_rank": [round(c, 2) for c in cpus], "collider_runs_per_rank": runs,
        "h_bed_m": info["h_bed_m"], "mass_total_kg": info["mass_total_kg"], "rho_b_kg_m3": rho_b,
        "d_mean_m": d_mean, "outlet_area_m2": area,
        "sim_s": rows[-1][0], "mass_out_kg": rows[-1][1], "t_rate_s": opts.t_rate,
        "rate_kg_s": rate, "rate_kg_s_m2": rate / area if rate is not None else None,
        "beverloo_kg_s": w_b, "rose_tanaka_F": f_rt, "beverloo_corrected_kg_s": w_bf,
        "beverloo_corrected_kg_s_m2": w_bf / area,
        "ratio_dem_to_corrected": rate / w_bf if rate is not None else None,
        "spheres_end": rows[-1][2] - erased, "erased": erased, "conserved": rows[-1][2] == n0 and
        all(r[2] == n0 for r in rows),
        "law": opts.law, "cstar": opts.cstar, "menisci_with_force": menisci or None,
        "series": [list(r) for r in rows],
    }
    return out


def main(argv):
    try:
        opts = parse_options(argv)
    except ValueError as err:                   # every refusal comes before the scene is built
        print(f"silo_mpi.py: error: {err}", file=sys.stderr, flush=True)
        sys.exit(2)
    if opts.prepare:
        prepare(opts)
        return
    out = run(opts)
    if out is None:
        return
    short = {k: v for k, v in out.items() if k != "series"}
    print("[silo_mpi] " + json.dumps(short), flush=True)
    print(f"[silo_mpi] {out['mode']}, {out['ranks']} rank(s): {out['particles']} spheres, S = {out['scale']:g}: "
          f"{out['wall_per_step_s'] * 1e3 if out['wall_per_step_s'] else float('nan'):.2f} ms/step, "
          f"{out['particle_steps_per_s'] or float('nan'):.3g} particle-steps/s; {out['mass_out_kg']:.4f} kg out in "
          f"{out['sim_s']:.3f} s; conserved {out['conserved']}", flush=True)
    if opts.json:
        out.update(case_io.provenance(case_io.SCENE_SCRIPTS + ("silo_mpi.py",)))
        write_atomic(opts.json, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
