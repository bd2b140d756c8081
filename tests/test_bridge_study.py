"""Intermittency measures (analysis.core.records) and the bridge-model criteria (analysis.bridge_model) on
synthetic discharges whose answer is known."""
import numpy as np
import pytest

from analysis.bridge_model import __main__ as bridge_main, compute as bs, render as br
from analysis.core import records

DT = 0.01


def discharge(rate_of_t, t_end=3.0, m0=2.0):
    """(t, mass, n) of a discharge whose rate (kg/s) is rate_of_t(t), n = spheres of 1 g."""
    t = np.arange(0.0, t_end + 1e-9, DT)
    m = np.maximum(m0 - np.concatenate([[0.0], np.cumsum([rate_of_t(x) * DT for x in t[:-1]])]), 0.0)
    return t, m, np.round(m / 1e-3)


def test_the_wait_before_the_first_exit_is_the_start_up_not_a_stall():
    t, m, n = discharge(lambda x: 0.0 if x < 0.3 else 1.0)
    st = records.stalls(t, n)
    assert st["n"] == 0 and st["fraction"] == 0.0
    assert st["startup_s"] == pytest.approx(0.3, abs=DT + 1e-9)


def test_an_arch_at_the_opening_reads_no_stall():
    # three spheres leave, then nothing: the final stall has no restart
    n = np.array([3000] * 3 + [2999, 2998, 2997] + [2997] * 300, float)
    t = np.arange(len(n)) * DT
    st = records.stalls(t, n)
    assert st["n"] == 0 and st["fraction"] == 0.0


def test_slow_fraction_sees_a_hang_up_that_the_stall_rule_misses():
    # 0.4 s at 10 % of the dry rate (spheres still trickle: no 0.05 s without an exit), then full speed
    dry = 1.0
    t, m, n = discharge(lambda x: 0.1 if 0.2 <= x < 0.6 else dry)
    assert records.stalls(t, n)["n"] == 0                            # a sphere leaves every 10 ms
    slow = records.slow_fraction(t, m, dry)
    flowing = 0.2 + 0.4 + (2.0 - 0.2 - 0.04)                          # fast, slow, fast again: 2.36 s
    assert slow["slow_windows"] == 8                                  # 0.4 s / 0.05 s
    assert slow["fraction"] == pytest.approx(8 / slow["windows"], abs=1e-4)
    assert 0.15 < slow["fraction"] < 0.25 and slow["flowing_s"] == pytest.approx(flowing, abs=0.1)
    # a final slow spell with no restart (arching) is not counted
    t2, m2, _ = discharge(lambda x: dry if x < 0.5 else 0.05, t_end=2.0)
    assert records.slow_fraction(t2, m2, dry)["slow_windows"] == 0


def test_start_up_delay_and_steady_rate_are_reported_apart():
    t, m, _ = discharge(lambda x: 0.2 if x < 1.0 else 0.8)          # slow start, then 0.8 kg/s
    su = records.startup_and_steady(t, m)
    assert su["t_first_s"] == pytest.approx(1.0, abs=0.02)           # 10 % of 2 kg at 0.2 kg/s
    assert su["steady_rate_kg_s"] == pytest.approx(0.8, rel=0.02)


def row(design="SW", cstarK=10.0, outcome="empty", td=1.0, slow=0.0, arrest=None, t_max=40.0, gamma=0.0):
    r = {"design": design, "cstarK": cstarK, "vib_gamma": gamma, "outcome": outcome, "T_d_s": td,
         "T_d_over_dry": None if td is None else td / 1.0, "slow_fraction": slow, "t_max_s": t_max,
         "arrest_s": arrest, "case": f"bridge-model/{design}-{cstarK}"}
    r["irregular_seed"] = bs.irregular_seed(r)
    r["fast_outcome"] = (outcome == "arched" and arrest <= bs.FAST_ARCH_S) or (td is not None and td <= bs.FAST_EMPTY)
    return r


