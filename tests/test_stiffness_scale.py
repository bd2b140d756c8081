"""silo.py --e-scale: softer contacts (Young's modulus E_P x e_scale) at a longer time step, what the
inputs record, and that the scene's contacts really are softer (Hertz: static overlap ~ E^(-2/3))."""
import json

import pytest

from conftest import REPO, requires_yade
from test_silo_options import opts

import params
from scene.spec import resolve, run_inputs

SILO = REPO / "yade_scripts" / "silo.py"


def test_the_default_leaves_the_inputs_and_the_fill_of_older_records(tmp_path):
    o = opts(tmp_path, cstar=0.0)
    inputs = run_inputs(o)
    assert o.e_scale == 1.0 and o.dt == params.DT and inputs["dt_s"] == params.DT
    assert "e_scale" not in inputs and inputs["E_Pa"] == params.E_P and inputs["E_wall_Pa"] == params.E_WALL


@pytest.mark.parametrize("e_scale, steps", [(0.25, 144), (1 / 16, 83)])
def test_a_softer_case_records_its_modulus_and_runs_at_the_contact_time_step(tmp_path, e_scale, steps):
    o = opts(tmp_path, cstar=0.0, e_scale=e_scale)
    inputs = run_inputs(o)
    assert inputs["e_scale"] == e_scale and inputs["E_Pa"] == pytest.approx(params.E_P * e_scale)
    # dt = DT e^(-2/5), shortened to a whole number of steps per record frame
    assert params.RECORD_DT / o.dt == pytest.approx(steps, abs=1e-9)
    assert o.dt <= params.DT * e_scale ** -0.4 < params.RECORD_DT / (steps - 1)
    assert inputs["dt_s"] == o.dt and resolve(o).as_json()["materials"]["e_scale"] == e_scale


def test_the_viscel_contact_time_follows_the_hertz_time_of_the_softer_modulus(tmp_path):
    wet = dict(cstar=0.75, law="viscel-cap", walls="wet", force_factor=14.0)
    tc = run_inputs(opts(tmp_path, **wet, e_scale=1 / 16))["contact_params"]["tc_s"]
    assert tc == pytest.approx(params.hertz_contact_time() * 16 ** 0.4, rel=1e-12)


@pytest.mark.parametrize("given, message", [
    ({"e_scale": 2.0}, "--e-scale must be in [0.015625, 1.0], got 2.0"),
    ({"e_scale": 0.0}, "--e-scale must be in [0.015625, 1.0], got 0.0"),
    ({"dt": 3e-5}, "--dt 3e-05: the record period 0.01 s must be a whole number of steps (e.g. 2.99401e-05 s)"),
    ({"dt": 8e-5}, "--dt must be in [1e-08, 4.95"),              # beyond the stiff contacts' bound
])
def test_a_bad_scale_or_step_is_refused_in_one_line(tmp_path, given, message):
    with pytest.raises(ValueError) as err:
        opts(tmp_path, cstar=0.0, **given)
    assert message in str(err.value)


def test_a_softer_modulus_allows_the_longer_step(tmp_path):
    assert opts(tmp_path, cstar=0.0, e_scale=1 / 16, dt=1e-4).dt == 1e-4


@requires_yade
@pytest.mark.yade
def test_softer_contacts_overlap_as_hertz_says(run_yade, tmp_path):
    """The static bed at the opening: Hertz overlap delta ~ (F / E)^(2/3), so E/16 overlaps
    16^(2/3) = 6.3x more (the bed's forces are the same weight); measured within 4-9x."""
    mean, fills = {}, set()
    for e in (1.0, 1 / 16):
        out = tmp_path / f"e{e:g}"
        run_yade(SILO, "--cstar", 0, "--out", out, "--particles", 250, "--seed", 5, "--e-scale", e,
                 "--t-max", 0.05, "--fill-cache", tmp_path / "fills", timeout=300)
        meta = json.load(open(out / "meta.json"))
        assert meta["inputs"].get("e_scale", 1.0) == e and meta["dt_s"] == params.dt_for(e)
        mean[e] = meta["overlap_rel_d63"]["opening_mean"]
        fills.add(meta["fill_file"])
    assert len(fills) == 2                                   # each modulus settles its own fill
    assert 4.0 < mean[1 / 16] / mean[1.0] < 9.0
