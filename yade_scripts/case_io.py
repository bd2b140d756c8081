"""What every script that writes or reads a case shares: the sweep-table reader, the atomic writer
and the provenance (git commit, sha256 of the scripts as run).

Standard library only: imported by the YADE scripts (silo.py, silo_mpi.py, shear_box.py), by plain
python3 (sweep.py, calibration.py) and by the analysis (records.py, transition.py). From the shell:

    python3 yade_scripts/case_io.py cases TABLE     the `description` column of TABLE, one a line

Table format (sweep.table, yade-batch): '#' comment lines and blank lines are skipped; the first
other line is the header of column names; each further line is one row of cells split on
whitespace, and a cell '=' repeats the cell above it.
"""
import contextlib
import fcntl
import hashlib
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
#: the scene code whose sha256 a silo record carries (meta.json scripts_sha256): provenance of the
#: bytes that ran; staleness is decided by the physics version below, not by these bytes
SCENE_SCRIPTS = ("silo.py", "params.py", "wall_bridges.py",
                 *(f"scene/{name}.py" for name in ("__init__", "files", "options", "spec", "geometry", "laws",
                                                   "fill", "measures", "record", "run")))

#: The version of the scene's physics: what a run computes from its inputs. A record made under
#: another version is stale. Bump it when a change of the scene code changes the golden runs
#: (physics_golden.py; tests/test_physics_golden.py fails until the golden file is rerecorded),
#: and say in PHYSICS_CHANGES what changed. A change that leaves the golden runs identical (a
#: refactor, a message, a new option off by default) keeps the version.
PHYSICS_VERSION = 1
PHYSICS_CHANGES = {1: "the scene physics of main 1eae470 (2026-12-23), pinned by the golden runs"}
#: records made before meta.json carried physics_version: the version of the scene code that made
#: them, by its scripts_sha256, as replaying the golden runs with that code found (physics_golden.py)
PHYSICS_HISTORY = os.path.join(HERE, "physics_history.json")


#: the command every YADE run of the project starts: yade's launcher imported as a module, so that it
#: opens no telnet console and no XML-RPC server (yade-noremote's docstring); $SILO_YADE overrides it
YADE_NOREMOTE = os.path.join(HERE, "yade-noremote")


def yade_command():
    """[argv prefix] that runs a YADE script with no network listener: $SILO_YADE (split on spaces), else
    yade_scripts/yade-noremote. Followed by the launcher's own options (-n, -jN, -x) and the script."""
    return os.environ.get("SILO_YADE", YADE_NOREMOTE).split()


#: keys of a record's inputs whose value is a sentence of provenance (where a value came from), not an
#: input: records that differ only there were made with the same inputs
PROSE_KEYS = ("source",)


def without_prose(inputs):
    """inputs (a JSON-like dict) with the PROSE_KEYS removed at every depth."""
    if isinstance(inputs, dict):
        return {k: without_prose(v) for k, v in inputs.items() if k not in PROSE_KEYS}
    if isinstance(inputs, list):
        return [without_prose(v) for v in inputs]
    return inputs


def same_inputs(a, b):
    """True when two inputs dicts set the same values (their PROSE_KEYS aside)."""
    return without_prose(a) == without_prose(b)


def _scene_key(scripts):
    """The scene-code key of a scripts_sha256 dict: its SCENE_SCRIPTS entries, sorted."""
    return tuple(sorted((k, v) for k, v in (scripts or {}).items() if k in SCENE_SCRIPTS))


def physics_history(path=PHYSICS_HISTORY):
    """{scene key: history entry} of PHYSICS_HISTORY (empty when the file is absent)."""
    try:
        with open(path) as f:
            entries = json.load(f)["scenes"]
    except FileNotFoundError:
        return {}
    return {_scene_key(e["scripts_sha256"]): e for e in entries}


def record_physics(meta, history=None):
    """(physics version or None, how it is known) of a record's meta.json: its own physics_version,
    else the version its scene code replayed to (PHYSICS_HISTORY), else (None, why not)."""
    if meta.get("physics_version") is not None:
        return meta["physics_version"], "recorded in meta.json"
    history = physics_history() if history is None else history
    entry = history.get(_scene_key(meta.get("scripts_sha256")))
    if entry is None:
        return None, "made by scene code whose physics was never replayed (no physics_version, scripts_sha256 not in yade_scripts/physics_history.json)"
    return entry.get("physics_version"), entry["evidence"]


def physics_known(meta, history=None):
    """True when the physics version that made a record is known: recorded in its meta.json, or found by
    replaying its scene code (PHYSICS_HISTORY), whatever the verdict."""
    if meta.get("physics_version") is not None:
        return True
    history = physics_history() if history is None else history
    return _scene_key(meta.get("scripts_sha256")) in history


