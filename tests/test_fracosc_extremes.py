"""The extremes table of solve (bench.fracosc_speed.extremes_table): alpha 1e-3 and 1 - 1e-9, beta 0
and 1e6, N 2 and 1e7, T 1e-3 and 1e4 s, h_end 0. Every row is finite with its relative residual
of eq. (16) within residual_target(N) and its error against the named reference within the stated
bound, or a one-line error naming the limit (N = 1e7 on a machine with too little memory)."""
import pytest

from fracosc import scheme
from bench.fracosc_speed import extremes_table


@pytest.fixture(scope="module")
def rows():
    return extremes_table(max_N=10 ** 6)          # N = 1e7 below, refused by the memory check


def test_every_extreme_is_finite_and_within_its_stated_error(rows):
    cases = {r["case"] for r in rows}
    assert {"alpha = 1e-3", "alpha = 1 - 1e-9", "beta = 0", "beta = 1e6", "N = 2", "T = 0.001 s",
            "T = 10000 s", "h_end = 0"} <= cases
    for r in rows:
        assert r["ok"], r
        assert r["finite"] and r["residual"] <= r["target"] and r["error"] <= r["bound"], r


def test_alpha_just_below_one_is_the_alpha_one_limit(rows):
    r = next(r for r in rows if r["case"] == "alpha = 1 - 1e-9")
    assert r["error"] < 1e-6 and "alpha=0.999999999" in r["call"]


def test_N_1e7_is_refused_in_one_line_naming_the_limit(monkeypatch):
    monkeypatch.setattr(scheme, "available_memory", lambda: 2 ** 30)      # 1 GiB available
    rows = [r for r in extremes_table(max_N=10 ** 7) if r["case"] == "N = 1e7"]
    assert len(rows) == 1 and rows[0]["ok"], rows
    note = rows[0]["note"]
    assert note.startswith("refused: N=10000000 needs about") and "memory available" in note and "\n" not in note
