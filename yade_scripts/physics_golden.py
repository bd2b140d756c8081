"""The golden runs that pin the scene's physics, and the replay that dates the records made before
meta.json carried a physics version.

    python3 yade_scripts/physics_golden.py record [--force]   run the golden cases with today's code and
                                                              write physics_golden.json (after a deliberate
                                                              bump of case_io.PHYSICS_VERSION)
    python3 yade_scripts/physics_golden.py check              run them and compare with physics_golden.json:
                                                              exit 1 naming the first difference
    python3 yade_scripts/physics_golden.py replay [--results results] [--force]
        for each scene code (meta.json scripts_sha256) of the committed records that carry no
        physics_version: find the commit that holds it, run the golden cases with that commit's
        yade_scripts/ and compare with physics_golden.json; writes physics_history.json (which
        case_io.staleness reads)

A golden case is a small silo (400 spheres, fixed seed, one thread, its own fill cache): the fill and
0.15 s of discharge (still flowing), about 10,000 steps, through yade-noremote. Its fingerprint is
meta.json's h_bed_m, outcome and n_left, every row of record.csv and, where the code writes
snapshots.npz, the spheres of its first and last frames (x, y, z, r, speed, v_z of a slice). One thread and a fixed seed make the run repeatable
bit for bit on one machine; the comparison allows one unit of record.csv's last printed digit
(1e-6 m, 1e-6 kg) and a relative 1e-9 on h_bed_m for the numpy arithmetic of another CPU. A change of
the physics (a force, a damping, the fill, the order the spheres are made in) changes the chaotic
packing at once, far beyond that. Plain python3 (standard library); about 30 s of CPU per code version.
"""
import argparse
import csv
import hashlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time

import case_io

HERE = os.path.dirname(os.path.abspath(__file__))

REPO = case_io.REPO
GOLDEN = os.path.join(HERE, "physics_golden.json")
COMMON = ("--particles", "400", "--seed", "7", "--t-max", "0.15")
#: (name, options): the laws and switches the committed records use
CASES = (
    ("dry-hertz", ("--cstar", "0")),
    ("scholtes", ("--cstar", "0.5", "--force-factor", "20")),
    ("viscel-cap-wet-walls", ("--cstar", "0.75", "--law", "viscel-cap", "--walls", "wet", "--force-factor", "14")),
    ("dry-vibrated", ("--cstar", "0", "--vib-gamma", "0.2")),
)
ATOL_RECORD = 1.01e-6       # one unit of record.csv's last digit (h_m, mass_in_silo_kg: %.6f)
ATOL_SNAPSHOT = 1e-6        # m, m/s: snapshots.npz holds float32 (7 digits)
RTOL_H_BED = 1e-9


def run_case(silo, name, options, work):
    """The fingerprint {h_bed_m, outcome, n_left, record} of one golden case run by `silo`, or
    {"not_run": first line of the error} when that code refuses the case's options (exit 2) or fails."""
    out = os.path.join(work, name)
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1",
               SILO_FILL_CACHE=os.path.join(work, "fills"))
    cmd = [*case_io.yade_command(), "-n", "-j1", "-x", silo, *COMMON, *options, "--out", out]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=os.path.dirname(silo), env=env,
                          stdin=subprocess.DEVNULL, timeout=900)
    meta_path = os.path.join(out, "meta.json")
    if proc.returncode != 0 or not os.path.exists(meta_path):
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()] or [f"exit {proc.returncode}"]
        return {"not_run": lines[-1][:300], "exit": proc.returncode}
    with open(meta_path) as f:
        meta = json.load(f)
    with open(os.path.join(out, "record.csv")) as f:
        rows = [[float(x) for x in row] for row in list(csv.reader(f))[1:]]
    found = {"h_bed_m": meta.get("h_bed_m"), "outcome": meta.get("outcome"), "n_left": meta.get("n_left"),
             "record": rows}
    snap = os.path.join(out, "snapshots.npz")
    if os.path.exists(snap):
        import numpy as np
        with np.load(snap) as z:
            frames = sorted((k for k in z.files if k.startswith("frame") and k[5:].isdigit()), key=lambda k: int(k[5:]))
            found["snapshots"] = [np.round(z[k].astype(float), 7).tolist() for k in (frames[0], frames[-1])]
    return found


def run_all(silo):
    """{case name: fingerprint} of every golden case run by the silo.py at path `silo`."""
    with tempfile.TemporaryDirectory(prefix="physics-golden-") as work:
        return {name: run_case(silo, name, options, work) for name, options in CASES}


