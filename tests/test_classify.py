"""The discharge classifier (analysis.core.classify): each class on a synthetic record of known shape, and
on the committed records: no label depends on the phase of a sampling grid."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from analysis.core import classify as C
from analysis.core import records

REPO = Path(__file__).resolve().parents[1]
DT = 0.01                      # the records' sampling interval (s)
DRY = C.DryReference(T_d=1.0, t90=0.9, n=5)
N0 = 3000


def synthetic(gone_of_t, t_end, outcome="empty", n0=N0, case="synthetic"):
    """A Record whose fraction of m0 gone is gone_of_t(t) (monotone, 0..1), sampled every DT to t_end."""
    t = np.round(np.arange(0.0, t_end + DT / 2, DT), 6)
    gone = np.clip(np.maximum.accumulate(gone_of_t(t)), 0.0, 1.0)
    n = np.round(n0 * (1.0 - gone))
    mass = 0.677 * n / n0
    T_d = None if outcome in ("arched", records.CENSORED) else float(t[np.flatnonzero(n == n.min())[0]])
    meta = {"T_d_s": T_d, "sim_end_s": float(t[-1]), "h_bed_m": 0.2, "cstar": 0.5}
    return records.Record(case=case, path=None, cstar=0.5, t=t, h=0.2 * (1 - gone), mass=mass, n=n,
                          meta=meta, outcome=outcome)


def linear(T):
    return lambda t: t / T


def test_dry_pace_is_mass_flow():
    lab = C.classify(synthetic(linear(1.0), 1.2), DRY)
    assert (lab.outcome, lab.shape, lab.flags) == ("empty", "mass flow", ())
    assert lab.T_d_over_dry == pytest.approx(1.0, abs=0.02)
    assert lab.t90_over_dry == pytest.approx(1.0, abs=0.02)


def test_slow_body():
    lab = C.classify(synthetic(linear(3.5), 3.7), DRY)
    assert lab.shape == "slowed body" and lab.slowed_body and not lab.tail
    assert lab.t90_over_dry == pytest.approx(3.5, rel=0.02)


def test_just_under_three_times_dry_is_not_slowed():
    assert C.classify(synthetic(linear(2.9), 3.0), DRY).shape == "mass flow"


def test_tail_of_late_spheres():
    # 99 % leaves at the dry pace, the last 30 spheres trickle out until 4 s
    lab = C.classify(synthetic(lambda t: np.where(t < 0.99, t, 0.99 + 0.01 * (t - 0.99) / 3.0), 4.0), DRY)
    assert lab.shape == "tail" and lab.tail and lab.T_d_over_dry > 3 and lab.t90_over_dry < 1.5


def stop_and_go(t, stops=((0.3, 0.5), (0.6, 0.8))):
    """Flow at the dry pace with no exit during each (start, end) interval of `stops`."""
    paused = sum(np.clip(t - a, 0, b - a) for a, b in stops)
    return (t - paused) / 1.0


def test_two_stalls_with_restarts_are_intermittent():
    lab = C.classify(synthetic(stop_and_go, 1.6), DRY)
    assert lab.intermittent and lab.shape == "intermittent" and len(lab.stalls_s) == 2
    assert lab.stalls_s[0] == pytest.approx(0.2, abs=2 * DT)


def test_one_stall_or_short_pauses_are_not_intermittent():
    assert not C.classify(synthetic(lambda t: stop_and_go(t, ((0.3, 0.5),)), 1.4), DRY).intermittent
    short = tuple((0.1 * k, 0.1 * k + 0.05) for k in range(1, 8))      # 0.05 s pauses: below STALL_S
    assert not C.classify(synthetic(lambda t: stop_and_go(t, short), 1.5), DRY).intermittent


def test_gaps_in_the_tail_do_not_make_it_intermittent():
    # stragglers 0.5 s apart after 95 % has left: gaps, but after t90
    def f(t):
        return np.where(t < 0.95, t, 0.95 + 0.05 * np.floor((t - 0.95) / 0.5) / 6)
    lab = C.classify(synthetic(f, 4.0), DRY)
    assert not lab.intermittent and lab.shape == "tail"


def s_curve(t):
    """Fast start (20 % in 0.2 s), slow middle (60 % in 3 s), fast end (20 % in 0.2 s): the paper's Fig. 7b."""
    return np.interp(t, [0, 0.2, 3.2, 3.4], [0, 0.2, 0.8, 1.0])


