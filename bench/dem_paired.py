"""The wet DEM against the dry one on a paired bench: CPU per simulated second of discharge, per design,
with YADE's own per-engine timing, for the full silo and for a nearly empty one.

    python3 -m bench.dem_paired [--particles 3000] [--seed 1] [--t 0.3] [--rounds 2] [--keep 0.1]
                                [--designs hertz,SD,SW,VD,VW,viscel-dry] [--fill-cache DIR] [--out FILE]
    (more designs: VW-k5, VW-k10, VW-k25, SW-k10: the wall bridges every K steps, --wall-bridge-every K)

Plain Python: every (round, design) is one `yade-noremote -n -j1 -x bench/dem_paired.py --paired-worker ...`
process (this file is also the YADE-side worker). The designs alternate inside each round, so a drift of
the machine's load hits all alike; each design's figure is reported as a ratio to the dry Hertz run of the
same round, then the median over rounds.

One worker per (round, design, state): silo.py's own scene for the design's options (Scene, fill: the
seed's saved fill of the design's physics family, the case's bridges switched on, the re-settle), then
O.timingEnabled and one timed discharge of --t simulated s with the recorder, the deletion and the stop
rule on (silo.py's discharge loop as the cases run it). Not two states from one O.saveTmp / O.loadTmp:
a reloaded viscel-cap scene integrates to NaN positions, and a reloaded Scholtes engine outside its
tables folder gives no force. The states:
  full   the lock opened under the whole bed;
  empty  the lock opened after all but the fraction --keep of the spheres were erased: the ones kept are
         those nearest a side wall (a wall residue, the state a wet discharge leaves behind; the erased
         ones leave holes in YADE's body container, as the spheres that left do). A run with --particles
         300 would not do: its bed sits in the hopper, its body container has no holes, and its spheres
         do not stand on the walls.
Figures per run: CPU s (user + system of the process, time.process_time) per simulated s, particle-steps
per CPU s (particle-steps: the spheres present times the steps), the engines' shares of the discharge's
wall time (YADE's execTime), and the Python share: the PyRunners (wall bridges, wall-stress sampler) plus
the time outside O.run (recorder, stall rule, deletion).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

#: (name, silo.py options): dry Hertz first (the reference), then the wet designs at c*K = 10.5, then the
#: viscel-cap dry control
BAND = ["--cstar", "0.75", "--force-factor", "14"]
WALL_BRIDGE_EVERY = (5, 10, 25)     # the K of the VW-k<K> designs
DESIGNS = (("hertz", ["--cstar", "0"]),
           ("SD", BAND + ["--law", "scholtes", "--walls", "dry"]),
           ("SW", BAND + ["--law", "scholtes", "--walls", "wet"]),
           ("VD", BAND + ["--law", "viscel-cap", "--walls", "dry"]),
           ("VW", BAND + ["--law", "viscel-cap", "--walls", "wet"]),
           ("viscel-dry", ["--cstar", "0", "--law", "viscel-cap"]),
           # the wall-bridge engine every K steps, its forces held in between (silo.py --wall-bridge-every K)
           *((f"VW-k{k}", BAND + ["--law", "viscel-cap", "--walls", "wet", "--wall-bridge-every", str(k)])
             for k in WALL_BRIDGE_EVERY),
           ("SW-k10", BAND + ["--law", "scholtes", "--walls", "wet", "--wall-bridge-every", "10"]))
STATES = ("full", "empty")


# ----------------------------------------------------------------------------------------- the YADE worker

def keep_nearest_walls(scene, keep):
    """Erase all spheres but the fraction `keep` nearest a side wall; returns the ids kept."""
    import numpy as np
    import wall_bridges
    from yade import O
    g = scene.spec.geometry
    lines = wall_bridges.wall_polylines(g.hopper, g.outlet_m, g.section_w_m, g.h_hopper_m, g.h_fill_top_m)
    ids = list(scene.sphere_ids)
    pos = np.array([tuple(O.bodies[i].state.pos) for i in ids])
    rad = np.array([O.bodies[i].shape.radius for i in ids])
    gaps, _ = wall_bridges.wall_gaps(pos, rad, lines)
    order = np.argsort(gaps.min(axis=1), kind="stable")
    n_keep = max(1, int(round(keep * len(ids))))
    kept = sorted(ids[k] for k in order[:n_keep])
    for k in order[n_keep:]:
        O.bodies.erase(ids[k])
    return kept


def engine_times():
    """[(label or class name, class name, execTime s, execCount)] of O.engines."""
    from yade import O
    return [(e.label or type(e).__name__, type(e).__name__, e.execTime * 1e-9, e.execCount) for e in O.engines]


def timed_discharge(scene, t):
    """One discharge of t simulated s from the current state, timed; returns its figures."""
    import yade.timing
    from yade import O
    from scene.run import discharge
    O.timingEnabled = True
    yade.timing.reset()
    collider = next(e for e in O.engines if type(e).__name__ == "InsertionSortCollider")
    n0, act0 = len(scene.sphere_ids), collider.numAction
    steps0, it0, run0 = scene.steps, O.iter, scene.run_wall
    cpu0, wall0 = time.process_time(), time.time()
    _, outcome, _ = discharge(scene, record=True, progress_every=1e12)
    cpu, wall = time.process_time() - cpu0, time.time() - wall0
    engines = engine_times()
    in_run = scene.run_wall - run0
    py_runners = sum(s for _, cls, s, _ in engines if cls == "PyRunner")
    return {"spheres_at_start": n0, "spheres_at_end": len(scene.sphere_ids), "sim_s": t,
            "steps": O.iter - it0, "particle_steps": scene.steps - steps0, "cpu_s": cpu, "wall_s": wall,
            "in_run_wall_s": in_run, "outside_run_wall_s": wall - in_run, "pyrunner_wall_s": py_runners,
            "collider_runs": collider.numAction - act0, "verletDist": collider.verletDist,
            "aabbEnlargeFactor": collider.boundDispatcher.functors[0].aabbEnlargeFactor,
            "facets": sum(1 for b in O.bodies if b is not None and type(b.shape).__name__ == "Facet"),
            "interactions": len(O.interactions), "real_interactions": sum(1 for i in O.interactions if i.isReal),
            "engines": engines, "outcome": outcome.get("outcome")}


def worker(argv):
    import silo
    from yade import O
    from scene.fill import Scene, fill
    from scene.spec import resolve
    p = argparse.ArgumentParser(prog="dem_paired --worker")
    p.add_argument("--paired-worker", action="store_true")
    p.add_argument("--paired-t", dest="t", type=float, required=True)
    p.add_argument("--paired-keep", dest="keep", type=float, required=True)
    p.add_argument("--paired-json", dest="json", required=True)
    p.add_argument("--paired-state", dest="state", choices=STATES, required=True)
    a, case = p.parse_known_args(argv)
    with tempfile.TemporaryDirectory(prefix="dem-paired-") as out:
        opts = silo.parse_options(case + ["--out", os.path.join(out, "case"), "--t-max", repr(a.t)])
        spec = resolve(opts)
        cpu0 = time.process_time()
        scene = Scene(spec)
        fill(scene)
        setup_cpu = time.process_time() - cpu0
        res = {"setup_cpu_s": setup_cpu, "fill_made": scene.fill_made, "spheres": len(scene.sphere_ids)}
        if a.state == "empty":
            scene.sphere_ids = keep_nearest_walls(scene, a.keep)
            if getattr(scene, "wall_bridges", None) is not None:     # the engine's own list drops the erased
                scene.wall_bridges._refresh()
        res[a.state] = timed_discharge(scene, a.t)
        print(f"[dem_paired] {a.state}: {json.dumps({k: v for k, v in res[a.state].items() if k != 'engines'})}",
              flush=True)
        import yade.timing
        yade.timing.stats()
    with open(a.json, "w") as f:
        json.dump(res, f)


# ----------------------------------------------------------------------------------------- the driver

def run_worker(yade, design, flags, state, a, work, tag):
    """One worker process; its JSON result (and the CPU of the whole process from os.wait4)."""
    out = os.path.join(work, f"{tag}.json")
    log = os.path.join(work, f"{tag}.log")
    cmd = [yade, "-n", "-j1", "-x", os.path.abspath(__file__), "--paired-worker", "--paired-t", repr(a.t),
           "--paired-keep", repr(a.keep), "--paired-json", out, "--paired-state", state, "--particles", str(a.particles), "--seed", str(a.seed),
           "--threads", "1", "--fill-cache", a.fill_cache] + flags
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1")
    with open(log, "w") as err:
        p = subprocess.Popen(cmd, env=env, stdout=err, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        _, status, usage = os.wait4(p.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        with open(log) as f:
            raise SystemExit(f"dem_paired: {design} failed: {f.read()[-1500:]}")
    with open(out) as f:
        res = json.load(f)
    res["process_cpu_s"] = usage.ru_utime + usage.ru_stime
    return res


SHARE_GROUPS = (("collider", ("InsertionSortCollider",)), ("contacts", ("InteractionLoop",)),
                ("newton", ("NewtonIntegrator",)), ("forces", ("ForceResetter",)),
                ("Scholtes", ("Law2_ScGeom_CapillaryPhys_Capillarity",)))


def engine_wall(r, label):
    return sum(s for lab, _, s, _ in r["engines"] if lab == label)


def shares(r):
    """{group: share of the discharge's wall time}: YADE's engines, the wall-bridge and wall-stress
    PyRunners, the time outside O.run (recorder, stall rule, deletion) and 'python' = the last three."""
    total = r["wall_s"]
    out = {}
    for name, classes in SHARE_GROUPS:
        out[name] = sum(s for _, cls, s, _ in r["engines"] if cls in classes) / total
    out["wall bridges"] = engine_wall(r, "wall_bridges") / total
    out["wall-stress sampler"] = engine_wall(r, "wall_stress") / total
    out["outside O.run"] = r["outside_run_wall_s"] / total
    out["python"] = (r["pyrunner_wall_s"] + r["outside_run_wall_s"]) / total
    return out


def cpu_without_sampler(r):
    """CPU s of a run less the Fig. 5 wall-stress sampler's share (it samples in the first 0.12 s only:
    a nearly empty silo late in a discharge no longer pays it), the sampler's wall share applied to CPU."""
    return r["cpu_s"] * (1.0 - engine_wall(r, "wall_stress") / r["wall_s"])


