"""yade_scripts/case_io.py: the one table reader, the atomic writer and the provenance."""
import json
import subprocess

import pytest

import case_io
from analysis.core import records
from analysis.transition import compute as transition
from conftest import DEBIAN_PYTHON, REPO

TABLE = """# a comment
description cstar force_factor

K3-a 0.5 3
K3-b 0.6 =
K10-a = 10
"""


def test_repeat_cells_take_the_value_above(tmp_path):
    path = tmp_path / "t.table"
    path.write_text(TABLE)
    hline, header, rows = case_io.read_rows(path)
    assert hline == 2 and header == ["description", "cstar", "force_factor"]
    assert [(line, row["cstar"], row["force_factor"]) for line, row in rows] == \
        [(4, "0.5", "3"), (5, "0.6", "3"), (6, "0.6", "10")]
    assert case_io.table_cases(path) == records.sweep_cases(path) == ["K3-a", "K3-b", "K10-a"]


def test_planned_cells_read_repeat_cells(tmp_path):
    """A '=' cell plans the cell above's value (before, such rows were dropped from the plan)."""
    (tmp_path / "transition-x.table").write_text(TABLE)
    assert transition.planned_cells(tmp_path) == {"K3-c0.50", "K3-c0.60", "K10-c0.60"}


def test_a_short_row_names_its_line_and_no_table_has_no_cases(tmp_path):
    path = tmp_path / "t.table"
    path.write_text("description cstar\na 0\nb\n")
    with pytest.raises(case_io.TableError, match=r"t\.table:3: 1 cells for the 2 columns"):
        case_io.read_rows(path)
    assert case_io.table_cases(path) == [] and case_io.table_cases(tmp_path / "none.table") == []


def test_command_line_lists_the_cases_in_debian_python(tmp_path):
    """The Makefile's case list: `python3 yade_scripts/case_io.py cases TABLE` (standard library only)."""
    path = tmp_path / "t.table"
    path.write_text(TABLE)
    proc = subprocess.run([DEBIAN_PYTHON, str(REPO / "yade_scripts" / "case_io.py"), "cases", str(path)],
                          capture_output=True, text=True, check=True)
    assert proc.stdout.split() == ["K3-a", "K3-b", "K10-a"]
    bad = subprocess.run([DEBIAN_PYTHON, str(REPO / "yade_scripts" / "case_io.py")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("usage:")


def test_atomic_write_leaves_the_old_file_when_it_fails(tmp_path):
    path = tmp_path / "meta.json"
    case_io.write_atomic(path, "old")

    class Interrupted(Exception):
        pass

    class Data(str):                   # a write interrupted half-way (Ctrl-C, a full disk)
        def encode(self):
            raise Interrupted
    with pytest.raises(Interrupted):
        case_io.write_atomic(path, Data("new"))
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["meta.json"]
    assert case_io.write_atomic(path, b"new", tmp=tmp_path / ".hidden") == path and path.read_text() == "new"


def test_git_commit_is_head():
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    assert case_io.git_commit(str(REPO)) == head.stdout.strip()
    scene = {f"scene/{p.name}" for p in (REPO / "yade_scripts" / "scene").glob("*.py")}
    assert set(case_io.provenance(case_io.SCENE_SCRIPTS)["scripts_sha256"]) == {"silo.py", "params.py",
                                                                                "wall_bridges.py", *scene}


def test_staleness_is_keyed_to_the_physics_version_not_to_the_bytes(tmp_path):
    today = case_io.PHYSICS_VERSION
    old_scene = {"silo.py": "a", "params.py": "b"}
    history = {case_io._scene_key(old_scene): {"physics_version": today, "evidence": "golden runs identical"}}
    assert case_io.staleness({"physics_version": today, "scripts_sha256": {"silo.py": "x"}}, history) is None
    assert case_io.staleness({"scripts_sha256": dict(old_scene)}, history) is None      # replayed: current
    assert case_io.staleness({"scripts_sha256": dict(old_scene, **{"wall_bridges.py": "c"})}, history) \
        .startswith("stale: made by scene code whose physics was never replayed")
    assert "physics version 0" in case_io.staleness({"physics_version": 0}, history)
    history[case_io._scene_key(old_scene)] = {"physics_version": None, "evidence": "golden run differs: h_bed"}
    assert case_io.staleness({"scripts_sha256": old_scene}, history) == "stale: golden run differs: h_bed"
    (tmp_path / "h.json").write_text(json.dumps({"scenes": [{"scripts_sha256": old_scene, "physics_version": 1,
                                                             "evidence": "e"}]}))
    assert case_io.physics_history(tmp_path / "h.json") == {case_io._scene_key(old_scene): {
        "scripts_sha256": old_scene, "physics_version": 1, "evidence": "e"}}
    assert case_io.physics_history(tmp_path / "absent.json") == {}