def test_irregular_seed_follows_the_criteria():
    assert bs.irregular_seed(row(td=3.2))                             # 3.2 x dry
    assert not bs.irregular_seed(row(td=2.9))
    assert bs.irregular_seed(row(td=1.2, slow=0.25))                  # hangs 25 % of the time
    assert not bs.irregular_seed(row(outcome="arched", td=None, slow=0.6, arrest=0.8))
    assert bs.irregular_seed(row(outcome=records.CENSORED, td=None, t_max=40.0))
    assert not bs.irregular_seed(row(outcome=records.CENSORED, td=None, t_max=4.0))


def cells_of(rows):
    return bs.cell_table(rows)


def test_a_hypothesis_is_supported_refuted_or_open_by_the_rules():
    pairs = [("SW", "SD")]
    # SW irregular at c*K 10 (3 of 5 slow), SD flows fast there; both arch at 20, flow at 5
    rows = ([row("SW", 5.0) for _ in range(5)] + [row("SW", 10.0, td=3.5) for _ in range(3)] +
            [row("SW", 10.0) for _ in range(2)] + [row("SW", 20.0, "arched", None, arrest=0.2) for _ in range(5)] +
            [row("SD", x) for x in (5.0, 10.0) for _ in range(5)] +
            [row("SD", 20.0, "arched", None, arrest=0.2) for _ in range(5)])
    v = bs.verdict(cells_of(rows), "wall bridges", pairs)
    assert v["verdict"] == "supported" and v["supported_by"] == ["SW c*K 10"]
    # every band seed arches at once or empties within 2x dry: refuted
    fast = [r for r in rows if not (r["design"] == "SW" and r["cstarK"] == 10.0)] + [row("SW", 10.0) for _ in range(5)]
    assert bs.verdict(cells_of(fast), "wall bridges", pairs)["verdict"] == "refuted"
    # the same with only 2 seeds at the band's middle: open, naming the cell short of seeds
    short = [r for r in fast if not (r["design"] == "SW" and r["cstarK"] == 10.0)] + [row("SW", 10.0, td=2.5) for _ in range(2)]
    v = bs.verdict(cells_of(short), "wall bridges", pairs)
    assert v["verdict"] == "open" and any("c*K 10" in m and "2/5" in m for m in v["cells_short_of_seeds"])
    # SW irregular at 10 but the matched SD cell has 1 seed: open, and what is missing names SD there
    twin_short = [r for r in rows if not (r["design"] == "SD" and r["cstarK"] == 10.0)] + [row("SD", 10.0)]
    v = bs.verdict(cells_of(twin_short), "wall bridges", pairs)
    assert v["verdict"] == "open" and v["cells_short_of_seeds"] == ["SD c*K 10 (1/5 seeds, the matched cell of irregular SW)"]


def test_the_summary_names_the_irregular_cells_and_the_designs_with_none():
    rows = ([row("SW", 10.0, td=3.5) for _ in range(3)] + [row("SW", 10.0) for _ in range(2)] +
            [row("SW", 5.0, td=6.0) for _ in range(4)] +                # 4 seeds only: not judged
            [row("SD", 10.0) for _ in range(5)])
    for r, t90 in zip(rows[:3], (1.3, 1.4, 2.0)):                       # a tail: the body empties fast
        r["t90_over_dry"] = t90
    assert bs.irregular_clause(cells_of(rows)) == (
        "; the irregular regime shows in SW c*K 10 (3 of 5 seeds; T_d 3.5-3.5 x dry, t90 1.3-2.0 x dry), "
        "in no cell of SD")
    assert bs.irregular_clause(cells_of([row("SD", 10.0) for _ in range(5)])) == "; no cell shows the irregular regime"


def test_the_band_is_where_outcomes_change_plus_one_each_side():
    rows = [row("VD", x) for x in (1.0, 3.0, 6.0)] + [row("VD", 10.0, "arched", None, arrest=0.1)] + \
           [row("VD", x, "arched", None, arrest=0.1) for x in (20.0, 40.0)]
    assert bs.band(cells_of(rows), "VD") == [3.0, 6.0, 10.0, 20.0]


