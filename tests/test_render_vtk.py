"""ParaView renders the README's steps (yade_scripts/render_vtk.py under pvbatch on an Xvfb of its
own): a 200-sphere series of a real short silo.py --vtk run gives a PNG per requested frame that is
not blank, shows the silo's outline where the camera puts it, and is coloured by speed (fast
spheres, near the outlet, warmer than slow ones); on a frame with one known sphere the glyph's
radius in pixels is the sphere's radius to 10 %. Needs paraview, python3-paraview and xvfb
(`make paraview-test` installs them)."""
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from matplotlib import image

from conftest import REPO, _run_yade, read_vtu, requires_yade

SCRIPT = REPO / "yade_scripts" / "render_vtk.py"
SILO = REPO / "yade_scripts" / "silo.py"
MISSING = [b for b in ("pvbatch", "Xvfb") if shutil.which(b) is None]
needs_paraview = pytest.mark.skipif(bool(MISSING), reason=f"ParaView is not installed ({', '.join(MISSING)} "
                                                          f"missing; `make paraview-test` installs paraview, "
                                                          f"python3-paraview and xvfb)")
W, H = 500, 1000
VIEW_H = 0.88                           # m: the default, 1.1 x the 0.8 m of the facets


def render(series, out, *args, check=True):
    proc = subprocess.run([sys.executable, str(SCRIPT), str(series), "--out", str(out), "--size", f"{W}x{H}",
                           *map(str, args)], capture_output=True, text=True, timeout=600, cwd=REPO)
    if check and proc.returncode != 0:
        pytest.fail(f"render_vtk.py exited {proc.returncode}\n{proc.stdout}\n{proc.stderr[-3000:]}")
    return proc


def camera(stdout):
    """(z centre of the view, px per m) from the script's camera line."""
    m = re.search(r"z \[([-\d.]+), ([-\d.]+)\] m; .* view height ([\d.]+) m = ([\d.]+) px/m", stdout)
    z0, z1, height, ppm = map(float, m.groups())
    assert ppm == pytest.approx(H / height, rel=1e-3)
    return (z0 + z1) / 2, ppm


