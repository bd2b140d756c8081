"""The profile's interval ends: bracketed roots of z(v) = z_L by Brent's method, and an end whose
root does not converge reported open (one-sided, the reason in the notes), never as a number."""
import math
from unittest import mock

import pytest

from fracosc import fit, profile

from bench.fracosc_same_answers import _record


class _Stub:
    """A profile with a given z(v) (no fit), counting its evaluations."""

    def __init__(self, z):
        self.z, self.calls = z, []

    def evaluate(self, v):
        self.calls.append(v)
        return self.z(v), 0.0, None


def test_root_converges_on_a_smooth_profile_without_re_evaluating_the_bracket():
    st = _Stub(lambda v: 3.0 * v * v)                   # z = 1 at v = 1 / sqrt(3)
    v, slope, converged = profile._Profile.root(st, 1.0, 0.0, 0.0, 1.0, 3.0, xtol=1e-9)
    assert converged
    assert abs(st.z(v) - 1.0) <= profile.Z_TOL
    assert 0.0 not in st.calls and 1.0 not in st.calls
    assert len(st.calls) <= profile.ROOT_MAX_EVALS
    assert slope == pytest.approx(6.0 / math.sqrt(3.0), rel=0.05)


def test_root_at_a_wall_of_z_converges_where_regula_falsi_crept():
    # z rises to 33 within 1e-3 of the far end (beta* = 0 or alpha = 1): the bracket's far end sits
    # at the wall; the root is at v = 0.5
    st = _Stub(lambda v: 2.0 * v if v < 0.999 else 33.0)
    v, _, converged = profile._Profile.root(st, 1.0, 0.0, 0.0, 1.0, 33.0, xtol=1e-6)
    assert converged and abs(v - 0.5) <= 1e-3 and len(st.calls) <= profile.ROOT_MAX_EVALS


def test_root_without_a_crossing_within_the_budget_is_unconverged():
    st = _Stub(lambda v: 0.5 * v if v < 0.7 else 33.0)   # z jumps over z_L = 1 at v = 0.7
    v, _, converged = profile._Profile.root(st, 1.0, 0.0, 0.0, 1.0, 33.0, xtol=1e-12)
    assert not converged
    assert len(st.calls) == profile.ROOT_MAX_EVALS


@pytest.fixture(scope="module")
def seed0():
    """The coverage grid's alpha 0.2, beta* 0.5, partial record, 2 % noise, seed 0 (truth alpha 0.2)."""
    return _record(0.2, 0.5, "partial", 0.02, 0)


def test_partial_alpha_02_seed0_has_a_two_sided_alpha_interval(seed0):
    # regula falsi left the lower 68 % end unconverged here and reported alpha down to its bound 0.001
    t, y = seed0
    iv = fit(t, y, partial=True).intervals["alpha"]
    assert iv["one_sided"] == ()
    assert 0.16 < iv["lo"] < 0.19 and 0.23 < iv["hi"] < 0.26
    assert iv["lo2"] > 0.1 and iv["lo"] < 0.2 < iv["hi"]


def test_an_unconverged_end_is_reported_open_with_its_reason(seed0):
    t, y = seed0
    root = profile._Profile.root
    calls = []

    def unconverged(self, *a, **k):
        calls.append(a)
        return root(self, *a, **k)[:2] + (False,)

    with mock.patch.object(profile._Profile, "root", unconverged):
        r = fit(t, y, partial=True)
    assert calls
    iv = r.intervals["alpha"]
    assert iv["one_sided"]
    assert "unconverged" in iv["method"]
    lo_b, hi_b = r.bounds["alpha"]
    if "lower" in iv["one_sided"]:
        assert iv["lo2"] == lo_b                           # open: the bound, not the unconverged root
    if "upper" in iv["one_sided"]:
        assert iv["hi2"] == hi_b
    assert any(n.startswith("alpha interval one-sided") and "unconverged" in n for n in r.notes)
