"""How to spend two cores on the silo: one case on one thread, one case on two OpenMP threads (with
the OpenMP runtime's default wait policy and with OMP_WAIT_POLICY=PASSIVE), or two one-thread cases
side by side. Plain Python; each variant is a whole `yade -n -x silo.py` process (start-up and the
load of a saved fill included), timed from outside. Prints a markdown table.

    python3 -m bench.dem_threads [--particles 3000] [--t-max 0.3] [--repeat 2] [--out FILE]

Run it on an otherwise idle machine: the variants compete for the same two cores. The first run
(not timed) makes the saved fill the others load. Wall and CPU (user + system of the yade
processes, from os.wait4) per variant, the median over --repeat rounds (variants alternate in
each round, so a drift of the machine's speed hits all alike); throughput = simulated cases per
wall hour, against one case on one thread.
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import case_io  # noqa: E402  (yade_scripts/, on the path by bench/__init__.py)
from bench import REPO, YADE_SCRIPTS
HERE, REPO = str(YADE_SCRIPTS), str(REPO)

#: (label, yade -j, --threads, OMP_WAIT_POLICY or None for the runtime's default, cases side by side)
VARIANTS = (("one case, 1 thread", 1, 1, None, 1),
            ("one case, 2 threads, default wait policy", 2, 2, None, 1),
            ("one case, 2 threads, OMP_WAIT_POLICY=PASSIVE", 2, 2, "PASSIVE", 1),
            ("two cases side by side, 1 thread each", 1, 1, None, 2))


def run(yade, work, jobs, threads, policy, n, particles, t_max, tag):
    """Start n silo cases at once; (wall s until the last ends, CPU s of all of them)."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), SILO_FILL_CACHE=os.path.join(work, "fills"),
               PYTHONDONTWRITEBYTECODE="1")
    env.pop("OMP_WAIT_POLICY", None)
    if policy:
        env["OMP_WAIT_POLICY"] = policy
    t0, procs = time.perf_counter(), []
    for k in range(n):
        out = os.path.join(work, f"{tag}-{k}")
        shutil.rmtree(out, ignore_errors=True)
        cmd = [yade, "-n", f"-j{jobs}", "-x", os.path.join(HERE, "silo.py"), "--cstar", "0", "--particles",
               str(particles), "--t-max", str(t_max), "--threads", str(threads), "--out", out]
        err = open(out + ".stderr", "w+")          # a file, not a pipe: a chatty case cannot block on it
        procs.append((subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err,
                                       stdin=subprocess.DEVNULL), err))
    cpu = 0.0
    for p, err in procs:
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        cpu += usage.ru_utime + usage.ru_stime
        err.seek(0)
        tail = err.read()[-400:]
        err.close()
        if p.returncode != 0:
            raise SystemExit(f"bench_threads: a case failed (exit {p.returncode}): {tail}")
    return time.perf_counter() - t0, cpu


def main(argv=None):
    p = argparse.ArgumentParser(prog="bench_threads.py", description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=3000, help="spheres (default 3000, the study's)")
    p.add_argument("--t-max", type=float, default=0.3, help="simulated s after the opening (default 0.3)")
    p.add_argument("--repeat", type=int, default=2, help="rounds of all variants (default 2)")
    p.add_argument("--out", help="also write the table to this file")
    a = p.parse_args(argv)
    yade = case_io.YADE_NOREMOTE if shutil.which("yade") else None
    if yade is None:
        raise SystemExit("bench_threads: yade is not on PATH (make setup installs Debian's yade)")
    if a.particles < 10 or a.t_max <= 0 or a.repeat < 1:
        raise SystemExit("bench_threads: --particles >= 10, --t-max > 0 and --repeat >= 1")
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-threads-") as work:
        print(f"bench_threads: making the saved fill ({a.particles} spheres), then {a.repeat} round(s) of "
              f"{len(VARIANTS)} variants", file=sys.stderr, flush=True)
        run(yade, work, 1, 1, None, 1, a.particles, 0.01, "warm-up")
        res = {v[0]: [] for v in VARIANTS}
        for r in range(a.repeat):
            for label, jobs, threads, policy, n in VARIANTS:
                res[label].append(run(yade, work, jobs, threads, policy, n, a.particles, a.t_max, "case"))
                print(f"bench_threads: round {r + 1}: {label}: wall {res[label][-1][0]:.1f} s, CPU "
                      f"{res[label][-1][1]:.1f} s", file=sys.stderr, flush=True)
    ref = statistics.median(w for w, _ in res[VARIANTS[0][0]])
    lines = [f"## Two cores for the silo ({a.particles} spheres, dry, {a.t_max:g} s after the opening, "
             f"median of {a.repeat}; load average {load0:.2f} at the start)\n",
             "| variant | wall s | CPU s | CPU per case / that of 1 thread | cases per wall hour | throughput vs 1 case, 1 thread |",
             "|---|---|---|---|---|---|"]
    cpu_ref = statistics.median(c for _, c in res[VARIANTS[0][0]])
    for label, _, _, _, n in VARIANTS:
        wall = statistics.median(w for w, _ in res[label])
        cpu = statistics.median(c for _, c in res[label])
        lines.append(f"| {label} | {wall:.1f} | {cpu:.1f} | {cpu / n / cpu_ref:.2f} | {3600 * n / wall:.0f} | "
                     f"{n * ref / wall:.2f}x |")
    lines.append("\nwall: start to the end of the last case; CPU: user + system of the yade processes. Each run "
                 "loads the saved fill (its start-up included).")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out + ".tmp", "w") as f:
            f.write(text)
        os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
