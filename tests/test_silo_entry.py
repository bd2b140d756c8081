"""silo.py as a thin entry point of the scene package yade_scripts/scene/: --help, a tiny run and a
yade-batch table line through it; the package imports in plain Python with no circle; and a
committed record's inputs are rebuilt exactly from its options."""
import argparse
import ast
import dataclasses
import json
import os
import subprocess
import sys

import pytest

from conftest import DEBIAN_PYTHON, FILL_CACHE, REPO, YADE_NOREMOTE, requires_yade

import params
import silo
from scene.spec import resolve

SILO = REPO / "yade_scripts" / "silo.py"
PACKAGE = REPO / "yade_scripts" / "scene"
TINY = ("--cstar", "0", "--particles", "60", "--t-max", "0.05")
#: committed records made by the scene: dry, Scholtes, constant volume with wet walls and vibration,
#: constant volume alone, and the dry-sensitivity overrides
RECORDS = ("transition/K1-c0.00-s1", "bridge-model/VW-K14-c0.75-G0.2-s1", "bridge-model/SD-K15-c0.70-s4",
           "bridge-model/VD-K10-c0.75-s1", "dry-sensitivity/betan0.3-s1", "dry-sensitivity/phiw10-s1")


def _yade(*args, env=None, cwd=REPO):
    cmd = [YADE_NOREMOTE, "-n", "-j1", "-x", str(SILO), *map(str, args)]
    env = dict(os.environ, OMP_NUM_THREADS="1", SILO_FILL_CACHE=str(FILL_CACHE), **(env or {}))
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=cwd, env=env,
                          stdin=subprocess.DEVNULL)


@requires_yade
@pytest.mark.yade
def test_help_through_the_entry_point():
    proc = _yade("--help")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "usage: yade -n -x yade_scripts/silo.py" in proc.stdout and "--cstar CSTAR" in proc.stdout


