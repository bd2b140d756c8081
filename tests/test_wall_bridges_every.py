"""The wall-bridge engine called every K steps (silo.py --wall-bridge-every K): the option and what the
record says, the permanent forces it holds in a YADE scene (set, held, cleared on rupture and on erase),
and the two-body pass against K = 1 (yade_scripts/two_spheres.py --law wall-pass)."""
import json

import pytest

from conftest import REPO, requires_yade

import params
import wall_bridges as wb
from scene.spec import resolve, run_inputs
from test_silo_options import opts          # a validated option set, defaults from OPTIONS

R, VB, GAMMA = 3.55e-3, 1.0e-9, 0.0725
SCRIPT = REPO / "yade_scripts" / "two_spheres.py"
WET = {"cstar": 0.75, "law": "viscel-cap", "walls": "wet", "force_factor": 14.0}


def test_the_default_is_every_step_and_leaves_the_inputs_of_older_records(tmp_path):
    o = opts(tmp_path, **WET)
    assert o.wall_bridge_every == 1 and resolve(o).bridges.wall_bridge_every == 1
    assert set(run_inputs(o)["wall_bridges"]) == {"model", "gamma_eff_N_m", "Vb_m3", "theta_deg"}


def test_k_is_recorded_in_the_inputs_and_the_case_spec(tmp_path):
    o = opts(tmp_path, **WET, wall_bridge_every=10)
    assert run_inputs(o)["wall_bridges"]["every_steps"] == 10
    assert resolve(o).as_json()["bridges"]["wall_bridge_every"] == 10
    assert run_inputs(o) != run_inputs(opts(tmp_path, **WET))      # another K is another case


@pytest.mark.parametrize("given, message", [
    ({**WET, "wall_bridge_every": 0}, "--wall-bridge-every must be in [1, 100], got 0"),
    ({**WET, "wall_bridge_every": 101}, "--wall-bridge-every must be in [1, 100], got 101"),
    ({**WET, "wall_bridge_every": 2.5}, "--wall-bridge-every must be an integer, got 2.5"),
    ({"cstar": 0.75, "law": "viscel-cap", "walls": "dry", "wall_bridge_every": 5},
     "--wall-bridge-every 5: no wall bridge without --walls wet, so it changes nothing"),
])
def test_a_bad_k_is_refused_in_one_line(tmp_path, given, message):
    with pytest.raises(ValueError) as err:
        opts(tmp_path, **given)
    assert str(err.value) == message or message in str(err.value)
    assert "\n" not in str(err.value)


def test_the_engine_refuses_a_k_below_one_and_keeps_its_refresh_in_steps():
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError):
            wb.WallBridges([], {}, GAMMA, VB, every=bad)
    assert wb.calls_between_refreshes(wb.RUPTURE_REFRESH, 1) == wb.RUPTURE_REFRESH      # K = 1: as before
    for k in (2, 5, 10, 25, 100):                   # the candidates are never older than RUPTURE_REFRESH steps
        calls = wb.calls_between_refreshes(wb.RUPTURE_REFRESH, k)
        assert calls >= 1 and (calls * k <= wb.RUPTURE_REFRESH or calls == 1)