def test_band_plan_fills_every_band_cell_and_its_matched_cell_to_five_seeds(tmp_path):
    def seeded(design, x, seed, cstar=0.5, **kw):
        r = row(design, x, **kw)
        r.update(seed=seed, cstar=cstar, K=x / cstar)
        return r
    arch = dict(outcome="arched", td=None, arrest=0.2)
    rows = ([seeded("SW", 2.0, 1), seeded("SW", 5.0, 1), seeded("SW", 10.0, 1, td=3.5), seeded("SW", 10.0, 3, td=3.5),
             seeded("SW", 20.0, 1, **arch), seeded("SW", 40.0, 1, **arch)] +
            [seeded("SD", 10.0, s, cstar=0.75) for s in range(1, 6)] + [seeded("SD", 20.0, 2, **arch)])
    cells = cells_of(rows)
    assert bs.band(cells, "SW") == [5.0, 10.0, 20.0, 40.0]
    plan = bs.band_plan(rows, cells, planned={"SW-K40-c0.50-s2"})
    by = lambda d, x: [(c, k, s) for dd, c, k, s in plan if dd == d and c * k == x]
    assert by("SW", 10.0) == [(0.5, 20.0, 2), (0.5, 20.0, 4), (0.5, 20.0, 5)]        # seeds 1 and 3 exist
    assert by("SW", 20.0) == [(0.5, 40.0, 3), (0.5, 40.0, 4), (0.5, 40.0, 5)]        # s2 is in another table
    assert by("SW", 2.0) == []                                                        # outside the band
    assert by("SD", 10.0) == []                                                       # 5 seeds already
    assert by("SD", 5.0) == [(0.5, 10.0, s) for s in range(1, 6)]                     # no record: SW's (c*, K)
    assert by("SD", 20.0) == [(0.5, 40.0, s) for s in (1, 3, 4, 5)]
    text, cpu = bs.plan_table(plan, {"SW": {"cpu_s": {"median": 360.0}}})
    lines = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert lines[0].split() == ["description", "cstar", "seed", "law", "walls", "force_factor", "t_max", "stall_t"]
    assert "SW-K20-c0.50-s2 0.50 2 'scholtes' 'wet' 20.0 40.0 1.0".split() in [ln.split() for ln in lines]
    assert len(lines) == len(plan) + 1 and cpu == pytest.approx(360.0 * sum(d == "SW" for d, *_ in plan))
    # the planner leaves out the cases of the other tables and refuses to overwrite its own without --force
    import sweep                                   # the sweep runner reads the table: one silo.py command per case
    (tmp_path / "plan.table").write_text(text)
    cases = sweep.read_table(tmp_path / "plan.table", sweep.silo_options())
    assert [c[1] for c in cases] == [bs.plan_case_name(*p) for p in plan]
    assert cases[0][2][:4] == ["--cstar", "0.5", "--seed", str(plan[0][3])]
    (tmp_path / "bridge-model-4-x.table").write_text("# x\ndescription cstar\nSW-K20-c0.50-s3 0.5\n")
    assert bs.planned_cases(tmp_path) == {"SW-K20-c0.50-s3"}
    # --plan never replaces a table without --force (before any reading of records)
    for d in ("bm", "tr"):
        (tmp_path / d).mkdir()
    args = ["--bridge-model", str(tmp_path / "bm"), "--transition", str(tmp_path / "tr"), "--plan", str(tmp_path / "plan.table")]
    assert bridge_main.main(args) == 2 and (tmp_path / "plan.table").read_text() == text