def test_paper_s_shape():
    lab = C.classify(synthetic(s_curve, 3.6), DRY)
    q_early, q_mid, q_late = lab.q
    assert q_early == pytest.approx(1.0, rel=0.05) and q_mid == pytest.approx(0.2, rel=0.05)
    assert q_late == pytest.approx(1.0, rel=0.1)
    assert lab.s_shaped and lab.shape == "S-shaped"
    assert not lab.paper_like            # t90 = 3.3 s is under 10 x dry
    slow = C.classify(synthetic(lambda t: s_curve(t / 3.0), 11.0), DRY)
    assert slow.paper_like and slow.t90_over_dry >= 10


def test_slow_start_then_steady_is_not_s_shaped():
    # the wet records' shape: the first decile slowest, then steady
    lab = C.classify(synthetic(lambda t: np.interp(t, [0, 0.8, 2.0], [0, 0.2, 1.0]), 2.2), DRY)
    assert lab.s_shaped is False


def test_residue_outcomes():
    film = synthetic(lambda t: np.minimum(t, 0.9), 1.5, outcome="empty-with-residue")
    lab = C.classify(film, DRY)
    assert lab.outcome == "wall film" and lab.residue == pytest.approx(0.1, abs=1e-3)
    assert lab.s_shaped is None and lab.paper_like is False
    few = synthetic(lambda t: np.minimum(t, 0.995), 1.5, outcome="empty-with-residue")
    assert C.classify(few, DRY).outcome == "empty"
    # a stop-rule arch without a snapshot slice: arched only when most of the bed stayed
    assert C.classify(synthetic(lambda t: np.minimum(t, 0.05), 1.0, outcome="arched"), DRY).outcome == "arched"
    assert C.classify(synthetic(lambda t: np.minimum(t, 0.9), 1.5, outcome="arched"), DRY).outcome == "wall film"


def test_still_flowing_is_censored_not_guessed():
    lab = C.classify(synthetic(linear(10.0), 2.0, outcome=records.CENSORED), DRY)
    assert lab.outcome == "still flowing" and lab.t90 is None
    assert lab.slowed_body is None          # 2 s end: not yet past 3 x dry t90, undecided
    long = C.classify(synthetic(linear(40.0), 30.0, outcome=records.CENSORED), DRY)
    assert long.slowed_body is True and long.paper_like is None


# ---- the committed records ------------------------------------------------------------------------------------

def committed():
    out = []
    for folder in ("transition", "bridge-model", "paper-protocol"):
        recs, _ = records.read_all(REPO / "results" / folder)
        out += recs
    return out


def decimated(rec, phase):
    """The record sampled every 2 DT, starting at sample `phase` (0 or 1), with its first and last samples."""
    keep = np.zeros(len(rec.t), bool)
    keep[phase::2] = True
    keep[0] = keep[-1] = True
    return dataclasses.replace(rec, t=rec.t[keep], h=rec.h[keep], mass=rec.mass[keep], n=rec.n[keep])


def key(lab):
    return lab.outcome, lab.shape, lab.flags, lab.paper_like


@pytest.fixture(scope="module")
def labelled():
    recs = committed()
    assert len(recs) > 200
    return [(r, C.classify(r, DRY)) for r in recs]


def test_no_label_depends_on_the_phase_of_the_sampling_grid(labelled):
    """Shifting the sampling grid by one 0.01 s sample (a tenth of STALL_S) changes no label."""
    changed = [(r.case, key(lab), key(C.classify(decimated(r, p), DRY)))
               for r, lab in labelled for p in (0, 1) if key(C.classify(decimated(r, p), DRY)) != key(lab)]
    assert not changed


def windowed_slow_fraction(t, mass, dry_rate, offset, window=0.05):
    """The retired rule (the control): rates on a 0.05 s window grid starting `offset` s after the first exit;
    slow windows (below 25 % of dry) followed by a faster one, as a fraction of the windows."""
    moved = np.flatnonzero(np.diff(mass) < 0)
    edges = np.arange(t[moved[0]] + offset, t[moved[-1] + 1] + 1e-9, window)
    rate = -np.diff(np.interp(edges, t, mass)) / window
    slow = rate < 0.25 * dry_rate
    later_fast = np.concatenate([np.logical_or.accumulate(~slow[::-1])[::-1][1:], [False]])
    return float((slow & later_fast).sum()) / len(rate)