HOLD_SCRIPT = r'''
import json, sys
sys.path.insert(0, sys.argv[1])
import wall_bridges as wb
from yade import O, utils
from yade.wrapper import ForceResetter, NewtonIntegrator, PyRunner
K = int(sys.argv[3])
lines = wb.wall_polylines("pyramid", 0.0425, 0.073, 0.1, 0.8)
R = 3.55e-3
x_touch = 0.0365 - R + 1e-6
# sphere a and b touch (1 um into) the +x vertical wall; c stands free; nothing moves (blocked)
ids = O.bodies.append([utils.sphere((x_touch, 0.0, 0.2), R), utils.sphere((x_touch, 0.02, 0.3), R),
                       utils.sphere((0.0, 0.0, 0.25), R)])
wall_engine = wb.WallBridges(ids, lines, 0.0725, 1e-9, every=K)
O.engines = [ForceResetter(), PyRunner(iterPeriod=K, initRun=True, command="wall_engine()"),
             NewtonIntegrator(gravity=(0, 0, 0))]
for i in ids:
    O.bodies[i].state.blockedDOFs = "xyzXYZ"
O.dt = 1e-6
a, b, c = ids
rows = []
def perm(i):
    # YADE 2023.02a segfaults on O.forces.permF when no permanent force was ever set (K = 1)
    return O.forces.permF(i)[0] if O.forces.getPermForceUsed() else 0.0
def row(tag):
    rows.append({"tag": tag, "iter": O.iter, "calls": wall_engine.calls, "bridges": wall_engine.count(),
                 "fa": O.forces.f(a)[0], "fb": O.forces.f(b)[0], "fc": O.forces.f(c)[0],
                 "perm_a": perm(a), "perm_b": perm(b)})
for n in range(K + 1):                                  # the first call, held over K steps, the second call
    O.step(); row("touching")
O.bodies[a].state.pos = (0.0365 - R - 2e-3, 0.0, 0.2)  # a pulled 2 mm off the wall: beyond S_c
for n in range(K):
    O.step(); row("a pulled off")
O.bodies.erase(b)                                       # b leaves the scene holding its permanent force
for n in range(2 * K):
    O.step(); row("b erased")
O.run(wb.RUPTURE_REFRESH, True)                          # past the next refresh of the candidate list
json.dump({"rows": rows, "ruptured": wall_engine.ruptured, "ids": wall_engine.ids,
           "perm_used": O.forces.getPermForceUsed()}, open(sys.argv[2], "w"))
'''


@requires_yade
@pytest.mark.yade
def test_the_force_is_held_between_calls_and_cleared_on_rupture_and_on_erase(run_yade, tmp_path):
    script = tmp_path / "hold.py"
    script.write_text(HOLD_SCRIPT)
    run_yade(script, REPO / "yade_scripts", tmp_path / "out.json", 3, timeout=60)
    out = json.load(open(tmp_path / "out.json"))
    f0 = float(wb.sphere_plane_force(0.0, R, VB, GAMMA))
    rows = out["rows"]
    assert out["perm_used"]
    touching = [r for r in rows if r["tag"] == "touching"]
    assert [r["calls"] for r in touching] == [1, 1, 1, 2]      # called at the first step, then every 3
    for r in touching:                                          # held: the contact value on every step
        assert r["fa"] == pytest.approx(f0, rel=1e-12) and r["fb"] == pytest.approx(f0, rel=1e-12)
        assert r["perm_a"] == pytest.approx(f0, rel=1e-12) and r["fc"] == 0.0
    off = [r for r in rows if r["tag"] == "a pulled off"]
    # a's bridge breaks at the next call (up to K - 1 steps late) and its permanent force goes with it
    broken = [r for r in off if r["fa"] == 0.0]
    assert broken and all(r["perm_a"] == 0.0 for r in broken) and off[-1]["fa"] == 0.0
    assert all(r["fb"] == pytest.approx(f0, rel=1e-12) for r in off)
    erased = [r for r in rows if r["tag"] == "b erased"]
    assert erased[-1]["perm_b"] == 0.0 and erased[-1]["bridges"] == 0 and out["ruptured"] == 2
    assert all(r["fc"] == 0.0 for r in rows)                   # the free sphere never gets a force
    assert len(out["ids"]) == 2 and out["ids"] == [i for i in out["ids"] if i != 1]   # b dropped at a refresh


@pytest.fixture(scope="module")
def wall_pass(tmp_path_factory):
    from conftest import _run_yade
    out = tmp_path_factory.mktemp("pass") / "pass.json"
    _run_yade(SCRIPT, "--law", "wall-pass", "--every", "1,5", "--wall-speed", "0.01", "--history", "full",
              "--force-factor", 10.5,
              "--out", out, timeout=120)
    return json.load(open(out))["laws"]["wall-pass"]


IMPULSE_TOL = 0.005     # K = 5 at 1 cm/s: the pull's impulse within 0.5 % of K = 1 at every phase (measured 0.27 %)