def test_vibration_is_judged_against_the_same_cell_without_it():
    rows = ([row("SD", 11.25, td=1.3) for _ in range(2)] + [row("SD", 11.25, "arched", None, arrest=0.2) for _ in range(3)] +
            [row("SD", 11.25, td=4.0, gamma=0.2) for _ in range(3)] +
            [row("SD", 11.25, "arched", None, arrest=2.0, gamma=0.2) for _ in range(2)])
    v = bs.verdict(cells_of(rows), "perturbation", [("SD", 0.2, "SD", 0.0)])
    assert v["verdict"] == "supported" and v["supported_by"] == ["SD c*K 11.25"]
    assert v["support"] == ["SD c*K 11.25 Gamma 0.2: 3 of 5 seeds irregular (T_d 4.00 x dry, slow fraction 0.00), "
                            "against 0 of 5 in SD without vibration"]
    assert v["supported_cells"] == [["SD", 11.25, 0.2]]
    # 2 of 5 vibrated seeds irregular, 3 arched late: judged but undecided, and the verdict says why
    rows = [r for r in rows if r["vib_gamma"] == 0.0] + [row("SD", 11.25, td=4.0, gamma=0.2) for _ in range(2)] + \
        [row("SD", 11.25, "arched", None, arrest=2.0, gamma=0.2) for _ in range(3)]
    v = bs.verdict(cells_of(rows), "perturbation", [("SD", 0.2, "SD", 0.0)])
    assert v["verdict"] == "open" and v["cells_short_of_seeds"] == [
        "SD c*K 11.25 Gamma 0.2 undecided: 2 of 5 seeds irregular (3 support), 5 neither arched within 0.5 s nor "
        "emptied within 2x dry (0 refute)"]
    for i, r in enumerate(rows):
        r["cpu_s"] = 1800.0 + 360.0 * (i % 3)       # median 2160 s: 5 more seeds 3 CPU-h
    (text,) = bs.verdict(cells_of(rows), "perturbation", [("SD", 0.2, "SD", 0.0)])["cells_short_of_seeds"]
    assert text.endswith("(0 refute); 5 more seeds: about 3.0 CPU-h")
    # irregular with vibration and without it: not a test of the vibration, and the verdict says so
    rows = [row("SD", 11.25, td=4.0, gamma=g) for g in (0.0, 0.2) for _ in range(5)]
    v = bs.verdict(cells_of(rows), "perturbation", [("SD", 0.2, "SD", 0.0)])
    assert v["verdict"] == "open" and v["cells_short_of_seeds"] == [
        "SD c*K 11.25 Gamma 0.2 irregular (5 of 5), and so is SD without it (5 of 5): no test of it"]


def test_vibration_comparison_gives_fishers_exact_p_against_the_unvibrated_twin():
    rows = ([row("SD", 11.25, td=4.0) for _ in range(1)] + [row("SD", 11.25, td=1.3) for _ in range(9)] +
            [row("SD", 11.25, td=4.0, gamma=0.2) for _ in range(3)] + [row("SD", 11.25, td=1.3, gamma=0.2) for _ in range(7)] +
            [row("SD", 5.0, td=1.0, gamma=0.5) for _ in range(5)])     # no twin without vibration: left out
    (v,) = bs.vibration_comparison(cells_of(rows))
    assert (v["irregular_with"], v["n_with"], v["irregular_without"], v["n_without"]) == (3, 10, 1, 10)
    assert v["fisher_p"] == pytest.approx(0.5820433, abs=1e-6)     # hypergeometric sum, by hand: 0.582
    (line,) = br.vibration_lines([v])
    assert "SD c*K 11.25 Gamma 0.2: 3 of 10 against 1 of 10, p = 0.58" in line


def test_dry_reference_gives_the_median_and_range_of_its_seeds():
    class Rec:
        def __init__(self, td, rate):
            self.t, self.mass, _ = discharge(lambda x: rate, t_end=2.0 / rate + 0.2)
            self.meta, self.case = {"T_d_s": td}, f"dry-{td}"
    ref = bs.dry_reference([Rec(1.02, 1.0), Rec(0.98, 1.1), Rec(1.10, 0.9)])
    assert ref["n"] == 3 and ref["T_d_s"] == 1.02
    assert (ref["T_d_min_s"], ref["T_d_max_s"]) == (0.98, 1.10)
    assert ref["steady_rate_kg_s"] == pytest.approx(1.0, rel=0.02)
    assert ref["t90_s"] == pytest.approx(0.9 * 2.0 / 1.0, rel=0.02)       # 90 % of m0 = 2 kg at the median rate