def difference(got, want):
    """None when two fingerprints agree within the tolerances, else the first difference (one line)."""
    if "not_run" in got:
        return f"not run: {got['not_run']}"
    for key in ("outcome", "n_left"):
        if got.get(key) is not None and got.get(key) != want.get(key):     # older code may not record it
            return f"{key} {got.get(key)!r} against {want.get(key)!r}"
    hb, wb = got.get("h_bed_m"), want.get("h_bed_m")
    if hb is None or wb is None or abs(hb - wb) > RTOL_H_BED * abs(wb):
        return f"h_bed_m {hb!r} against {wb!r}"
    if len(got["record"]) != len(want["record"]):
        return f"{len(got['record'])} record rows against {len(want['record'])}"
    for i, (a, b) in enumerate(zip(got["record"], want["record"])):
        if any(abs(x - y) > ATOL_RECORD for x, y in zip(a, b)):
            return f"record row {i} {a} against {b}"
    if "snapshots" in got and "snapshots" in want:
        for which, a, b in zip(("first", "last"), got["snapshots"], want["snapshots"]):
            if len(a) != len(b):
                return f"{len(a)} spheres in the {which} snapshot against {len(b)}"
            worst = max((abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb)), default=0.0)
            if worst > ATOL_SNAPSHOT:
                return f"{which} snapshot differs by up to {worst:.3g}"
    return None


def load_golden():
    try:
        with open(GOLDEN) as f:
            return json.load(f)
    except FileNotFoundError:
        sys.exit(f"physics_golden.py: {GOLDEN} does not exist: run `physics_golden.py record` first")


def compare(results, golden):
    """{case: difference or None} of every golden case (a case that did not run counts as a difference)."""
    return {name: difference(results[name], golden["cases"][name]) for name, _ in CASES}


def cmd_record(args):
    if os.path.exists(GOLDEN) and not args.force:
        sys.exit(f"physics_golden.py: {GOLDEN} exists; --force rerecords it (after bumping case_io.PHYSICS_VERSION)")
    t0 = time.time()
    results = run_all(os.path.join(HERE, "silo.py"))
    bad = {n: r["not_run"] for n, r in results.items() if "not_run" in r}
    if bad:
        sys.exit(f"physics_golden.py: golden case(s) failed: {bad}")
    doc = {"physics_version": case_io.PHYSICS_VERSION, "git_commit": case_io.git_commit(),
           "common_options": list(COMMON), "cases_options": {n: list(o) for n, o in CASES},
           "machine": cpu_model(), "cases": results}
    case_io.write_atomic(GOLDEN, json.dumps(doc, indent=1) + "\n")
    print(f"physics_golden.py: wrote {GOLDEN} (physics version {case_io.PHYSICS_VERSION}, {time.time() - t0:.0f} s)")
    return 0


def cmd_check(args):
    golden = load_golden()
    if golden["physics_version"] != case_io.PHYSICS_VERSION:
        sys.exit(f"physics_golden.py: {GOLDEN} pins physics version {golden['physics_version']}, the code says "
                 f"{case_io.PHYSICS_VERSION}: rerecord it (`physics_golden.py record --force`)")
    diffs = compare(run_all(os.path.join(HERE, "silo.py")), golden)
    for name, why in diffs.items():
        print(f"{name:22s} {'same' if why is None else 'DIFFERS: ' + why}")
    if any(diffs.values()):
        print(f"physics_golden.py: the scene's physics changed: if that is meant, bump case_io.PHYSICS_VERSION, say "
              f"why in PHYSICS_CHANGES and rerecord ({os.path.basename(__file__)} record --force)", file=sys.stderr)
        return 1
    return 0


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            return next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), None)
    except OSError:
        return None


# ----------------------------------------------------------------------------- replay
def git(*args, text=True):
    return subprocess.run(["git", "-C", REPO, *args], capture_output=True, text=text, check=True).stdout


def scene_keys(results_dir):
    """{scene key: number of records} of the committed records with no physics_version."""
    keys = {}
    for root, dirs, files in os.walk(results_dir):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        if "meta.json" not in files:
            continue
        try:
            with open(os.path.join(root, "meta.json")) as f:
                meta = json.load(f)
        except (OSError, ValueError):
            continue
        scripts = meta.get("scripts_sha256") if isinstance(meta, dict) else None
        if meta.get("physics_version") is None and isinstance(scripts, dict) and "silo.py" in scripts:
            key = case_io._scene_key(scripts)
            keys[key] = keys.get(key, 0) + 1
    return keys


def find_commit(key):
    """The newest commit whose yade_scripts/ files have the sha256 of the scene key, or None."""
    names = [name for name, _ in key]
    want = dict(key)
    for commit in git("log", "--format=%H", "--", *(f"yade_scripts/{n}" for n in names)).split():
        ok = True
        for name in names:
            try:
                data = subprocess.run(["git", "-C", REPO, "show", f"{commit}:yade_scripts/{name}"],
                                      capture_output=True, check=True).stdout
            except subprocess.CalledProcessError:
                ok = False
                break
            if hashlib.sha256(data).hexdigest() != want[name]:
                ok = False
                break
        if ok:
            return commit
    return None


