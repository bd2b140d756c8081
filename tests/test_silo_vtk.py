"""silo.py --vtk: a tiny real scene writes a ParaView series that a plain XML reader
can decode (YADE's VTKRecorder: base64 'appended' arrays, zlib-compressed blocks behind a
UInt32 header), and the record is the same with and without it."""
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import REPO, _run_yade, read_vtu, requires_yade

SILO = REPO / "yade_scripts" / "silo.py"
ARGS = ("--cstar", 0, "--particles", 200, "--seed", 3, "--t-max", 2)
import params

EVERY_S, DT_S = 0.04, params.DT          # the case runs at silo.py's default time step
@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The same tiny dry case without and with --vtk (one thread, the session's fill cache)."""
    root = tmp_path_factory.mktemp("vtk")
    _run_yade(SILO, *ARGS, "--out", root / "plain", timeout=400)
    _run_yade(SILO, *ARGS, "--out", root / "vtk", "--vtk", root / "series", "--vtk-every", EVERY_S, timeout=400)
    return root


@requires_yade
@pytest.mark.yade
def test_vtk_series_is_readable(pair):
    series = pair / "series"
    meta = json.loads((pair / "vtk" / "meta.json").read_text())
    files = sorted(series.glob("*.vtu"))
    assert meta["vtk"] == {"folder": str(series), "every_s": EVERY_S, "files": len(files)}
    spheres = sorted(series.glob("silo-spheres.*.vtu"), key=lambda p: int(p.name.split(".")[1]))
    facets = sorted(series.glob("silo-facets.*.vtu"))
    assert len(spheres) == len(facets) >= 2 and len(files) == 2 * len(spheres)
    steps = np.diff([int(p.name.split(".")[1]) for p in spheres])
    assert set(steps) == {round(EVERY_S / DT_S)}                      # every --vtk-every simulated s

    piece, a = read_vtu(spheres[0])                                   # at the opening
    record = (pair / "vtk" / "record.csv").read_text().splitlines()
    n0 = int(dict(zip(record[0].split(","), record[1].split(",")))["n_in_silo"])
    assert int(piece["NumberOfPoints"]) == meta["n_particles"] == n0 == 200
    assert a["Points"].shape == (200, 3) and a["radii"].shape == (200, 1) and a["linVelVec"].shape == (200, 3)
    assert a["radii"].min() == pytest.approx(a["radii.range"][0]) and a["radii"].max() == pytest.approx(a["radii.range"][1])
    assert 0.0025 < a["radii"].min() and a["radii"].max() < 0.0045     # the PSD's radii (m)
    assert np.allclose(np.linalg.norm(a["linVelVec"], axis=1), a["linVelLen"][:, 0])
    assert np.all(np.abs(a["Points"][:, :2]) < 0.0365) and a["Points"][:, 2].min() > 0   # inside the section
    assert len(np.unique(a["id"])) == 200

    # the snapshot's opening frame is the same spheres: each has a VTK point at its centre, same radius
    with np.load(pair / "vtk" / "snapshots.npz") as snap:
        frame = snap["frame0"]
    d = np.linalg.norm(frame[:, None, :3] - a["Points"][None, :, :], axis=-1)
    nearest = d.argmin(axis=1)
    assert len(frame) > 10 and d.min(axis=1).max() < 1e-3
    assert np.allclose(frame[:, 3], a["radii"][nearest, 0], rtol=1e-5)

    piece, f = read_vtu(facets[0])
    assert int(piece["NumberOfCells"]) > 0 and f["Points"].shape == (3 * int(piece["NumberOfCells"]), 3)
    assert set(f["types"][:, 0]) == {5}                               # VTK_TRIANGLE


@requires_yade
@pytest.mark.yade
def test_vtk_changes_nothing_in_the_record(pair):
    plain, vtk = pair / "plain", pair / "vtk"
    assert (vtk / "record.csv").read_bytes() == (plain / "record.csv").read_bytes()
    assert (vtk / "snapshots.npz").read_bytes() == (plain / "snapshots.npz").read_bytes()
    assert (vtk / "wall_stress.csv").read_bytes() == (plain / "wall_stress.csv").read_bytes()
    a, b = (json.loads((p / "meta.json").read_text()) for p in (plain, vtk))
    assert "vtk" not in a and "vtk" in b
    timing = re.compile(r"(wall|cpu|per_s|fraction|fill_made_here|fill_saved)")
    same = lambda m: {k: v for k, v in m.items() if k not in ("vtk", "case") and not timing.search(k)}  # noqa: E731
    # the one other difference: meta's engine list names the recorder that ran
    assert [e for e in b["engines"] if e != "VTKRecorder"] == a["engines"] and "VTKRecorder" in b["engines"]
    a.pop("engines"), b.pop("engines")
    for m in (a, b):                    # and the VTK options given, in the options and in the case spec
        for group, keys in ((m["options"], ("vtk", "vtk_every")), (m["case_spec"]["record"], ("vtk", "vtk_every_s"))):
            for key in keys:
                group.pop(key)
    assert same(a) == same(b)


@requires_yade
@pytest.mark.yade
@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("mount") is None, reason="mounts a small tmpfs (root)")
def test_a_disk_that_fills_during_vtk_output_ends_the_run_with_one_line(tmp_path):
    """A 2 MiB tmpfs for --vtk fills after a few dozen frames: one line naming --vtk, exit 1, no VTK
    error flood, no record (the check before each chunk of discharge stops the run before VTK's writer fails)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)]).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        proc = _run_yade(SILO, "--cstar", 0, "--particles", 200, "--seed", 3, "--t-max", 3, "--out", tmp_path / "case",
                         "--vtk", disk / "series", "--vtk-every", 0.001, check=False, timeout=400)
        frames = len(list((disk / "series").glob("*.vtu")))
    finally:
        subprocess.run(["umount", str(disk)])
    errors = [ln for ln in proc.stderr.splitlines() if "error" in ln.lower()]
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert len(errors) == 1 and errors[0].startswith(f"silo.py: error: --vtk {disk / 'series'}: disk full"), errors
    assert frames > 10 and not (tmp_path / "case" / "meta.json").exists()