def tables(results, a, load):
    """Markdown tables of the rounds' results {design: [{state: figures} per round]}."""
    lines = [f"Paired DEM bench: seed {a.seed}, {a.particles} spheres, {a.t:g} s of discharge per state, "
             f"{a.rounds} round(s), designs alternating in each round, 1 thread; "
             f"**measured under load** (load average {load[0]:.1f} at the start, {load[1]:.1f} at the end, "
             "on 2 cores): compare the ratios to dry Hertz of the same round, not the absolute seconds.", ""]
    ref = results["hertz"]
    states = [st for st in STATES if st in ref[0]]
    both = len(states) == len(STATES)
    for state in states:
        lines += [f"### {state} silo" + (f" (the {100 * a.keep:.0f} % of the spheres nearest a side wall kept)"
                                          if state == "empty" else ""),
                  "| design | CPU s / sim s | x dry Hertz (median of rounds) | rounds | particle-steps / CPU s "
                  "| CPU per particle-step, empty / full (sampler excluded) | spheres (start -> end) | collider runs / 100 steps |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, _ in DESIGNS:
            if name not in results:
                continue
            rs = results[name]
            if state not in rs[0]:
                continue
            cps = [r[state]["cpu_s"] / a.t for r in rs]
            ratio = [r[state]["cpu_s"] / h[state]["cpu_s"] for r, h in zip(rs, ref)]
            pps = [r[state]["particle_steps"] / r[state]["cpu_s"] for r in rs]
            per = [(cpu_without_sampler(r["empty"]) / r["empty"]["particle_steps"])
                   / (cpu_without_sampler(r["full"]) / r["full"]["particle_steps"]) for r in rs] if both and all(st in rs[0] for st in STATES) else [float("nan")]
            r0 = rs[-1][state]
            lines.append(f"| {name} | {statistics.median(cps):.0f} | {statistics.median(ratio):.2f} | "
                         f"{', '.join(f'{x:.2f}' for x in ratio)} | {statistics.median(pps) / 1e6:.3f} M | "
                         f"{statistics.median(per):.2f} | {r0['spheres_at_start']} -> {r0['spheres_at_end']} | "
                         f"{100 * r0['collider_runs'] / max(r0['steps'], 1):.1f} |")
        lines += ["", f"Shares of the discharge's wall time, {state} silo (YADE's execTime, last round; python = the "
                  "PyRunners + the time outside O.run):",
                  "| design | " + " | ".join(n for n, _ in SHARE_GROUPS)
                  + " | wall bridges | wall-stress sampler | outside O.run | python |",
                  "|---|" + "---|" * (len(SHARE_GROUPS) + 4)]
        for name, _ in DESIGNS:
            if name in results and state in results[name][-1]:
                s = shares(results[name][-1][state])
                lines.append(f"| {name} | " + " | ".join(f"{100 * v:.1f} %" for v in s.values()) + " |")
        lines.append("")
    r0 = results["hertz"][-1][states[0]]
    lines.append(f"Scene: {r0['facets']} facets; collider verletDist {r0['verletDist']:g} m (YADE's default, half "
                 "the smallest radius); sphere AABB enlargement per design: "
                 + ", ".join(f"{n} {next(iter(v for k, v in results[n][-1].items() if k in STATES))['aabbEnlargeFactor']:.3f}"
                             for n, _ in DESIGNS if n in results) + ".")
    return "\n".join(lines) + "\n"


def main(argv=None):
    import case_io  # noqa: E402  (yade_scripts/, on the path by bench/__init__.py)
    from bench import REPO
    p = argparse.ArgumentParser(prog="dem_paired.py", description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=3000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--t", type=float, default=0.3, help="simulated s of discharge per state (default 0.3)")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--keep", type=float, default=0.1, help="fraction of the spheres kept in the nearly empty "
                   "silo (default 0.1)")
    p.add_argument("--designs", default=",".join(n for n, _ in DESIGNS if "-k" not in n),
                   help="comma-separated; default the six base designs; also " +
                        ", ".join(n for n, _ in DESIGNS if "-k" in n))
    p.add_argument("--states", default=",".join(STATES), help="full,empty (default both)")
    p.add_argument("--fill-cache", default=os.path.join(REPO, ".cache", "fills"))
    p.add_argument("--out", help="also write the tables (and the raw results beside, .json) to this file")
    a = p.parse_args(argv)
    unknown = sorted(set(a.designs.split(",")) - {n for n, _ in DESIGNS})
    if unknown:
        raise SystemExit(f"dem_paired: unknown --designs {', '.join(unknown)} (known: {', '.join(n for n, _ in DESIGNS)})")
    chosen = [d for d in DESIGNS if d[0] in a.designs.split(",")]
    if not chosen or chosen[0][0] != "hertz":
        raise SystemExit("dem_paired: --designs must include hertz (the reference)")
    if not (0 < a.keep <= 0.1) or a.t <= 0 or a.rounds < 1:
        raise SystemExit("dem_paired: 0 < --keep <= 0.1, --t > 0, --rounds >= 1")
    states = [st for st in STATES if st in a.states.split(",")]
    load0 = os.getloadavg()[0]
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench-dem-paired-") as work:
        for k in range(a.rounds):
            for name, flags in chosen:
                t0, res = time.time(), {}
                for state in states:
                    r = run_worker(case_io.YADE_NOREMOTE, name, flags, state, a, work, f"r{k}-{name}-{state}")
                    res[state] = r[state]
                    res.setdefault("process_cpu_s", {})[state] = r["process_cpu_s"]
                results.setdefault(name, []).append(res)
                print(f"dem_paired: round {k + 1} {name}: " + ", ".join(f"{st} {res[st]['cpu_s'] / a.t:.0f}"
                                                                     for st in states)
                      + f" CPU s per sim s ({time.time() - t0:.0f} s wall)", file=sys.stderr, flush=True)
    text = tables(results, a, (load0, os.getloadavg()[0]))
    print(text)
    if a.out:
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out, "w") as f:
            f.write(text)
        with open(os.path.splitext(a.out)[0] + ".json", "w") as f:
            json.dump({"args": vars(a), "results": results}, f, indent=1)


if __name__ == "__main__":
    if "yade_launcher" in sys.modules:          # run by yade-noremote: the worker
        worker(sys.argv[1:])
    else:
        from bench import REPO  # noqa: F401  (puts yade_scripts on sys.path)
        main()
