"""silo.py's file handling under a hostile environment: a full disk (a 64 kB tmpfs), read-only
folders, a corrupt saved fill, two runs into one case folder, and the option refusals that
silo.parse_options gives in plain Python (no YADE launch for those)."""
import json
import os
import subprocess
import sys

import pytest

from conftest import REPO, YADE, requires_yade

import scene.files
import silo
from scene.files import EnvironmentProblem, check_out, write_bytes_atomic
from scene.record import LOCK_NAME, release_lock, take_lock

SILO = REPO / "yade_scripts" / "silo.py"
TINY = ("--cstar", 0, "--particles", 200, "--t-max", 0.3)


def _mount(path, *options):
    """Mount a tmpfs on path (root only); skip the test where mounting is not allowed."""
    path.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join(("size=64k",) + options), "tmpfs", str(path)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip()}); these tests need root")
    return path


@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 kB file system: a full disk."""
    path = _mount(tmp_path / "tiny")
    yield path
    subprocess.run(["umount", str(path)], check=False)


@pytest.fixture
def read_only(tmp_path):
    """A read-only file system (root ignores permission bits, not a read-only mount)."""
    path = _mount(tmp_path / "ro", "ro")
    yield path
    subprocess.run(["umount", str(path)], check=False)


def error_lines(text):
    return [ln for ln in text.splitlines() if ln.startswith("silo.py: error:")]


def leftovers(*folders):
    """Every temporary file left under folders."""
    return [str(p) for f in folders if f.exists() for p in f.rglob("*") if ".tmp" in p.name]


# ----------------------------------------------------------------------------- plain Python
def test_a_write_that_fills_the_disk_leaves_nothing_and_names_the_path(tiny_disk, monkeypatch):
    target = tiny_disk / "snapshots.npz"
    with pytest.raises(EnvironmentProblem, match="disk full"):
        write_bytes_atomic(str(target), b"x" * 200_000)        # refused by the free-space check
    monkeypatch.setattr(scene.files, "check_space", lambda *a: None)      # and by the write itself (ENOSPC)
    with pytest.raises(EnvironmentProblem) as err:
        write_bytes_atomic(str(target), b"x" * 200_000)
    assert str(target) in str(err.value) and "free space there or give --out on another disk" in str(err.value)
    assert list(tiny_disk.iterdir()) == []


def test_read_only_vtk_is_reported_as_vtk(read_only, tmp_path):
    with pytest.raises(ValueError) as err:
        check_out(str(read_only / "vtk"), "--vtk")
    assert str(err.value).startswith(f"--vtk '{read_only / 'vtk'}'") and "is not writable" in str(err.value)


def test_an_out_disk_without_room_is_refused_before_any_work(tiny_disk):
    with pytest.raises(EnvironmentProblem, match=r"--out .*disk full .*free space there"):
        check_out(str(tiny_disk / "case"))


def test_the_lock_of_a_live_run_is_refused_naming_its_pid(tmp_path):
    case = tmp_path / "case"
    lock = take_lock(str(case))
    assert (case / LOCK_NAME).read_text().split()[0] == str(os.getpid())
    with pytest.raises(ValueError, match=rf"being written by another run \(pid {os.getpid()} on "):
        take_lock(str(case))
    release_lock(lock)
    assert not (case / LOCK_NAME).exists()
    release_lock(take_lock(str(case)))                   # free again


def test_a_stale_lock_of_a_dead_run_is_taken_over_with_a_message(tmp_path, capsys):
    case = tmp_path / "case"
    case.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (case / LOCK_NAME).write_text(f"{dead.pid} somehost\n")    # a killed run's lock: no flock on it
    lock = take_lock(str(case))
    assert f"stale lock of pid {dead.pid} on somehost" in capsys.readouterr().out
    assert (case / LOCK_NAME).read_text().split()[0] == str(os.getpid())
    release_lock(lock)


def test_a_lock_held_by_another_process_is_refused(tmp_path):
    case = tmp_path / "case"
    case.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", (
        "import fcntl, os, sys, time\n"
        f"fd = os.open({str(case / LOCK_NAME)!r}, os.O_RDWR | os.O_CREAT)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX); os.write(fd, f'{os.getpid()} elsewhere\\n'.encode())\n"
        "print('held', flush=True); time.sleep(60)\n")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(ValueError, match=rf"pid {holder.pid} on elsewhere"):
            take_lock(str(case))
    finally:
        holder.kill()
        holder.wait()


def _main(argv, capsys):
    """silo.main(argv) in plain Python: (exit status, stderr)."""
    with pytest.raises(SystemExit) as done:
        silo.main([str(a) for a in argv])
    return done.value.code, capsys.readouterr().err


@pytest.mark.parametrize("make_out, args, message", [
    (lambda d: d / "f", (), "is a file, not a folder"),
    (lambda d: d / "f" / "sub", (), "is a file, so no folder can be made under it"),
    (lambda d: "/proc/self/silo-case", (), "is not writable"),
    (lambda d: d / "new", ("--seed", -1), "--seed must be in [0, 4294967295], got -1"),
    (lambda d: d / "new", ("--particles", 20000), "--particles must be in [20, "),
    (lambda d: d / "new", ("--particles", 2.5), "invalid int value: '2.5'"),
    (lambda d: d / "new", ("--cstar", 1.5), "--cstar must be in [0.0, 1.0], got 1.5"),
    (lambda d: d / "new", ("--hopper", "cone"), "--hopper must be one of ('pyramid', 'wedge'), got 'cone'"),
    (lambda d: d / "new", ("--dt", 1e-4), "--dt must be in [1e-08, 4.95"),
    (lambda d: d / "new", ("--cstar", 0.5, "--law", "hertz"), "law 'hertz' has no capillary bridge"),
])
def test_bad_out_and_options_exit_2_before_any_folder(tmp_path, capsys, make_out, args, message):
    (tmp_path / "f").write_text("a file\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    code, err = _main(["--cstar", 0, "--out", make_out(tmp_path), *args], capsys)
    assert code == 2 and message in err.strip().splitlines()[-1], err     # one line (argparse: after its usage)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_help_marks_cstar_required_and_takes_dt_from_params(capsys):
    import params
    with pytest.raises(SystemExit):
        silo.parse_options(["--help"])
    text = capsys.readouterr().out
    cstar = text[text.index("--cstar CSTAR"):text.index("--particles PARTICLES")]
    assert "default" not in cstar
    assert f"[--dt {params.DT:g}]" in text and f"default {params.DT:g} s at --e-scale 1" in " ".join(text.split())
    usage = text.split("Writes")[0]
    assert f"[--law {'|'.join(params.LAWS)}]" in usage and "{" not in usage     # every law, no placeholder
    assert f"to {params.CALIBRATION['wet_law']} (params" in usage                # the wet default law


# ----------------------------------------------------------------------------- real YADE runs
def _silo(*args, timeout=240, env=None):
    """A silo.py run; a hang (the old O.save on a full disk) fails the test at the timeout."""
    cmd = [YADE, "-n", "-j1", "-x", str(SILO), *map(str, args)]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=REPO,
                              env=dict(os.environ, OMP_NUM_THREADS="1", **(env or {})), stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{' '.join(cmd)} did not end in {timeout} s (a full disk must fail, not spin)")


@requires_yade
@pytest.mark.yade
@pytest.mark.parametrize("disk, words", [("tiny_disk", ("disk full", "--fill-cache on another disk")),
                                         ("read_only", ("Read-only file system",))])
def test_unwritable_fill_cache_fails_in_one_line(request, tmp_path, disk, words):
    """A full or read-only --fill-cache folder: exit 1 with one error line, nothing left behind."""
    where = request.getfixturevalue(disk)
    proc = _silo(*TINY, "--seed", 99, "--fill-cache", where / "fills", "--out", tmp_path / "x", timeout=120)
    assert proc.returncode == 1, proc.stderr[-2000:]
    (line,) = error_lines(proc.stderr)
    assert str(where / "fills") in line and all(w in line for w in words) and "Traceback" not in proc.stderr
    assert leftovers(where, tmp_path) == [] and not (tmp_path / "x").exists()


@requires_yade
@pytest.mark.yade
def test_full_out_disk_fails_in_one_line(tiny_disk, tmp_path):
    proc = _silo(*TINY, "--seed", 99, "--fill-cache", tmp_path / "fills", "--out", tiny_disk / "case", timeout=120)
    assert proc.returncode == 1
    (line,) = error_lines(proc.stderr)
    assert str(tiny_disk / "case") in line and "disk full" in line
    assert list(tiny_disk.iterdir()) == []


@requires_yade
@pytest.mark.yade
def test_a_corrupt_fill_is_moved_aside_and_rebuilt_once(tmp_path):
    cache = tmp_path / "fills"
    first = _silo(*TINY, "--seed", 97, "--fill-cache", cache, "--out", tmp_path / "a")
    assert first.returncode == 0, first.stderr[-2000:]
    (fill,) = cache.glob("fill-*.bin.gz")
    assert json.loads(fill.with_name(fill.name[:-len(".bin.gz")] + ".json").read_text())["sha256"]
    fill.write_bytes(fill.read_bytes()[:1000])                     # truncated
    again = _silo(*TINY, "--seed", 97, "--fill-cache", cache, "--out", tmp_path / "b")
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    assert f"saved fill {fill} is corrupt" in again.stdout and "moved aside" in again.stdout
    assert len(list(cache.glob("*.corrupt-*.bin.gz"))) == 1
    assert (tmp_path / "a" / "record.csv").read_bytes() == (tmp_path / "b" / "record.csv").read_bytes()


@requires_yade
@pytest.mark.yade
def test_two_runs_into_one_folder_one_is_refused(tmp_path):
    case = tmp_path / "case"
    env = dict(os.environ, OMP_NUM_THREADS="1", SILO_FILL_CACHE=str(tmp_path / "fills"))
    runs = [subprocess.Popen([YADE, "-n", "-j1", "-x", str(SILO), "--cstar", str(c), "--particles", "200",
                              "--t-max", "0.3", "--seed", "96", "--out", str(case)], cwd=REPO, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
            for c in (0, 0.3)]
    done = [(p.pid, p.wait(timeout=300), p.stderr.read()) for p in runs]
    codes = sorted(rc for _, rc, _ in done)
    assert codes == [0, 2], done
    winner = next(pid for pid, rc, _ in done if rc == 0)
    (line,) = error_lines(next(err for _, rc, err in done if rc == 2))
    assert f"being written by another run (pid {winner} on " in line
    assert json.loads((case / "meta.json").read_text())["status"] == "complete"
    assert not (case / LOCK_NAME).exists()