def test_physical_row_sets_the_k1_records_beside_the_paper():
    def r(design, cstar, K, td, outcome="empty", gamma=0.0):
        return {"design": design, "cstar": cstar, "K": K, "vib_gamma": gamma, "outcome": outcome, "T_d_s": td,
                "T_d_over_dry": None if td is None else td / 1.0}
    rows = [r("VW", 0.1, 1.0, 1.0), r("VW", 0.1, 1.0, 1.2), r("VW", 0.1, 14.0, 5.0),    # K 14: not the row
            r("VW", 0.1, 1.0, 9.0, gamma=0.2), r("SW", 0.25, 1.0, None, "arched")]
    row = bs.physical_row(rows)
    assert row["0.1"]["paper_T_s"] == 25.34 and row["0.1"]["paper_over_dry"] == pytest.approx(25.34 / 0.88)
    vw = row["0.1"]["VW"]
    assert vw["n"] == 2 and vw["T_d_s"]["median"] == pytest.approx(1.1) and vw["T_d_over_dry"]["max"] == 1.2
    assert row["0.25"]["SW"]["outcomes"] == {"arched": 1} and row["0.25"]["SW"]["T_d_s"]["n"] == 0
    assert row["0.5"]["paper_T_s"] is None and "VW" not in row["0.5"]


def test_report_names_the_slowest_k1_record_of_any_design(tmp_path):
    def r(design, cstar, td):
        return {"design": design, "cstar": cstar, "K": 1.0, "vib_gamma": 0.0, "outcome": "empty", "T_d_s": td,
                "T_d_over_dry": td}
    # the slowest (SW at c* 1) is not the last design of the last row (VW): the sentence must find it
    summary = {"physical_row": bs.physical_row([r("SW", 1.0, 1.19), r("VW", 1.0, 1.03), r("VW", 0.1, 1.0)])}
    (tmp_path / "bm").mkdir()
    (tmp_path / "tr").mkdir()
    text = br.report(dict(bs.analyse(tmp_path / "bm", tmp_path / "tr"), **summary))
    text = text if isinstance(text, str) else "\n".join(text)
    assert "took 1.19 x its dry T_d (SW, c* 1)" in text


def test_alpha_answers_follow_the_criteria():
    """Alpha falls towards blockage: rank correlation with c*K < 0 at p < 0.05 over the emptied records and
    the dry controls; the irregular seeds are apart when every one's 95 % upper bound is below every other
    emptied seed's lower bound."""
    def rec(design, x, alpha, seed, irregular=False, td=1.0, half=0.01):
        case = f"bridge-model/{design}-{x}-s{seed}"
        r = {"case": case, "design": design, "cstarK": x, "K": x / 0.75 if x else 0.0, "cstar": 0.75 if x else 0.0,
             "T_d_s": td, "irregular_seed": irregular, "vib_gamma": 0.0, "T_d_over_dry": td}
        f = {"success": True, "alpha": alpha, "intervals": {"alpha": {"lo2": alpha - half, "hi2": min(alpha + half, 1.0)}}}
        return r, {case: {"fits": {"mass": {"whole": f}}}}
    parts = ([rec("dry-V", 0.0, 1.0, s) for s in range(1, 4)] + [rec("VW", 1.0, 0.99, 1), rec("VW", 4.5, 0.9, 1)] +
             [rec("VW", 10.5, a, s, irregular=True, td=4.0) for s, a in ((1, 0.7), (2, 0.6), (3, 0.8))])
    rows = [r for r, _ in parts]
    fits = {k: v for _, f in parts for k, v in f.items()}
    b = bs.alpha_block(rows, fits)["VW"]
    assert b["falls_towards_blockage"] is True and b["rank_alpha_cK"]["rho"] < 0 and b["rank_alpha_cK"]["n"] == 8
    assert b["irregular_apart"] is True and b["calm_lowest_lo2"] == pytest.approx(0.89)
    # one irregular seed at alpha 1 (interval reaching the others'): not apart
    r, f = rec("VW", 10.5, 1.0, 4, irregular=True, td=4.0)
    b2 = bs.alpha_block(rows + [r], fits | f)["VW"]
    assert b2["irregular_apart"] is False
    # alpha rising with c*K: no; VD with only its dry controls at one c*K: undefined
    up = [(dict(r, case=r["case"] + "u"), {r["case"] + "u": {"fits": {"mass": {"whole": dict(
        fits[r["case"]]["fits"]["mass"]["whole"], alpha=1.0 - fits[r["case"]]["fits"]["mass"]["whole"]["alpha"] + 0.5)}}}})
          for r in rows if r["design"] == "VW"]
    rows_up = [r for r in rows if r["design"] == "dry-V"] + [r for r, _ in up]
    fits_up = fits | {k: v for _, f in up for k, v in f.items()}
    assert bs.alpha_block(rows_up, fits_up)["VW"]["falls_towards_blockage"] is False
    assert bs.alpha_block(rows, fits)["VD"]["falls_towards_blockage"] is None
    assert "VW: alpha falls towards blockage: yes" in bs.alpha_sentence(bs.alpha_block(rows, fits))