def test_the_retired_window_rule_does_depend_on_the_grid_phase(labelled):
    """The control that shows the test above can fail: the old 20 %-slow-windows rule flips on a committed
    record when its window grid starts 0.01-0.03 s later; the classifier's labels of those records do not."""
    dry = [r for r, _ in labelled if r.case.startswith("K1-c0.00")]
    rate = float(np.median([records.startup_and_steady(r.t, r.mass)["steady_rate_kg_s"] for r in dry]))  # kg/s
    flips = []
    for r, lab in labelled:
        if not (r.case.startswith("SD-K15-c0.75-G0.2") and r.emptied):
            continue
        labels = {windowed_slow_fraction(r.t, r.mass, rate, off) >= 0.20 for off in (0.0, 0.01, 0.02, 0.03)}
        if len(labels) > 1:
            flips.append(r.case)
            assert all(key(C.classify(decimated(r, p), DRY)) == key(lab) for p in (0, 1))
    assert flips


def test_irregular_counts_slow_and_stalling_records_not_tails_or_arches():
    assert C.classify(synthetic(linear(3.5), 3.7), DRY).irregular
    assert C.classify(synthetic(stop_and_go, 1.6), DRY).irregular
    tail = C.classify(synthetic(lambda t: np.where(t < 0.99, t, 0.99 + 0.01 * (t - 0.99) / 3.0), 4.0), DRY)
    assert not tail.irregular
    assert not C.classify(synthetic(lambda t: np.minimum(t, 0.05), 1.0, outcome="arched"), DRY).irregular
    assert C.classify(synthetic(linear(1.0), 1.2), DRY).as_dict()["irregular"] is False


def test_a_wall_film_the_stop_rule_called_arched_ends_at_its_last_exit():
    # 90 % leaves by 0.9 s, then nothing: the stop rule said "arched" (no T_d in meta), the slice-less
    # residue of 10 % is a wall film, and its T_d is the last exit, not the end of the record
    lab = C.classify(synthetic(lambda t: np.minimum(t, 0.9), 2.0, outcome="arched"), DRY)
    assert lab.outcome == "wall film" and lab.T_d == pytest.approx(0.9, abs=DT)


def test_a_shorter_window_stops_at_the_first_long_gap_followed_by_exits():
    t = np.round(np.arange(0, 8.0, 0.01), 2)
    # spheres leave every 0.01 s until 1 s, none for 1.5 s, then every 0.01 s until 3 s, then none
    leaves = ((t > 0) & (t <= 1.0)) | ((t >= 2.5) & (t <= 3.0))
    n = 1000 - np.cumsum(leaves)
    assert C.shorter_window_stop(t, n, 1.0) == pytest.approx(2.0)      # 1 s after the last exit at 1.0 s
    assert C.shorter_window_stop(t, n, 2.0) is None                    # no gap of 2 s before the last exit
    assert C.shorter_window_stop(t, np.full_like(n, 1000), 1.0) is None


def test_the_replay_of_a_shorter_window_is_the_label_of_the_cut_record():
    t = np.round(np.arange(0, 8.0, 0.01), 2)
    leaves = ((t > 0) & (t <= 1.0)) | ((t >= 2.5) & (t <= 3.0))
    n = 1000 - np.cumsum(leaves)
    mass = n * 1e-3
    rec = records.Record(case="x", path=None, cstar=0.5, t=t, h=0.1 * mass, mass=mass, n=n,
                         meta={"T_d_s": 3.0, "seed": 1}, outcome="empty-with-residue")
    dry = C.DryReference(T_d=1.0, t90=0.9, n=5, T_d_range=(1.0, 1.0), cases=("d",))
    replay = C.replay_shorter_window(rec, dry, 1.0)
    assert replay["stop_s"] == pytest.approx(2.0) and replay["spheres_after"] == 51
    assert replay["label"].outcome == "arched" and replay["label"].T_d is None   # 90 % stayed: no slice, arched
    assert replay["label"].residue == pytest.approx(0.9)
    assert C.replay_shorter_window(rec, dry, 2.0)["label"] is None
    # most of the bed out before the gap: the cut record is a wall film whose T_d is its last exit before the cut
    n2 = 1000 - np.cumsum(np.where(t <= 1.0, 6, 1) * leaves)
    rec2 = dataclasses.replace(rec, n=n2, mass=n2 * 1e-3, h=n2 * 1e-4)
    cut = C.replay_shorter_window(rec2, dry, 1.0)["label"]
    assert cut.outcome == "wall film" and cut.T_d == pytest.approx(1.0) and cut.residue == pytest.approx(0.4)
