"""Run a sweep table of silo.py cases on a dask.distributed cluster (one machine or many).

Plain python3 with dask (not inside YADE); each case is one `yade -n -j1 -x silo.py`
subprocess on a single-threaded dask worker:

    python3 yade_scripts/sweep.py run TABLE --out DIR [--workers N | --scheduler tcp://host:8786 | --slurm ...]
    python3 yade_scripts/sweep.py status TABLE --out DIR

TABLE has the format of sweep.table (yade-batch): '#' comment lines, a header with a
`description` column plus silo.py options (`t_max` -> `--t-max`), one case per line,
strings quoted ('wedge'), '=' repeats the cell above. A case runs in a private folder
DIR/.tmp-<sweep>-<description>-<uuid>/<description> and is published by one atomic
rename to DIR/<description> when its meta.json says "complete"; a rename onto an
existing record fails, so a case is never written twice. See SWEEP.md.

The table reader is sweep_table.py, the Slurm cluster sweep_slurm.py; this module holds the case runner,
the local and address clusters, the publishing of records and the command line.
"""
import argparse
import collections
import ctypes
import errno
import functools
import json
import os
import queue
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import case_io

from sweep_slurm import QUIET_WORKERS, connect, make_cluster, slurm_jobs, slurm_preflight
from sweep_table import EnvironmentProblem, REPO, UsageError, load


PR_SET_PDEATHSIG = 1


# ----------------------------------------------------------------------------- one case (on a worker)
def complete_meta(folder):
    """folder/meta.json as a dict if it exists with status "complete", else None (missing, unreadable,
    corrupt or not complete)."""
    try:
        meta = json.loads((Path(folder) / "meta.json").read_text())
    except (OSError, ValueError):
        return None
    return meta if isinstance(meta, dict) and meta.get("status") == "complete" else None


def is_complete(folder):
    """True if folder/meta.json exists with status "complete"."""
    return complete_meta(folder) is not None


def case_state(folder, inputs=None, history=None):
    """'complete', 'other-inputs' (complete, but not made by `inputs`: case_io.same_inputs), 'stale' (complete with
    these inputs, but not made under today's scene-physics version: case_io.staleness, judged when `history`,
    case_io.physics_history(), is given), 'incomplete' (a folder without a complete meta.json) or 'missing'."""
    folder = Path(folder)
    meta = complete_meta(folder)
    if meta is not None:
        if inputs is not None and not case_io.same_inputs(meta.get("inputs"), inputs):
            return "other-inputs"
        return "stale" if history is not None and case_io.staleness(meta, history) else "complete"
    return "incomplete" if folder.exists() else "missing"


