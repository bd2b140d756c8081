"""Every shell command and Python snippet of the README and of docs/*.md runs. Commands that run DEM for minutes
or hours run with tiny sizes instead; the few that cannot be made small are skipped, each with
its reason below. A command the tables below do not know fails the test (classify it)."""
import re
import shlex
import subprocess
import sys

import pytest

from conftest import FILL_CACHE, REPO, YADE

#: the README and the pages it links under docs/: their commands are the user's
README = "\n".join(p.read_text() for p in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))])
SH = [ln.strip() for block in re.findall(r"```sh\n(.*?)```", README, re.S)
      for ln in block.replace("\\\n", " ").splitlines()            # a trailing backslash continues the line
      if ln.strip() and not ln.strip().startswith("#")]
PY = re.findall(r"```python\n(.*?)```", README, re.S)

#: commands not run, and why
SKIP = {
    "make figures": "would rewrite the committed results/ of this checkout (interrupting it: test_makefile.py)",
    "make test": "this test is part of it",
    "make setup": "installs Debian packages and the venv: .ci/run runs it before the tests, on a clean machine",
    ".venv/bin/python yade_scripts/sweep.py run yade_scripts/sweep.table --out results/dem --workers 2":
        "the whole c* sweep: hours of DEM (tests/test_sweep_dask.py runs the runner on tiny tables)",
    **{f".venv/bin/python yade_scripts/sweep.py run yade_scripts/tables/{table} --out results/{out}":
       "a campaign: hours of DEM (tests/test_sweep_dask.py runs the runner on tiny tables)"
       for table, out in (("wall-bridge-every-k5.table", "wall-bridge-every"), ("stiffness-dry.table", "stiffness"),
                          ("stiffness-vw.table", "stiffness"))},
}
#: plain-Python commands that read committed records and print (run as they are)
READERS = (".venv/bin/python -m fracosc", ".venv/bin/python -m bench.dem_")
#: the README's Slurm and ParaView walk-throughs: run for real by `make slurm-test` (tests/test_slurm_cluster.py)
#: and `make paraview-test` (tests/test_render_vtk.py), which install what they need; `make test` does not
SLURM_PARAVIEW = ("make paraview-setup", "python3 yade_scripts/render_vtk.py", "make slurm-setup",
                  "yade_scripts/slurm/local_cluster.sh", "export SLURM_CONF=", "sinfo", "squeue",
                  ".venv/bin/python yade_scripts/sweep.py run yade_scripts/slurm/tiny.table")
#: DEM commands run with tiny sizes into a scratch folder ({tmp}): (prefix, replacement)
TINY = {
    "yade_scripts/yade-noremote -n -x yade_scripts/silo.py --cstar 0.25 --t-max 8 --out /tmp/silo-cstar-0.25":
        "yade_scripts/yade-noremote -n -j1 -x yade_scripts/silo.py --cstar 0.25 --particles 200 --t-max 0.3 --out {tmp}/case",
    "yade_scripts/yade-noremote -n -j1 -x yade_scripts/silo.py --cstar 0 --particles 200 --t-max 2 --out /tmp/silo-vtk-case --vtk /tmp/silo-vtk":
        "yade_scripts/yade-noremote -n -j1 -x yade_scripts/silo.py --cstar 0 --particles 200 --t-max 0.3 --out {tmp}/vtk-case "
        "--vtk {tmp}/vtk",
    "yade_scripts/yade-noremote -n -j1 -x yade_scripts/silo.py --cstar 0.75 --force-factor 14 --law viscel-cap --walls wet "
    "--vib-gamma 0.2 --vib-freq 30 --particles 200 --t-max 1 --out /tmp/silo-bridge-model":
        "yade_scripts/yade-noremote -n -j1 -x yade_scripts/silo.py --cstar 0.75 --force-factor 14 --law viscel-cap --walls wet "
        "--vib-gamma 0.2 --vib-freq 30 --particles 200 --t-max 0.1 --out {tmp}/bridge-model",
}


def _strip(cmd):
    """The command without its trailing comment, runs of blanks as one."""
    return " ".join(cmd.split("  #")[0].split())


def test_the_readme_has_commands_and_a_snippet():
    assert len(SH) >= 5 and PY


@pytest.mark.parametrize("cmd", [_strip(c) for c in SH])
@pytest.mark.slow
def test_readme_command_runs(cmd, tmp_path):
    if cmd in SKIP:
        pytest.skip(SKIP[cmd])
    if cmd.startswith(SLURM_PARAVIEW):
        pytest.skip("run for real by make slurm-test / make paraview-test, which install Slurm / ParaView")
    if cmd.startswith(("yade ", "yade_scripts/yade-noremote ")):
        if YADE is None:
            pytest.skip("yade is not installed")
        assert cmd in TINY, f"a README YADE command with no tiny version in this test: {cmd}"
        cmd = TINY[cmd].format(tmp=tmp_path)
        args = shlex.split(cmd)
        env = {"SILO_FILL_CACHE": str(FILL_CACHE)}     # the session's saved fills: a fill made once is loaded
    elif cmd.startswith(READERS):
        args, env = shlex.split(cmd), {}
    else:
        pytest.fail(f"README command not classified by this test: {cmd}")
    import os
    proc = subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, OMP_NUM_THREADS="1", **env), stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"


@pytest.mark.parametrize("snippet", PY)
@pytest.mark.slow
def test_readme_python_snippet_runs(snippet):
    proc = subprocess.run([sys.executable, "-c", snippet], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