def staleness(meta, history=None):
    """None when a record was made under today's PHYSICS_VERSION, else the reason it is stale (one line)."""
    version, how = record_physics(meta, history)
    if version == PHYSICS_VERSION:
        return None
    if version is None:
        return f"stale: {how}"
    return f"stale: made under physics version {version}, today's is {PHYSICS_VERSION} ({how})"


class TableError(ValueError):
    """A table that cannot be read: the message names the file and line."""


def read_rows(path, check_header=None):
    """(header line number, header, [(line number, {column: cell})]) of a table; '=' cells
    repeat the row above. check_header(line number, header) is called before any row is read.
    TableError for a missing file, no header, or a row whose cell count is not the header's."""
    try:
        with open(path) as f:
            text = f.read()
    except OSError as err:
        raise TableError(f"{path}: cannot read the table ({err.strerror})") from err
    lines = [(i, s.split()) for i, s in enumerate(text.splitlines(), 1)
             if s.strip() and not s.lstrip().startswith("#")]
    if not lines:
        raise TableError(f"{path}: no header line")
    (hline, header), rows, prev = lines[0], [], {}
    if check_header is not None:
        check_header(hline, header)
    for line, cells in lines[1:]:
        if len(cells) != len(header):
            raise TableError(f"{path}:{line}: {len(cells)} cells for the {len(header)} columns {header}")
        prev = {c: (prev.get(c, v) if v == "=" else v) for c, v in zip(header, cells)}
        rows.append((line, prev))
    return hline, header, rows


def table_cases(path):
    """Case names (the `description` column) of a table; [] when it is absent, unreadable or
    has no such column."""
    try:
        _, header, rows = read_rows(path)
    except TableError:
        return []
    return [row["description"] for _, row in rows] if "description" in header else []


def write_atomic(path, data, publish=True, tmp=None):
    """Write `data` (str or bytes) to a temporary name (`tmp`, default path + '.tmp'), fsync it and
    rename it to `path`, so a reader sees the old file or the whole new one (publish=False: write
    `path` itself, which is then the temporary name). Anything raised on the way (a full disk,
    Ctrl-C) removes the partial file and is raised again. Returns path."""
    given, path = path, os.fspath(path)
    tmp = path if not publish else os.fspath(tmp) if tmp is not None else path + ".tmp"
    try:
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        if publish:
            os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    return given


#: the case folder's writer lock of silo.py (its take_lock: an flock on this file holding "pid host")
SILO_LOCK = ".silo.lock"


def lock_holder(folder):
    """"pid host" of the live run that holds folder/.silo.lock (flocked), else None (no lock
    file, or the file of a run that died)."""
    try:
        fd = os.open(os.path.join(folder, SILO_LOCK), os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return None
    except BlockingIOError:
        return os.read(fd, 200).decode(errors="replace").strip() or "?"
    finally:
        os.close(fd)


def git_commit(repo=REPO):
    """HEAD commit of the repository, read from .git (no shell-out; a `git worktree` checkout,
    whose .git is a file naming its gitdir, too); None if unknown."""
    git = os.path.join(repo, ".git")
    try:
        if os.path.isfile(git):                          # worktree: "gitdir: <path>"
            git = open(git).read().split("gitdir:", 1)[1].strip()
        common = git
        if os.path.exists(os.path.join(git, "commondir")):
            common = os.path.normpath(os.path.join(git, open(os.path.join(git, "commondir")).read().strip()))
        head = open(os.path.join(git, "HEAD")).read().strip()
        if not head.startswith("ref:"):
            return head
        ref = head.split(None, 1)[1]
        for base in (git, common):
            if os.path.exists(os.path.join(base, ref)):
                return open(os.path.join(base, ref)).read().strip()
        for line in open(os.path.join(common, "packed-refs")):
            if line.strip().endswith(ref):
                return line.split()[0]
    except (OSError, IndexError):
        return None
    return None


def scripts_sha256(names, folder=HERE):
    """{name: sha256 hex} of the files `names` in `folder` (the scripts as run)."""
    out = {}
    for name in names:
        with open(os.path.join(folder, name), "rb") as f:
            out[name] = hashlib.sha256(f.read()).hexdigest()
    return out


def provenance(scripts=()):
    """{'git_commit', 'scripts_sha256'} of a run (scripts: file names in yade_scripts/)."""
    return {"git_commit": git_commit(), "scripts_sha256": scripts_sha256(scripts)}


def main(argv):
    if len(argv) != 2 or argv[0] != "cases":
        print("usage: python3 yade_scripts/case_io.py cases TABLE", file=sys.stderr)
        return 2
    for name in table_cases(argv[1]):
        print(name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