def _die_with_parent(parent_pid):
    """preexec_fn: the child gets SIGKILL when the worker thread that started it dies (Linux)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent_pid:    # the worker died before prctl took effect
            os._exit(1)


def _event(topic, msg):
    """Tell the client (dask event topic) that something happened; no-op outside a worker."""
    from distributed import get_worker
    try:
        get_worker().log_event(topic, msg)
    except ValueError:
        pass


def _stamp_slurm_job(record):
    """(On the worker, beside run_case: a Slurm worker unpickles run_case by value from this script and
    finds no module of yade_scripts/ on its path.) Add the Slurm job that ran the case (SLURM_JOB_ID, node) to record/meta.json, in place
    and atomically (write + rename inside the unpublished record); {} outside Slurm."""
    job = os.environ.get("SLURM_JOB_ID")
    if not job:
        return {}
    meta_path = Path(record) / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["slurm"] = {"job_id": job, "node": os.environ.get("SLURMD_NODENAME", socket.gethostname()),
                     "partition": os.environ.get("SLURM_JOB_PARTITION")}
    (meta_path.parent / "meta.json.slurm").write_text(json.dumps(meta, indent=1) + "\n")
    os.replace(meta_path.parent / "meta.json.slurm", meta_path)
    return {"slurm_job_id": job}


def run_case(desc, argv, cfg):
    """Run one case in a private temp folder, publish it by atomic rename; returns a result dict."""
    out, host = Path(cfg["out"]), socket.gethostname()
    final = out / desc
    result = {"case": desc, "host": host, "wall_s": 0.0, "rc": None, "log": str(out / "logs" / f"{desc}.log")}
    if is_complete(final):
        return dict(result, status="exists")
    tmp = out / f".tmp-{cfg['sweep']}-{desc}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    _event(cfg["topic"], {"case": desc, "state": "running", "host": host})
    cmd = [*cfg["yade"], "-n", "-j1", "-x", str(Path(cfg["repo"]) / "yade_scripts" / "silo.py"),
           "--out", str(tmp / desc), *argv]
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1")
    t0 = time.time()
    try:
        with open(tmp / "log", "w") as log:
            log.write(f"# {' '.join(cmd)}\n# host {host}\n")
            log.flush()
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    cwd=cfg["repo"], env=env,
                                    preexec_fn=functools.partial(_die_with_parent, os.getpid()))
            try:
                rc = proc.wait()
            finally:
                if proc.poll() is None:       # interrupted: never leave a writer behind
                    proc.kill()
                    proc.wait()
        result.update(rc=rc, wall_s=round(time.time() - t0, 2), started=round(t0, 2))
        if rc == 0 and is_complete(tmp / desc):
            result.update(_stamp_slurm_job(tmp / desc))
            try:
                os.rename(tmp / desc, final)  # atomic; fails if final already holds a record
            except OSError as err:
                if err.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                    raise
                return dict(result, status="exists")
            status = "complete"
        else:
            status = "failed"
            if is_complete(final):            # another attempt published it meanwhile
                return dict(result, status="exists")
        if status == "failed":
            result["tail"] = (tmp / "log").read_text(errors="replace").splitlines()[-15:]
        os.replace(tmp / "log", out / "logs" / f"{desc}.log")
        (out / "logs" / f"{desc}.interrupted").unlink(missing_ok=True)    # this run's outcome replaces it
        return dict(result, status=status)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# ----------------------------------------------------------------------------- progress
def hms(seconds):
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    """Counts of done/running/failed cases and an ETA; prints one line per change.

    The ETA prices each case not yet finished at `prior[case]` (s: the recorded CPU of its cell, cell_cpu,
    which on a single-threaded worker with a core of its own is its wall time), else at the mean wall time
    of this run's complete cases, else at the median prior; "?" while a case has no price."""

    def __init__(self, cases, workers, prior=None, stream=sys.stdout):
        self.cases, self.workers, self.prior, self.stream = list(cases), workers, dict(prior or {}), stream
        self.total = len(self.cases)
        self.t0 = time.time()
        self.running, self.walls, self.failed, self.done, self.over = {}, [], [], 0, set()
        self.hosts = {}

    def expected(self, desc):
        """The expected wall time (s) of case `desc`, or None."""
        if desc in self.prior:
            return self.prior[desc]
        if self.walls:
            return sum(self.walls) / len(self.walls)
        known = sorted(self.prior.values())
        return known[len(known) // 2] if known else None

    def eta(self):
        now = time.time()
        work = [self.expected(d) for d in self.cases if d not in self.running and d not in self.over]
        for d, t in self.running.items():
            e = self.expected(d)
            work.append(None if e is None else max(e - (now - t), 0.0))
        if None in work:
            return "?"
        return hms(sum(work) / max(1, min(self.workers(), self.total - self.done - len(self.failed))))

    def line(self, what):
        print(f"[sweep +{hms(time.time() - self.t0)}] {what} | done {self.done}/{self.total}, running "
              f"{len(self.running)}, failed {len(self.failed)}, ETA {self.eta()}", file=self.stream, flush=True)

    def started(self, msg):
        if msg["case"] not in self.running and msg["case"] not in self.over:
            self.running[msg["case"]] = time.time()
            self.hosts[msg["case"]] = msg["host"]
            self.line(f"{msg['case']} running on {msg['host']}")

    def finished(self, res):
        self.running.pop(res["case"], None)
        self.over.add(res["case"])
        if res["status"] == "failed":
            self.failed.append(res)
            self.line(f"{res['case']} FAILED ({res.get('error') or 'exit %s' % res['rc']})")
        else:
            self.done += 1
            if res["status"] == "complete":
                self.walls.append(res["wall_s"])
            self.line(f"{res['case']} {res['status']} in {res['wall_s']:.0f} s on {res['host']}")


# ----------------------------------------------------------------------------- commands
def plan(cases, out, force, sweep, accept_stale=False):
    """Cases to run; complete ones are skipped (set aside with --force), half records removed;
    UsageError if a complete record was made with other inputs, or under another scene-physics version
    (stale; --accept-stale keeps those as they are), and --force is not given."""
    history = case_io.physics_history()
    states = {c.desc: case_state(out / c.desc, c.inputs, history) for c in cases}
    other = [d for d, st in states.items() if st == "other-inputs"]
    if other and not force:
        raise UsageError(f"complete records in {out} were made with other inputs than the table's: "
                         f"{', '.join(other)}; give --force to replace them")
    stale = [d for d, st in states.items() if st == "stale"]
    if stale and not force and not accept_stale:
        raise UsageError(f"complete records in {out} are stale (not made under today's scene-physics version "
                         f"{case_io.PHYSICS_VERSION}): {', '.join(stale)}; give --accept-stale to "
                         "keep them, or --force to rerun them")
    todo, skipped = [], []
    for line, desc, argv, _ in cases:
        state = states[desc]
        if state in ("complete", "stale") and not force:
            skipped.append(desc)
            continue
        if state in ("complete", "stale", "other-inputs"):   # --force: kept aside until the new record is in
            os.rename(out / desc, out / f".replaced-{sweep}-{desc}")
        elif state == "incomplete":           # a half record of a killed run: not a record
            shutil.rmtree(out / desc)
            print(f"[sweep] {desc}: incomplete folder (no complete meta.json) removed", flush=True)
        todo.append((desc, argv + (["--force"] if force else [])))
    return todo, skipped


def drive(client, todo, cfg, args):
    """Submit every case, print progress as they start and end; returns the result dicts."""
    from distributed import as_completed
    out, results, events = Path(cfg["out"]), [], queue.Queue()
    client.subscribe_topic(cfg["topic"], events.put)
    priced = cell_cpu(out)
    prog = Progress([desc for desc, _ in todo], lambda: sum(client.nthreads().values()),
                    {desc: priced[cell_of(desc)] for desc, _ in todo if cell_of(desc) in priced})
    futures = {client.submit(run_case, desc, argv, cfg, key=f"silo-case-{cfg['sweep']}-{desc}", pure=False,
                             retries=args.retries, priority=args.priority): desc for desc, argv in todo}
    ac, left, last = as_completed(futures), len(futures), time.time()
    try:
        _drive_loop(ac, left, last, events, futures, results, prog, out, args)
    except KeyboardInterrupt:
        interrupted(out, cfg["sweep"], prog)
        raise
    return results


def interrupted(out, sweep, prog):
    """On Ctrl-C / SIGTERM: one line per running case; its log of this run is kept as
    logs/<case>.log beside a logs/<case>.interrupted marker (what `status` reports)."""
    now = time.time()
    for desc, t0 in sorted(prog.running.items()):
        log = out / "logs" / f"{desc}.log"
        for tmp_log in out.glob(f".tmp-{sweep}-{desc}-*/log"):
            shutil.copyfile(tmp_log, log)
        (out / "logs" / f"{desc}.interrupted").write_text(f"sweep {sweep}, after {now - t0:.0f} s\n")
        print(f"sweep.py: interrupted {desc} after {hms(now - t0)} on {prog.hosts.get(desc, '?')}; "
              f"its log: {log}", file=sys.stderr, flush=True)


def _drive_loop(ac, left, last, events, futures, results, prog, out, args):
    """drive's loop: results and start events until every case has ended."""
    while left:
        try:
            started = [events.get(timeout=0.5)[1]]
        except queue.Empty:
            started = []
        for fut in ac.next_batch(block=False):
            left -= 1
            if fut.status == "finished":
                res = fut.result()
            else:                              # KilledWorker after repeated worker deaths, or a bug
                res = {"case": futures[fut], "status": "failed", "host": "?", "wall_s": 0.0, "rc": None,
                       "error": f"{type(fut.exception()).__name__}: {fut.exception()}",
                       "log": str(out / "logs" / f"{futures[fut]}.log")}
            results.append(res)
            prog.finished(res)
        for msg in started:                    # after the results: a worker starts its next case
            prog.started(msg)                  # only once the previous one has finished
        if time.time() - last >= args.progress_every:
            prog.line("progress")
            last = time.time()


def tidy(out, sweep, temps):
    """After a sweep (or its interruption): put back replaced records that have no successor and,
    when no worker of ours can still be writing, remove the temp folders of lost attempts."""
    for aside in out.glob(f".replaced-{sweep}-*"):
        final = out / aside.name[len(f".replaced-{sweep}-"):]
        if final.exists():
            shutil.rmtree(aside)
        else:
            os.rename(aside, final)
    for tmp in out.glob(f".tmp-{sweep}-*") if temps else ():
        shutil.rmtree(tmp, ignore_errors=True)


def cmd_run(args):
    """The `run` command; returns the exit status."""
    import dask
    cases = load(args.table)
    if args.slurm_dry_run:
        with make_cluster(args) as cluster:
            print(cluster.job_script())
        print(f"# --slurm would submit {args.slurm_jobs} such job(s): {args.slurm_jobs * args.slurm_cores} "
              f"single-threaded workers for {len(cases)} cases")
        return 0
    if args.slurm:
        print(f"[sweep] Slurm: {slurm_preflight(args)}", flush=True)
    out, sweep = Path(args.out).resolve(), uuid.uuid4().hex[:8]
    check_out(out, args.out)
    todo, skipped = plan(cases, out, args.force, sweep, args.accept_stale)
    print(f"[sweep {sweep}] {len(cases)} cases: {len(skipped)} already complete, {len(todo)} to run", flush=True)
    if not todo:
        return 0
    cfg = {"out": str(out), "sweep": sweep, "topic": f"silo-sweep-{sweep}", "repo": args.worker_repo,
           "yade": shlex.split(args.yade)}
    t0, finished = time.time(), False
    try:      # saturation 1: one case per worker, the rest queued on the scheduler for whoever is free
        # the cluster's processes (and their YADE runs) ignore the terminal's Ctrl-C: this process
        # alone handles it, closing the cluster, so an interrupt prints no worker tracebacks
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        with dask.config.set({"distributed.scheduler.worker-saturation": 1.0, **QUIET_WORKERS}), \
                make_cluster(args) as cluster, slurm_jobs(cluster, args, out), connect(cluster) as client:
            signal.signal(signal.SIGINT, handler)
            t_up = time.time() - t0
            results = drive(client, todo, cfg, args)
            t_run = time.time() - t0 - t_up
            finished = True
    finally:
        tidy(out, sweep, temps=finished or not args.scheduler)
    wall = time.time() - t0
    case_sum = sum(r["wall_s"] for r in results)
    (out / "logs" / f"sweep-{sweep}.json").write_text(json.dumps(
        {"table": str(args.table), "wall_s": round(wall, 2), "cluster_start_s": round(t_up, 2),
         "cases_wall_s": round(t_run, 2), "case_wall_sum_s": round(case_sum, 2),
         "skipped": skipped, "results": results}, indent=1) + "\n")
    failed = [r for r in results if r["status"] == "failed"]
    print(f"[sweep {sweep}] finished in {hms(wall)}: {len(results) - len(failed)} complete, "
          f"{len(skipped)} skipped, {len(failed)} failed; sum of case times {case_sum:.1f} s "
          f"(cluster start {t_up:.1f} s, cases {t_run:.1f} s)", flush=True)
    for r in failed:
        print(f"FAILED {r['case']}: {r.get('error') or 'exit status %s' % r['rc']} on {r['host']}, log {r['log']}",
              file=sys.stderr)
        for text in r.get("tail", []):
            print(f"    | {text}", file=sys.stderr)
    if failed:
        print(f"sweep.py: {len(failed)} failed case(s): {', '.join(r['case'] for r in failed)}", file=sys.stderr)
    return 1 if failed else 0


def check_out(out, given):
    """The records folder can be made and written (before any case): UsageError for a file,
    EnvironmentProblem for a read-only or full place."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {given} is a file, not a folder")
    try:
        (out / "logs").mkdir(parents=True, exist_ok=True)
        probe = out / "logs" / f".probe-{os.getpid()}"
        probe.write_text("probe\n")
        probe.unlink()
    except NotADirectoryError:
        raise UsageError(f"--out {given}: a file is in its path, so no folder can be made there") from None
    except OSError as err:
        raise EnvironmentProblem(f"--out {given}: cannot write there ({err.strerror}): give a writable --out")


def status_summary(states, costs, cell_costs=None, bounds=None):
    """One line: the cases per state and the CPU left (CPU-h) at the median CPU (s) of the recorded `costs`.
    `cell_costs`, when given, holds for each case left to run the median CPU (s) of the complete records of
    its cell (cell_cpu), or None: a case with one is priced at it, the others at the median. Stale and
    other-inputs records are kept by a campaign's runs (--accept-stale): priced apart, as the CPU a rerun
    of them with --force would take. `bounds`, when given, holds for each case left an upper bound of its CPU
    (s; design_rates) or None: used when neither a complete case of the table nor every cell prices them."""
    kept = sum(states.get(s, 0) for s in ("stale", "other-inputs"))
    left = sum(n for state, n in states.items() if state != "complete") - kept
    line = f"{sum(states.values())} cases: " + ", ".join(f"{n} {state}" for state, n in sorted(states.items()))
    if not left and not kept:
        return line
    median = sorted(costs)[len(costs) // 2] if costs else None
    cells = [c for c in (cell_costs or ()) if c]
    if median is None and not (left and len(cells) == left and not kept):
        known = [b for b in (bounds or ()) if b]
        if left and len(known) == left and not kept:
            return line + (f"; at most about {sum(known) / 3600:.1f} CPU-h left (no case priced yet: each at its "
                           "t_max and its design's recorded CPU per simulated s, plus a fill)")
        return line + "; CPU left unknown until a case is complete"
    if not left:
        line += "; nothing left to run"
    elif cells:
        cpu = sum(cells) + (left - len(cells)) * (median or 0.0)
        line += (f"; about {cpu / 3600:.1f} CPU-h left ({len(cells)} of {left} cases priced at their cell's "
                 f"recorded CPU" + (f", the others at the median case's {median / 60:.0f} min)" if len(cells) < left
                                    else ")"))
    else:
        line += f"; about {left * median / 3600:.1f} CPU-h left at the median case's {median / 60:.0f} min of CPU"
    if kept:
        line += f" (and {kept * median / 3600:.1f} CPU-h to rerun the {kept} kept as they are with --force)"
    return line


def cell_of(desc):
    """The cell of a case: its description less a trailing seed suffix -s<N> ('VW-K6-c0.75-s2' -> 'VW-K6-c0.75')."""
    return re.sub(r"-s\d+$", "", desc)


def cell_cpu(out):
    """{cell: median CPU (s)} over the complete records in the records folder `out` (cell_of their folder
    name); the price of a case not yet run, since a cell's cost depends on its outcome (arch or empty)."""
    by_cell = collections.defaultdict(list)
    for meta_file in Path(out).glob("*/meta.json"):
        if meta_file.parent.name.startswith("."):
            continue
        cpu = (complete_meta(meta_file.parent) or {}).get("cpu_s")
        if cpu:
            by_cell[cell_of(meta_file.parent.name)].append(cpu)
    return {cell: sorted(c)[len(c) // 2] for cell, c in by_cell.items()}


def design_key(inputs):
    """What sets a case's CPU per simulated second: (contact law, wet walls, wall-bridge period, stiffness scale)."""
    wb = inputs.get("wall_bridges")
    return (inputs.get("contact_law"), wb is not None, (wb or {}).get("every_steps", 1), inputs.get("e_scale", 1.0))


def design_rates(root):
    """{design_key: (median discharge CPU per simulated s, median CPU of a fill-load and re-settle)} over the
    complete records of every folder under `root` (e.g. results/): the price of a case of a design none of
    whose cells has a record yet, as an upper bound (a case at its t_max)."""
    by = collections.defaultdict(list)
    for meta_file in Path(root).glob("*/*/meta.json"):
        meta = complete_meta(meta_file.parent)
        if not meta or not meta.get("sim_end_s") or not meta.get("cpu_s") or not isinstance(meta.get("inputs"), dict):
            continue
        fill = meta.get("fill_cpu_s") or 0.0
        by[design_key(meta["inputs"])].append(((meta["cpu_s"] - fill) / meta["sim_end_s"], fill))
    med = lambda v: sorted(v)[len(v) // 2]       # noqa: E731
    return {k: (med([r for r, _ in v]), med([f for _, f in v])) for k, v in by.items()}


def cmd_status(args):
    """The `status` command: one line per case (complete, incomplete, missing, failed, in progress)."""
    out = Path(args.out).resolve()
    history = case_io.physics_history()
    states, costs, cell_costs, priced = collections.Counter(), [], [], cell_cpu(out)
    bounds, rates = [], None
    for _, desc, _, inputs in load(args.table):
        state = case_state(out / desc, inputs, history)
        extra = ""
        if state in ("complete", "other-inputs", "stale"):
            meta = json.loads((out / desc / "meta.json").read_text())
            extra = f"{meta.get('outcome')}, T_d {meta.get('T_d_s')} s, wall {meta.get('wall_s')} s"
            costs.append(meta.get("cpu_s") or meta.get("wall_s"))
            if state == "stale":
                extra += f" ({case_io.staleness(meta, history)})"
        elif (out / "logs" / f"{desc}.interrupted").exists():
            state, extra = "interrupted", f"see logs/{desc}.log"
        elif list(out.glob(f".tmp-*-{desc}-*")):
            running = [h for h in map(case_io.lock_holder, out.glob(f".tmp-*-{desc}-*/{desc}")) if h]
            state, extra = ("in progress", f"pid {running[0]}") if running else ("abandoned", "an interrupted sweep's folder")
        elif (out / "logs" / f"{desc}.log").exists():
            state = "failed" if state == "missing" else state
            extra = f"see logs/{desc}.log"
        print(f"{desc:24s} {state:12s} {extra}")
        states[state] += 1
        if state not in ("complete", "stale", "other-inputs"):
            cell_costs.append(priced.get(cell_of(desc)))
            if cell_costs[-1] is None:
                rates = design_rates(out.parent) if rates is None else rates
                key = design_key(inputs)      # else the same law and walls every step at full stiffness: dearer
                rate = rates.get(key) or rates.get(key[:2] + (1, 1.0))
                bounds.append(rate and rate[1] + rate[0] * inputs["t_max_s"])
            else:
                bounds.append(cell_costs[-1])
    for aside in sorted(out.glob(".*-*")):
        holders = [h for h in map(case_io.lock_holder, aside.glob("*/")) if h]
        print(f"{'(' + aside.name + ')':24s} " + (f"being written by a running case (pid {holders[0]})"
                                                   if holders else "left by an interrupted sweep"))
    print(status_summary(states, [c for c in costs if c], cell_costs, bounds))   # last: the line `make status` shows
    return 0


def parser():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run every case that is not complete yet")
    status = sub.add_parser("status", help="list each case's state")
    for s in (run, status):
        s.add_argument("table", help="sweep table (format of yade_scripts/sweep.table)")
        s.add_argument("--out", required=True, help="records folder: DIR/<description>, logs in DIR/logs")
    run.add_argument("--workers", type=int, default=None, help="local workers (default: one per core)")
    run.add_argument("--scheduler", default=None, help="address of a running dask scheduler, tcp://host:8786")
    run.add_argument("--force", action="store_true", help="rerun complete cases too (passed on to silo.py)")
    run.add_argument("--accept-stale", action="store_true",
                     help="keep complete records not made under today's scene-physics version as they are")
    run.add_argument("--priority", type=int, default=0,
                     help="on a shared --scheduler: this table's cases start before queued cases of lower priority "
                          "(default 0; a running case is never stopped)")
    run.add_argument("--retries", type=int, default=1, help="dask retries of a case whose task raised (default 1)")
    run.add_argument("--progress-every", type=float, default=60.0, help="seconds between periodic lines")
    run.add_argument("--yade", default=" ".join(case_io.yade_command()),
                     help="YADE command on the workers (default: yade_scripts/yade-noremote, yade's launcher "
                          "without its telnet console and XML-RPC server; plain `yade` opens both on all interfaces)")
    run.add_argument("--worker-repo", default=str(REPO), help="path of this repository on the workers")
    g = run.add_argument_group("Slurm (dask-jobqueue SLURMCluster; one single-threaded worker per core)")
    g.add_argument("--slurm", action="store_true", help="start workers as Slurm jobs")
    g.add_argument("--slurm-dry-run", action="store_true", help="print the job script and exit")
    g.add_argument("--slurm-jobs", type=int, default=1, help="number of jobs (default 1)")
    g.add_argument("--slurm-cores", type=int, default=4, help="cores = workers per job (default 4)")
    g.add_argument("--slurm-memory", default="8GB", help="memory per job (default 8GB)")
    g.add_argument("--slurm-walltime", default="04:00:00", help="walltime per job (default 04:00:00)")
    g.add_argument("--slurm-partition", "--slurm-queue", dest="slurm_queue", default=None,
                   help="partition (-p; default: the cluster's default partition)")
    g.add_argument("--slurm-account", default=None, help="account (-A)")
    g.add_argument("--slurm-interface", default=None, help="network interface of the workers, e.g. ib0")
    g.add_argument("--slurm-python", default=None, help="python3 with dask on the nodes (default: this one)")
    g.add_argument("--slurm-prologue", action="append", default=[], help="shell line before the worker (repeatable)")
    g.add_argument("--slurm-directive", action="append", default=[], help="extra #SBATCH directive (repeatable)")
    g.add_argument("--slurm-check-every", type=float, default=30.0,
                   help="seconds between squeue checks that replace ended jobs (default 30)")
    return p


def _terminate(signum, frame):
    """SIGTERM (scancel, kill) unwinds like Ctrl-C, so the cluster and its workers are closed."""
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv=None):
    args = parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    if args.command == "run":
        for name in ("workers", "retries", "slurm_jobs", "slurm_cores"):
            value = getattr(args, name)
            if value is not None and value < (0 if name == "retries" else 1):
                print(f"sweep.py: error: --{name.replace('_', '-')} must be >= {0 if name == 'retries' else 1}, "
                      f"got {value}", file=sys.stderr)
                return 2
        if sum(map(bool, (args.scheduler, args.slurm or args.slurm_dry_run))) > 1:
            print("sweep.py: error: --scheduler and --slurm exclude each other", file=sys.stderr)
            return 2
    try:
        return cmd_run(args) if args.command == "run" else cmd_status(args)
    except UsageError as err:
        print(f"sweep.py: error: {err}", file=sys.stderr)
        return err.status
    except EnvironmentProblem as err:
        print(f"sweep.py: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("sweep.py: interrupted; complete cases are kept, a rerun does the rest", file=sys.stderr)
        return 130
    except BrokenPipeError:                     # `status | head`: the reader has gone; nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