REPLAY_CACHE = os.path.join(REPO, ".cache", "physics-replay")


def replay_commit(commit):
    """{case: fingerprint} of the golden cases run by the yade_scripts/ of `commit` (kept in
    REPLAY_CACHE, so that a comparison can be redone without the runs)."""
    cached = os.path.join(REPLAY_CACHE, f"{commit}.json")
    if os.path.exists(cached):
        with open(cached) as f:
            return json.load(f)
    with tempfile.TemporaryDirectory(prefix="physics-replay-") as tree:
        archive = subprocess.run(["git", "-C", REPO, "archive", commit, "yade_scripts"], capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", tree], input=archive, check=True)
        found = run_all(os.path.join(tree, "yade_scripts", "silo.py"))
    os.makedirs(REPLAY_CACHE, exist_ok=True)
    case_io.write_atomic(cached, json.dumps(found))
    return found


def verdict(diffs):
    """(physics_version or None, evidence sentence) of a replayed scene code."""
    ran = {n: d for n, d in diffs.items() if not (d or "").startswith("not run")}
    skipped = [n for n in diffs if n not in ran]
    differ = {n: d for n, d in ran.items() if d}
    if "dry-hertz" not in ran:
        return None, f"its scene code could not be replayed ({diffs['dry-hertz']})"
    if differ:
        name, why = next(iter(differ.items()))
        return None, f"its golden run {name} differs from physics version {case_io.PHYSICS_VERSION}'s ({why})"
    note = f"; {', '.join(skipped)} not supported by that code" if skipped else ""
    return case_io.PHYSICS_VERSION, (f"replayed: golden runs {', '.join(ran)} identical to physics version "
                                     f"{case_io.PHYSICS_VERSION}'s{note}")


def cmd_replay(args):
    golden = load_golden()
    if os.path.exists(case_io.PHYSICS_HISTORY) and not args.force:
        sys.exit(f"physics_golden.py: {case_io.PHYSICS_HISTORY} exists; --force replays again")
    keys = scene_keys(args.results)
    extra = [(c, None) for c in args.commit]
    print(f"physics_golden.py: {len(keys)} scene code(s) of {sum(keys.values())} records to replay"
          + (f", and {len(extra)} named commit(s)" if extra else ""), flush=True)
    scenes, t0 = [], time.time()
    todo = [(key, n) for key, n in sorted(keys.items(), key=lambda kv: -kv[1])]
    for i, (key, n) in enumerate(todo + extra, 1):
        if isinstance(key, str):                      # a named commit: its own scene code
            commit = git("rev-parse", key).strip()
            shown = {name: subprocess.run(["git", "-C", REPO, "show", f"{commit}:yade_scripts/{name}"],
                                          capture_output=True) for name in case_io.SCENE_SCRIPTS}
            key = tuple(sorted((name, hashlib.sha256(p.stdout).hexdigest()) for name, p in shown.items()
                               if p.returncode == 0))
        else:
            commit = find_commit(key)
        if commit is None:
            version, evidence, diffs = None, "its scene code is in no commit, so it cannot be replayed", {}
        else:
            diffs = compare(replay_commit(commit), golden)
            version, evidence = verdict(diffs)
        scenes.append({"scripts_sha256": dict(key), "commit": commit, "records": n, "physics_version": version,
                       "evidence": evidence, "golden": diffs})
        left = (time.time() - t0) / i * (len(todo) + len(extra) - i)
        print(f"[{i}/{len(todo) + len(extra)}] {commit and commit[:8]} ({n} records): {evidence} "
              f"(ETA {left / 60:.0f} min)", flush=True)
    doc = {"physics_version": case_io.PHYSICS_VERSION, "golden": os.path.basename(GOLDEN),
           "made_at_commit": case_io.git_commit(), "scenes": scenes}
    case_io.write_atomic(case_io.PHYSICS_HISTORY, json.dumps(doc, indent=1) + "\n")
    print(f"physics_golden.py: wrote {case_io.PHYSICS_HISTORY}")
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="write physics_golden.json from today's code")
    rec.add_argument("--force", action="store_true")
    sub.add_parser("check", help="compare today's golden runs with physics_golden.json")
    rep = sub.add_parser("replay", help="date the records without a physics_version (physics_history.json)")
    rep.add_argument("--results", default=os.path.join(REPO, "results"))
    rep.add_argument("--commit", action="append", default=[], help="also replay this commit's scene code")
    rep.add_argument("--force", action="store_true")
    args = p.parse_args(argv)
    return {"record": cmd_record, "check": cmd_check, "replay": cmd_replay}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
