"""Overhead of sweep.py --slurm per case, on the local one-node cluster: prints a table.

    yade_scripts/slurm/local_cluster.sh start && export SLURM_CONF=...
    .venv/bin/python -m bench.slurm_overhead [--cases 4] [--jobs 1]

Runs a table of tiny dry cases (200 spheres, 0.3 s simulated, one seed) twice into fresh
folders: through Slurm (--jobs single-core sbatch jobs) and on a LocalCluster with as many
workers, and reports, in s:
  submit -> case   from the sbatch submission to the first case starting on that job's worker
                   (Slurm scheduling, job start, dask worker start and connection)
  case -> step     from a case starting on its worker to silo.py's clock starting (YADE start-up:
                   the same with and without Slurm; the first DEM step follows within milliseconds)
  next case        from a case's end to the next case starting on the same worker
  sweep wall       the whole sweep, Slurm and local, and their difference per case
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import case_io  # noqa: E402  (yade_scripts/, on the path by bench/__init__.py)
from bench import REPO


def run(table, out, extra):
    """(sweep json, {stdout line prefix: arrival time}) of one sweep.py run."""
    cmd = [sys.executable, str(REPO / "yade_scripts" / "sweep.py"), "run", str(table), "--out", str(out),
           "--yade", " ".join(case_io.yade_command()), *extra]
    t0, stamps = time.time(), {}
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, cwd=REPO) as proc:
        for line in proc.stdout:
            if "job(s) submitted" in line:
                stamps["submitted"] = time.time()
    if proc.returncode != 0:
        raise SystemExit(f"slurm_overhead: {' '.join(cmd)} exited {proc.returncode}")
    summary = json.loads(next((Path(out) / "logs").glob("sweep-*.json")).read_text())
    summary["t0"], summary["stamps"] = t0, stamps
    return summary


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", type=int, default=4)
    p.add_argument("--jobs", type=int, default=1)
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix="slurm-bench-") as tmp:
        tmp = Path(tmp)
        table = tmp / "t.table"
        table.write_text("description cstar particles t_max seed fill_cache\n" + "".join(
            f"c{i} 0 200 0.3 1 '{tmp / 'fills'}'\n" for i in range(args.cases)))
        subprocess.run([*case_io.yade_command(), "-n", "-j1", "-x", str(REPO / "yade_scripts" / "silo.py"), "--cstar", "0",
                        "--particles", "200", "--t-max", "0.3", "--seed", "1", "--out", str(tmp / "warm"),
                        "--fill-cache", str(tmp / "fills")], check=True, capture_output=True, cwd=REPO)
        slurm = run(table, tmp / "slurm", ["--slurm", "--slurm-jobs", str(args.jobs), "--slurm-cores", "1",
                                           "--slurm-memory", "1GB", "--slurm-walltime", "00:15:00",
                                           "--slurm-interface", "lo"])
        local = run(table, tmp / "local", ["--workers", str(args.jobs)])
        rows = []
        for name, s in (("slurm", slurm), ("local", local)):
            res = sorted(s["results"], key=lambda r: r["started"])
            meta = {r["case"]: json.loads((tmp / name / r["case"] / "meta.json").read_text()) for r in res}
            startup = [r["wall_s"] - meta[r["case"]]["wall_s"] for r in res]
            by_worker = {}                    # a single-core job is one worker; locally only with one worker
            for r in res:
                if name == "slurm" or args.jobs == 1:
                    by_worker.setdefault(r.get("slurm_job_id"), []).append(r)
            firsts = [w[0]["started"] for w in by_worker.values()] if name == "slurm" else []
            gaps = [b["started"] - (a["started"] + a["wall_s"]) for w in by_worker.values() for a, b in zip(w, w[1:])]
            rows.append((name, s, firsts, startup, gaps, meta))
        sub = slurm["stamps"].get("submitted")
        print(f"sweep.py --slurm overhead, {args.cases} tiny cases on {args.jobs} single-core job(s) (s)\n")
        print("| run | submit -> first case | case -> silo clock (YADE start) | case end -> next case | sweep wall | sum of case walls |")
        print("|---|---|---|---|---|---|")
        for name, s, firsts, startup, gaps, meta in rows:
            first = ", ".join(f"{f - sub:.1f}" for f in firsts) if firsts and sub else "-"
            gap = f"{min(gaps):.2f}-{max(gaps):.2f}" if gaps else "-"
            print(f"| {name} | {first} | {min(startup):.1f}-{max(startup):.1f} | {gap} | {s['wall_s']:.1f} | "
                  f"{s['case_wall_sum_s']:.1f} |")
        per_case = (slurm["wall_s"] - local["wall_s"]) / args.cases
        print(f"\nSlurm minus local sweep wall per case: {per_case:.1f} s; load average "
              f"{open('/proc/loadavg').read().split()[0]} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