@requires_yade
@pytest.mark.yade
def test_a_wall_pass_at_k5_holds_the_force_of_its_last_call_and_lags_at_most_k_minus_1_steps(wall_pass):
    run = wall_pass["runs"]["0.01"]
    k5 = run["per_k"]["5"]
    assert k5["formed_in"] == "5 of 5 phases"
    assert 0 <= k5["formation_lag_steps_max"] <= 4 and 0 <= k5["rupture_lag_steps_max"] <= 4
    assert max(abs(x) for x in k5["impulse_rel_dev_range"]) <= IMPULSE_TOL
    ref, held = run["history_phase0"]["1"], run["history_phase0"]["5"]
    assert ref["gap_m"] == held["gap_m"]
    bridged = [n for n, f in enumerate(held["pull_N"]) if f != 0.0]
    assert len(bridged) > 100
    for n in bridged:                                  # calls at steps 0, 5, 10, ...: the force of the last one
        assert held["pull_N"][n] == pytest.approx(ref["pull_N"][5 * (n // 5)], rel=1e-9, abs=1e-12)
    assert run["per_k"]["1"]["impulse_rel_dev_range"] == [0.0, 0.0]


@requires_yade
@pytest.mark.yade
def test_k1_adds_its_forces_every_step_and_sets_no_permanent_force(run_yade, tmp_path):
    """K = 1 is the engine as it was: addF every step, so nothing is held and a pulled-off sphere's force is
    gone on the very next step."""
    script = tmp_path / "hold.py"
    script.write_text(HOLD_SCRIPT)
    run_yade(script, REPO / "yade_scripts", tmp_path / "out.json", 1, timeout=60)
    out = json.load(open(tmp_path / "out.json"))
    f0 = float(wb.sphere_plane_force(0.0, R, VB, GAMMA))
    assert not out["perm_used"]
    rows = out["rows"]
    assert all(r["perm_a"] == 0.0 and r["perm_b"] == 0.0 for r in rows)
    assert [r["calls"] for r in rows if r["tag"] == "touching"] == [1, 2]
    assert all(r["fa"] == pytest.approx(f0, rel=1e-12) for r in rows if r["tag"] == "touching")
    assert [r["fa"] for r in rows if r["tag"] == "a pulled off"] == [0.0]
    assert out["ruptured"] == 2


PERM_SCRIPT = r'''
import json, sys
from yade import O, utils
from yade.wrapper import ForceResetter, NewtonIntegrator
ids = O.bodies.append([utils.sphere((0.01 * i, 0, 0), 0.001) for i in range(3000)])
for i in ids:
    O.bodies[i].state.blockedDOFs = "xyzXYZ"
O.engines = [ForceResetter(), NewtonIntegrator(gravity=(0, 0, 0))]
O.dt = 1e-6
O.step()
O.forces.setPermF(2900, (1.0, 0, 0))
O.step()
O.forces.setPermF(5, (2.0, 0, 0))           # a low id set after a high one
O.step()
out = {"high": O.forces.f(2900)[0], "low": O.forces.f(5)[0]}
O.bodies.erase(2900)                         # erased holding a permanent force, then zeroed
O.forces.setPermF(2900, (0.0, 0.0, 0.0))
O.run(3, True)
out.update(high_after=O.forces.permF(2900)[0], low_after=O.forces.f(5)[0])
json.dump(out, open(sys.argv[1], "w"))
'''


@requires_yade
@pytest.mark.yade
def test_yade_keeps_each_permanent_force_whatever_the_order_of_the_ids(run_yade, tmp_path):
    """What the engine relies on in YADE's ForceContainer: setting a low id does not drop a high id's
    permanent force, and an erased body's permanent force can be zeroed without harm."""
    script = tmp_path / "perm.py"
    script.write_text(PERM_SCRIPT)
    run_yade(script, tmp_path / "out.json", timeout=60)
    out = json.load(open(tmp_path / "out.json"))
    assert out == {"high": 1.0, "low": 2.0, "high_after": 0.0, "low_after": 2.0}
