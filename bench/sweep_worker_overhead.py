"""CPU that dask's own bookkeeping takes from a sweep's cases: prints a table.

    .venv/bin/python -m bench.sweep_worker_overhead [--workers 2] [--seconds 30]

A sweep's worker only waits on its YADE child, so whatever CPU the cluster's processes use meanwhile
is taken from the cases. For dask's defaults and for sweep_slurm.QUIET_WORKERS, a LocalCluster of --workers
single-threaded workers (as sweep.py starts it) runs one `sleep --seconds` per worker; the table gives
the CPU (s) of this process (scheduler, nannies) and of the worker processes over the wait, and that
as a percentage of one core.
"""
import argparse
import os
import subprocess
import sys
import time

import dask                                          # noqa: E402
import psutil                                        # noqa: E402  (a dependency of distributed)
from distributed import Client, LocalCluster         # noqa: E402

import sweep_slurm  # noqa: E402  (yade_scripts/: bench/__init__.py)


def wait(seconds):
    subprocess.run(["sleep", str(seconds)], check=True)


def cpu_of_cluster():
    """CPU seconds (user + system) of this process and every live descendant."""
    procs = [psutil.Process()] + psutil.Process().children(recursive=True)
    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.NoSuchProcess:
            pass
    return total


def measure(config, workers, seconds):
    """CPU seconds of the cluster while its workers each wait `seconds` on a child."""
    with dask.config.set(config), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as c, \
            Client(c) as client:
        client.run(lambda: None)                     # every worker up
        time.sleep(2.0)                              # past the start-up work
        t0 = cpu_of_cluster()
        client.gather([client.submit(wait, seconds, pure=False) for _ in range(workers)])
        return cpu_of_cluster() - t0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seconds", type=float, default=30.0)
    a = p.parse_args(argv)
    if a.workers < 1 or a.seconds <= 0:
        p.error("--workers must be >= 1 and --seconds > 0")
    print(f"dask bookkeeping around {a.workers} worker(s) each waiting {a.seconds:g} s on a child")
    print(f"{'settings':<40} {'CPU (s)':>8} {'% of a core':>12}")
    for name, config in (("dask defaults", {}), ("sweep_slurm.QUIET_WORKERS", sweep_slurm.QUIET_WORKERS)):
        cpu = measure(config, a.workers, a.seconds)
        print(f"{name:<40} {cpu:8.2f} {100 * cpu / a.seconds:12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
