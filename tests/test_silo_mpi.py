"""silo.py's --scale and the MPI discharge (yade_scripts/silo_mpi.py, YADE's yade.mpy).

Plain Python: S = 1 leaves the record's geometry and the fill key as they were; a real YADE
build of a small S = 1.5 silo; a tiny mpy run (3 ranks) against one process: same sphere count.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

import pytest

from conftest import FILL_CACHE, REPO, YADE, _run_yade, requires_yade

import params
from scene.geometry import half_widths, max_particles
from scene.options import OPTIONS, validate
from scene.spec import run_inputs

SILO_MPI = REPO / "yade_scripts" / "silo_mpi.py"
MPIEXEC = shutil.which("mpiexec")


def case(**over):
    """A silo.py option set at the OPTIONS defaults (plain Python), validated."""
    opts = argparse.Namespace(**{name: default for name, _, default, _ in OPTIONS}, out="/tmp/unused",
                              force=False)
    opts.cstar = 0.0
    for key, value in over.items():
        setattr(opts, key, value)
    validate(opts, out=False)
    return opts


def test_scale_one_keeps_the_geometry_inputs():
    """S = 1: the geometry inputs are the Fig. 1 values as before --scale existed (no new key)."""
    geometry = run_inputs(case())["geometry"]
    assert geometry == {"outlet_w_m": params.OUTLET_W, "section_w_m": params.SECTION_W,
                        "h_hopper_m": params.H_HOPPER, "h_vertical_m": params.H_VERTICAL,
                        "h_total_m": params.H_TOTAL, "wall_bin_dz_m": params.WALL_BIN_DZ}
    scaled = run_inputs(case(scale=2.0, particles=3000))["geometry"]
    assert scaled["scale"] == 2.0 and scaled["section_w_m"] == pytest.approx(2 * params.SECTION_W)
    assert scaled["outlet_w_m"] == pytest.approx(2 * params.OUTLET_W)
    assert half_widths(0.0, "pyramid", params.OUTLET_W, 1.0) == half_widths(0.0, "pyramid",
                                                                                      params.OUTLET_W)
    assert max_particles(2.0) > 7 * max_particles(1.0)


def test_scale_is_refused_out_of_range():
    with pytest.raises(ValueError, match=r"--scale must be in \[0.5, 4.0\], got 5.0"):
        case(scale=5.0)
    with pytest.raises(ValueError, match="--particles must be in"):
        case(particles=max_particles(1.0) + 1)             # max_particles follows S
    case(scale=1.5, particles=max_particles(1.0) + 1)


BUILD = """
import json, sys
sys.path.insert(0, {here!r})
import argparse
from scene.fill import build
from scene.options import OPTIONS, validate
from scene.spec import resolve
from yade import O
o = argparse.Namespace(**{{n: d for n, _, d, _ in OPTIONS}}, out=None, force=False)
o.cstar, o.particles, o.scale = 0.0, 100, {scale}
validate(o, out=False)
build(resolve(o))
xs = [abs(v[0]) for b in O.bodies if b.shape.__class__.__name__ == "Facet"
      for v in (b.state.pos + b.shape.vertices[k] for k in range(3))]
zs = [b.state.pos[2] for b in O.bodies if b.shape.__class__.__name__ == "Sphere"]
print("RESULT " + json.dumps({{"x_max": max(xs), "n": len(zs), "z_max": max(zs)}}))
"""


@pytest.mark.yade
@requires_yade
def test_scaled_scene_builds(tmp_path):
    """S = 1.5, 100 spheres: built by scene.fill.build; its walls are 1.5 times wider than at S = 1."""
    got = {}
    for scale in (1.0, 1.5):
        script = tmp_path / f"build{scale}.py"
        script.write_text(BUILD.format(here=str(REPO / "yade_scripts"), scale=scale))
        proc = _run_yade(script, timeout=180)           # ~5 s idle; room for a loaded machine
        line = [s for s in proc.stdout.splitlines() if s.startswith("RESULT ")][-1]
        got[scale] = json.loads(line[len("RESULT "):])
    assert got[1.0]["x_max"] == pytest.approx(0.5 * params.SECTION_W, rel=1e-9)
    assert got[1.5]["x_max"] == pytest.approx(1.5 * got[1.0]["x_max"], rel=1e-9)
    assert got[1.5]["n"] == 100 and got[1.5]["z_max"] > 1.5 * params.H_HOPPER


def _summary(stdout):
    line = [s for s in stdout.splitlines() if s.startswith("[silo_mpi] {")][-1]
    return json.loads(line[len("[silo_mpi] "):])


@pytest.mark.yade
@requires_yade
@pytest.mark.skipif(MPIEXEC is None, reason="mpiexec is not installed")
def test_mpy_run_keeps_every_sphere():
    """200 spheres, 60 steps: 3 ranks (master + 2 workers) finish, exit 0, same sphere count as one process.
    About 30 s on an idle 2-core machine (the fill ~10 s of it); timeouts leave room for a loaded one."""
    args = ["--particles", 200, "--seed", 2, "--steps", 60, "--chunk", 30]
    _run_yade(SILO_MPI, *args, "--prepare", timeout=240)           # the fill, once (cached)
    one = _summary(_run_yade(SILO_MPI, *args, timeout=120).stdout)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
               PYTHONDONTWRITEBYTECODE="1", SILO_FILL_CACHE=os.environ.get("SILO_FILL_CACHE", str(FILL_CACHE)))
    cmd = [MPIEXEC, "--oversubscribe", "-n", "3", YADE, "-n", "-j1", "-x", str(SILO_MPI), *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=REPO, env=env,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    par = _summary(proc.stdout)
    assert par["ranks"] == 3 and par["mode"] == "mpy"
    assert par["conserved"] and one["conserved"]
    assert par["spheres_end"] + par["erased"] == one["spheres_end"] + one["erased"] == 200
    assert par["spheres_end"] == one["spheres_end"]
