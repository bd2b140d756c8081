"""`make figures` interrupted while it publishes its outputs deletes none of the committed
ones (make removes the targets of an interrupted recipe unless they are precious)."""
import os
import shutil
import signal
import subprocess
import sys

from conftest import REPO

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


def test_sigterm_while_publishing_keeps_every_committed_output(tmp_path):
    if shutil.which("make") is None:
        import pytest
        pytest.skip("make is not installed")
    tree = tmp_path / "repo"
    for name in ("analysis", "fracosc", "results", "figures", "yade_scripts"):
        shutil.copytree(REPO / name, tree / name, ignore=shutil.ignore_patterns("__pycache__", ".cache"))
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy2(REPO / name, tree / name)
    venv = tree / "venv"
    venv.mkdir()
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
