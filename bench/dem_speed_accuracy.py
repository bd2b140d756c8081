"""DEM speed-accuracy benchmark of the silo scene (cost per particle-step, accuracy against dt). Prints tables.

Usage:
    yade_scripts/yade-noremote -n -j2 -x bench/dem_speed_accuracy.py [--particles 600] [--only accuracy|cost] [--out results/bench]

accuracy: the dry case (c* = 0) for dt in {0.5, 1, 2, 4} x 1e-5 s, both contact laws
  (hertz = Hertz-Mindlin, viscel = linear ViscEl mapped by params.py), two seeds:
  h_bed, T_d, wall time. Each run is a full silo.py case written to OUT/<name>/ and
  skipped when already complete (the benchmark is resumable); the default particle
  count is reduced (600 instead of 3,000: a bed about 8 cm deep, inside the hopper) to fit the
  machine, which the table says.
cost: on the full 3,000-sphere dry scene, particle-steps per second of the
  discharge with the recorder on (record + deletion + wall-stress sampling, what
  silo.py runs) against the same discharge with all Python callbacks off, over the
  same simulated time; and 1 vs 2 OpenMP threads (needs `yade -j2`).
Writes the tables also to OUT/bench_dem.md.
"""
import argparse
import json
import os
import sys
import time

# run by yade_scripts/yade-noremote, whose folder (yade_scripts/) is the first entry of sys.path
import params  # noqa: E402
import silo  # noqa: E402  (the entry point: its parser and run_case)
from scene import REPO  # noqa: E402
from scene.files import write_atomic  # noqa: E402
from scene.fill import Scene, fill  # noqa: E402
from scene.run import discharge  # noqa: E402
from scene.spec import resolve  # noqa: E402

DTS = (0.5e-5, 1e-5, 2e-5, 4e-5)
LAWS = ("hertz", "viscel")
SEEDS = (1, 2)


def case_opts(out, particles, dt, law, seed, t_max=5.0, threads=1):
    """silo.py's options for a dry case, through its own parser (every other option at its default)."""
    return silo.parse_options(["--cstar", "0", "--out", out, "--particles", str(particles), "--dt", repr(dt),
                               "--law", law, "--seed", str(seed), "--t-max", repr(t_max), "--threads", str(threads),
                               "--hopper", params.HOPPER_DEFAULT])


def accuracy(root, particles):
    rows = []
    for law in LAWS:
        for dt in DTS:
            for seed in SEEDS:
                name = f"n{particles}-{law}-dt{dt:.1e}-s{seed}"
                meta = silo.run_case(case_opts(os.path.join(root, name), particles, dt, law, seed))
                rows.append((law, dt, seed, meta["h_bed_m"], meta["T_d_s"], meta["wall_s"],
                             meta["particle_steps_per_s"]))
    lines = [f"Dry silo (c* = 0, {params.HOPPER_DEFAULT}), {particles} spheres (paper: 3,000), 1 thread",
             "| law | dt (s) | seed | h_bed (m) | T_d (s) | wall (s) | particle-steps/s |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {law} | {dt:.1e} | {seed} | {h:.4f} | {td if td is None else f'{td:.2f}'} | {w:.0f} | {ps:.3g} |"
              for law, dt, seed, h, td, w, ps in rows]
    return lines


def cost(particles, t=0.3):
    """Wall time of t simulated seconds of dry discharge from ONE fill (saved in memory
    with O.saveTmp and reloaded for each variant), recorder on/off, 1 and 2 threads."""
    from yade import O
    opts = case_opts("/nonexistent", particles, params.DT, "hertz", 1, t_max=t, threads=1)
    scene = Scene(resolve(opts))
    fill(scene)
    O.saveTmp("filled")
    ids0 = list(scene.sphere_ids)
    lines = [f"Discharge cost, {particles} spheres, first {t} s after opening, dt = {params.DT} s "
             f"(shared 2-core machine: other jobs ran at the same time)",
             "| threads | recorder | wall (s) | particle-steps/s | Python share of wall |", "|---|---|---|---|---|"]
    res = {}
    # alternate the variants twice: the machine is shared, so load drifts between runs
    for rep in (1, 2):
        for threads, record in ((1, False), (2, False), (1, True), (2, True)):
            if threads > O.numThreads:
                continue
            O.loadTmp("filled")
            for e in O.engines:
                e.ompThreads = threads
            scene.sphere_ids, scene.steps, scene.run_wall = list(ids0), 0, 0.0
            wall0 = time.time()
            _, outcome, _ = discharge(scene, record=record, progress_every=1e9)
            wall = time.time() - wall0
            py = outcome.get("discharge_python_fraction")
            res.setdefault((threads, record), []).append(wall)
            lines.append(f"| {threads} | {'on' if record else 'off'} | {wall:.1f} | {scene.steps / wall:.3g} | "
                         f"{'-' if py is None else f'{100 * py:.1f} %'} |")
            print(lines[-1], flush=True)
    best = {k: min(v) for k, v in res.items()}
    if (1, True) in best:
        lines.append(f"recorder on vs off (1 thread, best of 2): {100 * (best[1, True] / best[1, False] - 1):+.1f} % wall "
                     f"(on also deletes the spheres that left, off keeps integrating them)")
    if (2, False) in best:
        lines.append(f"thread speed-up 1 -> 2 (recorder off, best of 2): {best[1, False] / best[2, False]:.2f}x")
    return lines


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--particles", type=int, default=600, help="spheres in the accuracy runs")
    p.add_argument("--cost-particles", type=int, default=params.N_PARTICLES, help="spheres in the cost runs")
    p.add_argument("--only", choices=("accuracy", "cost"), default=None)
    p.add_argument("--out", default=os.path.join(REPO, "results", "bench"))
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    lines = []
    if a.only in (None, "accuracy"):
        lines += accuracy(a.out, a.particles) + [""]
    if a.only in (None, "cost"):
        lines += cost(a.cost_particles)
    text = "\n".join(lines) + "\n"
    print(text, flush=True)
    write_atomic(os.path.join(a.out, f"bench_dem{'-' + a.only if a.only else ''}.md"), text)


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except ValueError as err:      # e.g. an --out holding records of other inputs: one line, nothing touched
        print(f"dem_speed_accuracy: error: {err}", file=sys.stderr, flush=True)
        sys.exit(2)