def rgb(png):
    return (image.imread(png)[..., :3] * 255).round().astype(int)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A real 200-sphere discharge with a VTK frame every 0.02 s simulated."""
    root = tmp_path_factory.mktemp("render")
    _run_yade(SILO, "--cstar", 0, "--particles", 200, "--t-max", 0.3, "--out", root / "case",
              "--vtk", root / "series", "--vtk-every", 0.02, timeout=600)
    return root


@needs_paraview
@requires_yade
@pytest.mark.yade
@pytest.mark.slow
def test_render_real_series(run):
    spheres = sorted((run / "series").glob("silo-spheres.*.vtu"), key=lambda p: int(p.name.split(".")[1]))
    speeds = [np.linalg.norm(read_vtu(p)[1]["linVelVec"], axis=1) for p in spheres]
    vmax = max(s.max() for s in speeds)
    # the frame with the widest mix of slow (< vmax / 4: blue) and fast (> 0.6 vmax: warm) spheres
    mid = max(range(len(spheres)), key=lambda i: min(np.mean(speeds[i] < vmax / 4), np.mean(speeds[i] > 0.6 * vmax)))
    assert 0 < mid < len(spheres) - 1
    proc = render(run / "series", run / "f.png", "--frame", 0, "--frame", mid, "--frame", "last")
    pngs = {i: run / f"f.{i:04d}.png" for i in (0, mid, len(spheres) - 1)}
    assert sorted(run.glob("f*.png")) == sorted(pngs.values())               # a PNG per requested frame
    assert proc.stdout.count("render_vtk: wrote") == 3 and f"[0, {vmax:.4g}] m/s" in proc.stdout
    zc, ppm = camera(proc.stdout)
    assert ppm == pytest.approx(H / VIEW_H, rel=1e-3)

    a = rgb(pngs[mid])
    assert a.shape == (H, W, 3)
    bg = a[2, 2]
    differs = np.abs(a - bg).max(axis=-1) > 15
    assert 0.05 < differs.mean() < 0.5                                       # not blank, not all walls

    # the silo's outline: its width at three heights, from meta.json's geometry (the outlet at z = 0)
    geo = json.loads((run / "case" / "meta.json").read_text())["inputs"]["geometry"]
    section, outlet, h_hop = geo["section_w_m"], geo["outlet_w_m"], geo["h_hopper_m"]
    for z, width in ((0.5, section), (h_hop + 0.05, section), (h_hop / 2, (outlet + section) / 2)):
        row = int(round(H / 2 - (z - zc) * ppm))
        cols = np.nonzero(differs[row, :int(W * 0.7)])[0]                    # left of the colour bar
        assert (cols.max() - cols.min() + 1) / ppm == pytest.approx(width, abs=3 / ppm), z
        assert abs((cols.max() + cols.min()) / 2 - W / 2) <= 2               # centred: x = 0 in the middle
    assert not differs[int(round(H / 2 - (0.8 + 0.01 - zc) * ppm)), :int(W * 0.7)].any()   # nothing above the top

    # colours vary with speed: blue (slow) and warm (fast) spheres, the fast ones lower (the outlet)
    R, B = a[..., 0], a[..., 2]
    sphere = (a.max(axis=-1) - a.min(axis=-1) > 40)
    sphere[:, int(W * 0.7):] = False
    # (the lighting desaturates the map: spheres at rest render with B - R of 41-74, not the map's 133)
    blue, warm = sphere & (B - R > 30), sphere & (R - B > 20)
    assert blue.sum() > 20 and warm.sum() > 20, (blue.sum(), warm.sum())
    assert np.nonzero(warm)[0].mean() > np.nonzero(blue)[0].mean() + 5       # image rows grow downwards


KNOWN = """<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
 <UnstructuredGrid><Piece NumberOfPoints="1" NumberOfCells="1">
  <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 {z}</DataArray></Points>
  <Cells><DataArray type="Int32" Name="connectivity" format="ascii">0</DataArray>
   <DataArray type="Int32" Name="offsets" format="ascii">1</DataArray>
   <DataArray type="UInt8" Name="types" format="ascii">1</DataArray></Cells>
  <PointData><DataArray type="Float64" Name="radii" format="ascii">{r}</DataArray>
   <DataArray type="Float64" Name="linVelVec" NumberOfComponents="3" format="ascii">0 0 -1</DataArray></PointData>
 </Piece></UnstructuredGrid>
</VTKFile>
"""


@needs_paraview
@requires_yade
@pytest.mark.yade
@pytest.mark.slow
def test_glyph_radius_is_the_sphere_radius(run, tmp_path):
    """One sphere of radius 20 mm (the top of the colour range: red) in the middle of the real
    silo's walls, seen with 1000 px over 0.3 m: its disk has a radius of 66.7 px."""
    facets = sorted((run / "series").glob("silo-facets.*.vtu"))
    series = tmp_path / "known"
    series.mkdir()
    shutil.copy(facets[0], series / "silo-facets.0.vtu")
    r = 0.02
    (series / "silo-spheres.0.vtu").write_text(KNOWN.format(z=0.4, r=r))
    proc = render(series, tmp_path / "known.png", "--view-height", 0.3)
    zc, ppm = camera(proc.stdout)
    assert zc == pytest.approx(0.4) and ppm == pytest.approx(H / 0.3, rel=1e-3)
    a = rgb(tmp_path / "known.png")
    red = (a[..., 0] - a[..., 1] > 25) & (a[..., 0] - a[..., 2] > 15)         # lit (166,61,77) to shaded (95,60,65)
    red[:, int(W * 0.7):] = False                                            # not the colour bar
    rows, cols = np.nonzero(red)
    assert abs((rows.max() + rows.min()) / 2 - H / 2) <= 2 and abs((cols.max() + cols.min()) / 2 - W / 2) <= 2
    r_px = ((rows.max() - rows.min() + 1) + (cols.max() - cols.min() + 1)) / 4
    assert r_px == pytest.approx(r * ppm, rel=0.10), (r_px, r * ppm)


def test_bad_series_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--out", str(tmp_path / "x.png")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and not (tmp_path / "x.png").exists()
    assert proc.stderr.splitlines()[-1] == (f"render_vtk.py: error: {tmp_path}: no silo-spheres.<iteration>.vtu "
                                            f"(write them with silo.py --vtk {tmp_path})")