def test_steady_rate_of_a_record_with_a_wall_residue_is_over_the_mass_that_left(tmp_path):
    """11 % of the mass stays on the walls: the 10-90 % steady rate is taken over the mass that left
    (over the initial mass, 90 % is never reached and the rate was undefined)."""
    from test_observables import write_record
    rec = write_record(tmp_path / "wet", T=2.0, residue=0.11, t_end=3.0)
    rate = 0.89 * rec.mass[0] / 2.0                         # constant rate of the synthetic discharge (kg/s)
    assert records.startup_and_steady(rec.t, rec.mass)["steady_rate_kg_s"] is None
    dry = {"T_d_s": 2.0, "t10_s": 0.2, "steady_rate_kg_s": rate}
    row = bs.record_row(rec, "bridge-model", dry)
    assert row["steady_over_dry"] == pytest.approx(1.0, rel=0.02) and row["T_d_over_dry"] == pytest.approx(1.0)


def test_stop_rule_reruns_are_set_beside_their_twins_and_a_restart_is_seen():
    """A 5 s rerun leaves the study's rows and is paired with its 1 s twin (same design, c* K, Gamma, seed);
    fewer spheres left than the twin reads as a restart, as many as no restart; a rerun without a twin has none."""
    rows, pairs = bs.stop_rule_pairs([stop_row(3, 1.0, 2882), stop_row(5, 1.0, 2785), stop_row(3, 5.0, 2882),
                                      stop_row(5, 5.0, 2700), stop_row(7, 5.0, 100)])
    assert [x["case"] for x in rows] == ["SD-s3-1.0", "SD-s5-1.0"]
    assert [(x["twin"], x["restarted"]) for x in pairs] == [("SD-s3-1.0", False), ("SD-s5-1.0", True), (None, None)]


def stop_row(seed, stall, n_left, design="SD", rule="erasure", outcome="arched", tag=""):
    """A study row as record_row makes it, with only what the stop-rule pairing reads."""
    return {"case": f"{design}-s{seed}-{stall}{tag}", "design": design, "cstarK": 11.25, "vib_gamma": 0.0,
            "seed": seed, "stall_t_s": stall, "outcome": outcome, "sim_end_s": 1.0 + stall, "n_left": n_left,
            "exit_rule": rule, "T_d_over_dry": None, "t_max_s": 40.0, "h_bed_m": 0.2062}


