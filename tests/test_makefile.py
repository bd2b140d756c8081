"""`make figures` interrupted while it publishes its outputs deletes none of the committed
ones (make removes the targets of an interrupted recipe unless they are precious), and the
analysis outputs' prerequisites follow the import graph: touching a module rebuilds every output
whose entry imports it."""
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO
from test_import_graph import closure, import_graph, modules

STUB = '''#!{python}
"""Stands in for `python -m analysis`: republishes every output (same bytes, new mtime) as the
analysis does (a rename each), then waits to be interrupted."""
import os, sys, time
for path in open("outputs.txt").read().split():
    tmp = path + ".stub-tmp"
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        dst.write(src.read())
    os.replace(tmp, path)
print("publishing", flush=True)
time.sleep(120)
'''


def copy_tree(tree):
    """(tree, venv): a copy of what the Makefile's analysis rules read, at `tree`, and an empty venv folder."""
    for name in ("analysis", "fracosc", "results", "figures", "yade_scripts"):
        shutil.copytree(REPO / name, tree / name, ignore=shutil.ignore_patterns("__pycache__", ".cache"))
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy2(REPO / name, tree / name)
    venv = tree / "venv"
    venv.mkdir()
    return tree, venv


def test_sigterm_while_publishing_keeps_every_committed_output(tmp_path):
    if shutil.which("make") is None:
        import pytest
        pytest.skip("make is not installed")
    tree, venv = copy_tree(tmp_path / "repo")
    (venv / ".stamp-setup").touch()                        # setup done
    os.utime(tree / "analysis" / "alpha" / "fitting.py")             # a source newer than the outputs
    outputs = subprocess.run(["make", "-s", "-p", "-n", "figures", f"VENV={venv}"], cwd=tree, text=True,
                             capture_output=True).stdout
    line = next(ln for ln in outputs.splitlines() if ln.startswith("FIGURE_OUTPUTS :="))
    files = line.split(":=", 1)[1].split()
    assert "results/report.md" in files and len(files) >= 10
    (tree / "outputs.txt").write_text("\n".join(files))
    before = {f: (tree / f).read_bytes() for f in files}
    stub = tmp_path / "stub-python"
    stub.write_text(STUB.format(python=sys.executable))
    stub.chmod(0o755)
    make = subprocess.Popen(["make", "figures", f"VENV={venv}", f"PY={stub}"], cwd=tree, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        for text in make.stdout:
            if text.strip() == "publishing":
                break
        else:
            raise AssertionError(f"make ended before publishing (exit {make.wait()})")
        os.killpg(make.pid, signal.SIGTERM)
        rest = make.communicate(timeout=60)[0]
    finally:
        if make.poll() is None:
            os.killpg(make.pid, signal.SIGKILL)
    assert make.returncode != 0
    missing = [f for f in files if not (tree / f).exists()]
    assert not missing, f"make deleted {missing}\n{rest}"
    assert {f: (tree / f).read_bytes() for f in files} == before


#: each analysis recipe of the Makefile: the entry module it runs, and one output of its group
ENTRIES = {"analysis.__main__": "results/report.md", "analysis.bridge_model.__main__": "results/bridge_model.md",
           "analysis.jenike.__main__": "results/jenike.md", "analysis.findings.__main__": "results/FINDINGS.md"}
#: which recipe a `make -n` line is, by the module it runs
RECIPES = {"-m analysis --results": "analysis.__main__", "-m analysis.bridge_model ": "analysis.bridge_model.__main__",
           "-m analysis.jenike --shear": "analysis.jenike.__main__", "-m analysis.findings ": "analysis.findings.__main__"}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A copy of the tree in which every analysis output is newer than every source and input."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    tree, venv = copy_tree(tmp_path_factory.mktemp("built") / "repo")
    (venv / ".stamp-setup").touch()
    new = time.time() - 86400.0            # outputs a day old, sources and inputs two: in the past, so a
    old = new - 86400.0                    # remade output is newer than what reads it
    for path in tree.rglob("*"):
        if path.is_file():
            os.utime(path, (old, old))
    # in the order make builds them: the bridge model, Jenike (reads its summary), the report (quotes both), FINDINGS
    outputs = _variable(tree, venv, "BRIDGE_OUTPUTS") + _variable(tree, venv, "JENIKE_OUTPUTS") \
        + _variable(tree, venv, "FIGURE_OUTPUTS") + _variable(tree, venv, "FINDINGS")
    for i, out in enumerate(outputs):
        os.utime(tree / out, (new + i, new + i))
    for out in _variable(tree, venv, "FINDINGS"):
        os.utime(tree / out, (new + 600, new + 600))
    return tree, venv


def _variable(tree, venv, name):
    dump = subprocess.run(["make", "-s", "-p", "-n", "figures", f"VENV={venv}"], cwd=tree, text=True,
                          capture_output=True).stdout
    line = next(ln for ln in dump.splitlines() if ln.startswith(f"{name} :="))
    return line.split(":=", 1)[1].split()


def _would_run(tree, venv, touched=None):
    """The analysis recipes `make -n figures` would run (touched: as if that file had just changed)."""
    cmd = ["make", "-n", "figures", f"VENV={venv}"] + ([f"--what-if={touched}"] if touched else [])
    out = subprocess.run(cmd, cwd=tree, text=True, capture_output=True)
    assert out.returncode == 0, out.stderr
    return {entry for line in out.stdout.splitlines() for key, entry in RECIPES.items() if key in line}


def test_every_analysis_output_is_current_in_the_built_tree(built):
    assert _would_run(*built) == set()


def test_touching_a_module_rebuilds_every_output_that_imports_it(built):
    tree, venv = built
    edges, _ = import_graph(tree)
    users = {}
    for entry in ENTRIES:
        for module in closure(edges, entry):
            users.setdefault(module, set()).add(entry)
    missed = {}
    for module, path in modules(tree).items():
        expected = users.get(module, set())
        ran = _would_run(tree, venv, path.relative_to(tree))
        if not expected <= ran:
            missed[str(path.relative_to(tree))] = sorted(expected - ran)
    assert missed == {}


def test_an_output_rebuilds_what_reads_it(built):
    """FINDINGS reads every other output, Jenike the bridge-model summary (make -n shows one step:
    a remade grouped target is not taken as changed by a dry run)."""
    tree, venv = built
    for out in ("results/report.md", "results/bridge_model_summary.json", "results/jenike.md"):
        assert "analysis.findings.__main__" in _would_run(tree, venv, out), out
    assert "analysis.jenike.__main__" in _would_run(tree, venv, "results/bridge_model_summary.json")
    assert "analysis.__main__" in _would_run(tree, venv, "results/jenike_summary.json")      # the index quotes it


def test_touching_fracosc_rebuilds_every_analysis_output(built):
    tree, venv = built
    assert _would_run(tree, venv, "fracosc/scheme.py") == set(ENTRIES)