@requires_yade
@pytest.mark.yade
def test_a_tiny_run_and_its_table_line_through_the_entry_point(tmp_path):
    """The command line and a yade-batch table line (YADE_BATCH, utils.readParamsFromTable) run the
    same case: same inputs, same record."""
    proc = _yade(*TINY, "--out", tmp_path / "cli")
    assert proc.returncode == 0, proc.stderr[-2000:]
    cli = json.loads((tmp_path / "cli" / "meta.json").read_text())
    assert cli["status"] == "complete" and cli["outcome"] == "t_max reached while flowing"
    import case_io
    assert set(cli["scripts_sha256"]) == set(case_io.SCENE_SCRIPTS)
    assert cli["case_spec"] == json.loads(json.dumps(resolve(record_options(cli)).as_json()))
    assert cli["case_spec"]["law"] == "hertz" and cli["case_spec"]["bridges"]["after_fill"] is None
    table = tmp_path / "t.table"        # an absolute description: the case folder (not results/dem/)
    table.write_text(f"description cstar particles t_max\n{tmp_path / 'table'} 0 60 0.05\n")
    proc = _yade(env={"YADE_BATCH": f"{table}:2"}, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    batch = json.loads((tmp_path / "table" / "meta.json").read_text())
    assert batch["inputs"] == cli["inputs"] and batch["options"] == cli["options"]
    assert (tmp_path / "table" / "record.csv").read_bytes() == (tmp_path / "cli" / "record.csv").read_bytes()


def test_the_package_imports_in_plain_python_without_yade():
    code = ("import sys; sys.path.insert(0, 'yade_scripts'); import silo, scene.run, scene.fill, scene.record; "
            "assert 'yade' not in sys.modules, 'yade imported'; print(len(silo.OPTIONS))")
    for python in (sys.executable, DEBIAN_PYTHON):
        if not os.path.exists(python):
            continue
        proc = subprocess.run([python, "-c", code], capture_output=True, text=True, cwd=REPO)
        assert proc.returncode == 0 and proc.stdout.strip() == str(len(silo.OPTIONS)), proc.stderr


def scene_imports(path):
    """The scene.* modules that `path` imports, at any depth (function-local ones too)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("scene"):
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("scene.")}
    return out - {"scene"}


def test_no_import_circle_in_the_scene_package():
    graph = {f"scene.{p.stem}": scene_imports(p) for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    done, order = set(), []

    def visit(name, path):
        assert name not in path, f"import circle: {' -> '.join(path + [name])}"
        if name not in done:
            for dep in sorted(graph.get(name, ())):
                visit(dep, path + [name])
            done.add(name)
            order.append(name)
    for name in sorted(graph):
        visit(name, [])
    assert len(order) == len(graph)


def record_options(meta):
    """The validated options of a committed record: its meta["options"], else rebuilt from its inputs."""
    values = {name: default for name, _, default, _ in silo.OPTIONS}
    if meta.get("options"):
        values.update(meta["options"])
    else:
        inp = meta["inputs"]
        cal = (inp.get("capillary") or {}).get("calibration") or {}
        over, geo, vib = inp.get("overrides", []), inp["geometry"], inp.get("vibration") or {}
        overridden = "+override" in cal.get("name", "")
        values.update(
            cstar=inp["cstar"], particles=inp["n_particles"], seed=inp["seed"], dt=inp["dt_s"], hopper=inp["hopper"],
            t_max=inp["t_max_s"], stall_t=inp["record"]["stall_t_s"], law=inp["contact_law"],
            walls="wet" if "wall_bridges" in inp else "dry", vib_gamma=vib.get("Gamma", 0.0),
            vib_freq=vib.get("freq_Hz", values["vib_freq"]), scale=geo.get("scale", 1.0),
            outlet=geo["outlet_w_m"] / geo.get("scale", 1.0),
            force_factor=cal["bridge_force_factor"] if overridden else None,
            vb=cal["Vb_m3"] if overridden and cal["Vb_m3"] != params.CALIBRATION["Vb_m3"] else None,
            mu=inp["friction"]["mu_st"] if "mu_st" in over else None,
            phi_w=inp["friction"]["phi_w_deg"] if "phi_w_deg" in over else None,
            betan=inp["contact_params"]["betan"] if "betan" in over else None)
    opts = argparse.Namespace(**values, out=None, force=False)
    silo.validate(opts, out=False)
    return opts


@pytest.mark.parametrize("case", RECORDS)
def test_run_inputs_rebuild_a_committed_record_exactly(case):
    meta = json.loads((REPO / "results" / case / "meta.json").read_text())
    assert json.loads(json.dumps(silo.run_inputs(record_options(meta)))) == meta["inputs"]


def test_a_case_is_resolved_once_into_a_frozen_spec():
    values = {name: default for name, _, default, _ in silo.OPTIONS}
    values.update(cstar=0.5, law="viscel-cap", walls="wet", force_factor=14.0, mu=0.5, vib_gamma=0.2)
    opts = argparse.Namespace(**values, out=None, force=False)
    silo.validate(opts, out=False)
    spec = resolve(opts)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.law = "scholtes"
    cal = params.calibration_with(bridge_force_factor=14.0)
    assert spec.bridges.cal == cal and spec.bridges.gamma_eff_N_m == params.gamma_eff(0.5, cal)
    assert spec.bridges.after_fill == "viscel-cap" and spec.bridges.wet_walls
    assert spec.materials.mu_st == 0.5 and spec.materials.phi_w_deg == params.phi_w_deg(0.5)
    assert spec.materials.overrides == ("mu_st",) and spec.vibration.Gamma == 0.2
    assert spec.geometry.outlet_m == params.OUTLET_W and spec.record.t_max_s == params.T_MAX
    assert "fill_cache" not in spec.as_json() and json.loads(json.dumps(spec.as_json()))["bridges"]["Vb_m3"] == 1e-9