def test_a_crossing_rule_rerun_takes_its_erasure_twins_place_in_the_cells():
    """The same seed rerun under the outlet-crossing exit rule replaces the older record in the study's rows and
    is shown beside it; a crossing-rule record with no older twin is an ordinary study row."""
    old, new = stop_row(3, 1.0, 359), stop_row(3, 1.0, 120, rule="crossing", outcome="empty-with-residue", tag="-x")
    fresh = stop_row(4, 1.0, 0, rule="crossing", outcome="empty")
    rows, pairs = bs.stop_rule_pairs([old, stop_row(5, 1.0, 300), new, fresh])
    assert sorted(x["case"] for x in rows) == ["SD-s3-1.0-x", "SD-s4-1.0", "SD-s5-1.0"]
    assert [(x["case"], x["twin"], x["exit_rule"], x["restarted"]) for x in pairs] == [
        ("SD-s3-1.0-x", "SD-s3-1.0", "crossing", True)]
    # from another packing (a twin made from an older fill): no replay, so no restart can be read
    rows, pairs = bs.stop_rule_pairs([old, new | {"h_bed_m": 0.2073}])
    assert [(x["replay"], x["restarted"]) for x in pairs] == [(False, None)]
    # capped at 15 s and still flowing there: shown beside its twin, which keeps its place
    capped = new | {"outcome": records.CENSORED, "t_max_s": 15.0}
    rows, pairs = bs.stop_rule_pairs([old, capped])
    assert [x["case"] for x in rows] == ["SD-s3-1.0"] and [x["twin"] for x in pairs] == ["SD-s3-1.0"]
    # capped at 15 s but ended by the stop rule before it: the same record a 40 s cap makes, so it replaces
    rows, _ = bs.stop_rule_pairs([old, new | {"t_max_s": 15.0}])
    assert [x["case"] for x in rows] == ["SD-s3-1.0-x"]


def test_records_stopped_within_a_window_of_their_last_outlet_crossing_are_listed(tmp_path):
    """From record.csv alone: a record whose count above the outlet still fell 0.1 s before the stop rule ended
    it is listed as stopped after a flow; one whose spheres all crossed at the opening, as an arch at the opening;
    one a whole window after its last crossing, not at all."""
    def row(t_crossed, end, outcome="arched"):
        return stop_row(1, 1.0, 300, outcome=outcome) | {"t_crossed_s": t_crossed, "sim_end_s": end,
                                                         "crossed_in_window": 2}
    rows = [row(6.0, 6.1, "empty-with-residue") | {"case": "flow"}, row(0.04, 1.0) | {"case": "opening"},
            row(3.0, 4.0) | {"case": "waited"}, row(None, 1.0) | {"case": "none-left"}]
    early = bs.ended_early(rows)
    assert [(x["case"], x["at_opening"], x["since_crossing_s"]) for x in early] == [
        ("flow", False, pytest.approx(0.1)), ("opening", True, pytest.approx(0.96))]


def test_the_last_outlet_crossing_is_the_first_sample_at_the_lowest_count():
    t = np.arange(8) * 0.01
    assert records.last_crossing(t, [10, 10, 9, 10, 9, 8, 9, 8]) == pytest.approx(0.05)   # flickers count once
    assert records.last_crossing(t, [10] * 8) is None


def test_the_summary_sentence_names_the_records_stopped_in_mid_flow():
    early = [{"case": "bridge-model/VW-a", "design": "VW", "at_opening": False},
             {"case": "bridge-model/SD-b", "design": "SD", "at_opening": True}]
    assert bs._mid_flow_clause(early, {"case": "bridge-model/VW-a"}) == (
        "; 1 record(s) of VW in the cells, the slowest among them, were stopped by the older exit rule while spheres still "
        "crossed the outlet, so their T_d is a lower bound")
    assert "slowest" not in bs._mid_flow_clause(early, {"case": "bridge-model/VW-c"})
    assert bs._mid_flow_clause(early[1:]) == ""
    assert bs._mid_flow_clause([early[0] | {"in_cells": False}]) == ""      # replaced by its crossing-rule rerun


