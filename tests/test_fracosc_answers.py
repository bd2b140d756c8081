"""The speed work keeps the answers: fits of cases from the coverage log (bench/fracosc_coverage_log.jsonl,
made before it) give every alpha / beta interval endpoint within 1 % of the logged interval's
width, the same identification and the same success."""
import pytest

from bench.fracosc_coverage import LOG
from bench.fracosc_speed import ANSWER_TOL, _refit_log_entry, log_cases


def _cases(kind, per_row, alphas):
    return [e for e in log_cases(LOG, per_row, (kind,)) if e["row"][0] in alphas]


def _check(entry):
    _, _, (shift, changed) = _refit_log_entry(entry)[:3]
    assert not changed, f"{entry['row']} seed {entry['seed']}: {changed} changed"
    assert shift <= ANSWER_TOL, f"{entry['row']} seed {entry['seed']}: endpoint shift {shift:.2%} of the width"


@pytest.mark.parametrize("entry", _cases("complete", 1, (0.99, 0.72)), ids=lambda e: f"{e['row']}-s{e['seed']}")
def test_complete_record_intervals_as_logged(entry):
    _check(entry)


@pytest.mark.slow
@pytest.mark.parametrize("entry", _cases("complete", 2, (0.5, 0.2)) + _cases("partial", 1, (0.72, 0.5)),
                         ids=lambda e: f"{e['row']}-s{e['seed']}")
def test_more_log_cases_as_logged(entry):
    _check(entry)


def test_answer_shift_sees_a_moved_endpoint():
    class R:                      # a fit whose alpha interval moved by 2 % of its width
        success, not_identified = True, ()
        intervals = {"alpha": {"lo": 0.52, "hi": 1.52, "lo2": 0.0, "hi2": 2.0},
                     "beta": {"lo": 1.0, "hi": 2.0, "lo2": 0.5, "hi2": 2.5}}
    from bench.fracosc_speed import answer_shift
    entry = {"success": True, "not_identified": [], "alpha": {"iv": [0.5, 1.5, 0.0, 2.0]},
             "beta": {"iv": [1.0, 2.0, 0.5, 2.5]}}
    shift, changed = answer_shift(entry, R())
    assert shift == pytest.approx(0.02) and not changed
    entry["not_identified"] = ["beta"]
    assert answer_shift(entry, R())[1] == ["beta"]


def test_answer_shift_between_two_fits_is_the_largest_endpoint_move_in_widths():
    from bench.fracosc_speed import answer_shift

    class R:
        success, not_identified = True, ()

        def __init__(self, a, b):
            self.intervals = {"alpha": dict(zip(("lo", "hi", "lo2", "hi2"), a)),
                              "beta": dict(zip(("lo", "hi", "lo2", "hi2"), b))}
    ref = R((0.5, 0.7, 0.4, 0.8), (1.0, 3.0, 0.5, 4.0))
    assert answer_shift(ref, R((0.5, 0.7, 0.4, 0.8), (1.0, 3.0, 0.5, 4.0)))[0] == 0.0
    assert answer_shift(ref, R((0.5, 0.7, 0.41, 0.8), (1.0, 3.0, 0.5, 4.1)))[0] == pytest.approx(0.05)
    ref.intervals["beta"] = {"lo": None}             # beta without an interval: alpha alone counts
    assert answer_shift(ref, R((0.5, 0.7, 0.41, 0.8), (1.0, 3.0, 0.5, 9.0)))[0] == pytest.approx(0.05)
    ref.not_identified = ("alpha",)     # nor an alpha not identified: nothing compared, both named
    assert answer_shift(ref, R((0.5, 0.7, 0.9, 0.8), (1.0, 3.0, 0.5, 9.0))) == (0.0, ["alpha", "beta"])


def test_solve_floor_table_counts_four_ffts_per_cg_iteration(capsys):
    """Table 7c on a small grid: the CG part is 4 full-size FFTs per iteration, the rest the two
    symbols, the last B^-1 product and the residual check (8), the series inverse about 5 (Newton steps doubling to N)."""
    from bench.fracosc_speed import bench_solve_floor
    bench_solve_floor(N=5000)
    rows = [line.split("|")[1:-1] for line in capsys.readouterr().out.splitlines()
            if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == 3
    for r in rows:
        series, cg, rest, its = float(r[2]), float(r[3]), float(r[4]), int(r[5])
        assert cg == 4 * its and rest == 8 and 0 < series < 8