def test_t90_tells_a_slow_body_from_a_tail_of_late_spheres(tmp_path):
    """Two records with the same T_d = 10 x dry: one whose whole mass leaves slowly, one that empties 95 % at
    the dry rate and lets the last 5 % trickle out over 9 s. T_d cannot tell them apart; t90 / dry can."""
    import json as _json
    from test_observables import write_record
    dry_rec = write_record(tmp_path / "dry", T=1.0)
    dry = bs.dry_reference([dry_rec])
    assert dry["t90_s"] == pytest.approx(0.9, abs=0.011)
    slow = write_record(tmp_path / "slow", T=10.0)
    tail = write_record(tmp_path / "tail", T=10.0)
    t = np.round(np.arange(0, 10.0 + 0.005, 0.01), 10)
    gone = np.where(t <= 0.95, t, 0.95 + 0.05 * (t - 0.95) / 9.05)          # fraction of the mass out
    m0 = tail.mass[0]
    rows = ["t_s,h_m,mass_in_silo_kg,n_in_silo"] + [
        f"{a:.4f},{0.2 * (1 - g):.9f},{m0 * (1 - g):.9f},{int(round(3000 * (1 - g)))}" for a, g in zip(t, gone)]
    (tmp_path / "tail" / "record.csv").write_text("\n".join(rows) + "\n")
    tail = records.read_case(tmp_path / "tail")
    r_slow, r_tail = (bs.record_row(r, "bridge-model", dry) for r in (slow, tail))
    assert r_slow["T_d_over_dry"] == pytest.approx(10.0) and r_tail["T_d_over_dry"] == pytest.approx(10.0)
    assert r_slow["t90_over_dry"] == pytest.approx(10.0, rel=0.02)
    assert r_tail["t90_over_dry"] == pytest.approx(1.0, rel=0.02)
    # an arch has no t90
    arch = write_record(tmp_path / "arch", T=1.0, arch_at=0.3, t_end=1.5)
    assert bs.record_row(arch, "bridge-model", dry)["t90_over_dry"] is None


def test_fracosc_classes_are_counted_against_the_dem_outcome():
    """Each fitted record's fracosc class (its alpha alone) lands in the row of its DEM outcome; the
    report's table says how many match the class that outcome should have."""
    import fracosc
    from fracosc import regime

    def rec(x, alpha, seed, td, irregular=False):
        case = f"bridge-model/VW-{x}-s{seed}"
        return ({"case": case, "design": "VW", "cstarK": x, "K": x / 0.75, "cstar": 0.75, "T_d_s": td,
                 "irregular_seed": irregular, "vib_gamma": 0.0, "T_d_over_dry": td},
                {case: {"fits": {"mass": {"whole": {"success": True, "alpha": alpha}}}}})
    low, mid = regime.BLOCKED_MAX / 2, (regime.BLOCKED_MAX + regime.MASS_FLOW_MIN) / 2
    parts = [rec(1.0, 1.0, 1, 1.0), rec(1.0, mid, 2, 1.0),                  # flowed: matched, not matched
             rec(4.5, low, 1, 5.0, True), rec(4.5, mid, 2, 5.0, True),      # irregular: blocked, matched
             rec(18, low, 1, None)]                                          # arched: matched
    rows = [r for r, _ in parts]
    fits = {k: v for _, f in parts for k, v in f.items()}
    block = bs.alpha_block(rows, fits, fracosc)
    assert block["VW"]["vs_dem"] == {"flowed": {"mass flow": 1, "irregular flow": 1},
                                     "irregular": {"blocked": 1, "irregular flow": 1}, "arched": {"blocked": 1}}
    table = "\n".join(br.dem_class_table(block))
    assert "| VW | flowed | **1** | 1 | 0 | 1 of 2 |" in table
    assert "| VW | irregular | 0 | **1** | 1 | 1 of 2 |" in table
    assert "| VW | arched | 0 | 0 | **1** | 1 of 1 |" in table
    assert br.dem_class_table(bs.alpha_block(rows, fits)) == []       # no fracosc: no table
