"""Intermittency measures (analysis.core.records) and the bridge-model study (analysis.bridge_model: its cells,
verdicts, answers, perturbation, alpha and stop-rule tables, every label the classifier's) on synthetic
discharges whose answer is known."""
import json
from pathlib import Path

import numpy as np
import scipy.stats
import pytest

from analysis.bridge_model import __main__ as bridge_main, alpha_trend, cells as bm_cells, compute as bs, load, perturbation, plan as bm_plan
from analysis.bridge_model import render as br
from analysis.core import records
from analysis.core.stats import clopper_pearson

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


def test_start_up_delay_and_steady_rate_are_reported_apart():
    t, m, _ = discharge(lambda x: 0.2 if x < 1.0 else 0.8)          # slow start, then 0.8 kg/s
    su = records.startup_and_steady(t, m)
    assert su["t_first_s"] == pytest.approx(1.0, abs=0.02)           # 10 % of 2 kg at 0.2 kg/s
    assert su["steady_rate_kg_s"] == pytest.approx(0.8, rel=0.02)


IRREGULAR_SHAPES = ("S-shaped", "intermittent", "slowed body")


def row(design="SW", cstarK=10.0, outcome="empty", shape="mass flow", t90=1.0, td=1.0, arrest=None, gamma=0.0,
        seed=1, residue=0.0, share=None, paper_like=False):
    """A study row as record_row makes it: the classifier's label fields (ratios to dry) and what the study adds."""
    arched = outcome == "arched"
    r = {"design": design, "cstarK": cstarK, "cstar": 0.75, "K": cstarK / 0.75, "vib_gamma": gamma, "seed": seed,
         "outcome": outcome, "shape": None if arched else shape, "irregular": not arched and shape in IRREGULAR_SHAPES,
         "paper_like": None if arched else paper_like, "T_d": None if arched else td, "t90": t90,
         "T_d_over_dry": None if arched else td, "t90_over_dry": t90, "residue": residue, "wall_share": share,
         "stop_outcome": "arched" if arched else "empty", "arrest_s": arrest,
         "case": f"bridge-model/{design}-{cstarK}-s{seed}-g{gamma}", "cpu_s": None}
    r["fast_outcome"] = load.fast_outcome(r)
    return r


def slow(design="SW", cstarK=10.0, **kw):
    return row(design, cstarK, **({"shape": "slowed body", "t90": 3.5, "td": 4.0} | kw))


def tail(design="SW", cstarK=10.0, **kw):
    return row(design, cstarK, **({"shape": "tail", "t90": 1.3, "td": 6.0} | kw))


def arch(design="SW", cstarK=20.0, arrest=0.2, **kw):
    return row(design, cstarK, outcome="arched", t90=None, td=None, arrest=arrest, **kw)


def test_a_cell_counts_the_classifiers_outcomes_and_shapes():
    rs = ([slow(seed=s, outcome="wall film", residue=0.1, share=0.9) for s in (1, 2)] + [tail(seed=3)] +
          [row(seed=4), arch(cstarK=10.0, seed=5)])
    (c,) = bm_cells.cell_table(rs).values()
    assert c["outcomes"] == {"empty": 2, "wall film": 2, "arched": 1}
    assert c["shapes"] == {"slowed body": 2, "tail": 1, "mass flow": 1}
    assert c["n_irregular_seeds"] == 2 and not c["irregular"]                 # a tail is not irregular
    assert (c["n_arched"], c["p_arch"]) == (1, 0.2)
    assert (c["p_arch_lo"], c["p_arch_hi"]) == pytest.approx(clopper_pearson(1, 5)[1:])
    assert c["residue_pct"]["max"] == pytest.approx(10.0) and c["wall_share"]["min"] == 0.9
    assert c["t90_over_dry"]["n"] == 4                                        # the arch has no body
    assert c["by_shape"]["tail"]["T_d_over_dry"]["max"] == 6.0
    assert c["seeds"] == [1, 2, 3, 4, 5]


def test_a_hypothesis_is_supported_refuted_or_open_by_the_rules():
    pairs = [("SW", "SD")]
    # SW: 3 of 5 slowed bodies at c*K 10, SD flows fast there; both arch at 20, flow at 5
    rows = ([row("SW", 5.0, seed=s) for s in range(5)] + [slow("SW", 10.0, seed=s) for s in range(3)] +
            [row("SW", 10.0, seed=s) for s in (3, 4)] + [arch("SW", seed=s) for s in range(5)] +
            [row("SD", x, seed=s) for x in (5.0, 10.0) for s in range(5)] + [arch("SD", seed=s) for s in range(5)])
    v = bm_cells.verdict(bm_cells.cell_table(rows), "wall bridges", pairs)
    assert v["verdict"] == "supported" and v["supported_by"] == ["SW c*K 10"]
    assert v["support"] == ["SW c*K 10: 3 of 5 seeds irregular (slowed body 3; t90 3.50 x dry), against 0 of 5 in SD c*K 10"]
    # the same cell of tails (T_d 6x dry, the body at the dry pace): never support
    tails = [r for r in rows if not (r["design"] == "SW" and r["cstarK"] == 10.0)] + [tail("SW", 10.0, seed=s) for s in range(5)]
    assert bm_cells.verdict(bm_cells.cell_table(tails), "wall bridges", pairs)["verdict"] == "open"
    # every band seed arches at once or empties within 2x dry: refuted
    fast = [r for r in rows if not (r["design"] == "SW" and r["cstarK"] == 10.0)] + [row("SW", 10.0, seed=s) for s in range(5)]
    assert bm_cells.verdict(bm_cells.cell_table(fast), "wall bridges", pairs)["verdict"] == "refuted"
    # only 2 seeds at the band's middle: open, naming the cell short of seeds
    short = [r for r in fast if not (r["design"] == "SW" and r["cstarK"] == 10.0)] + [row("SW", 10.0, td=2.5, seed=s) for s in range(2)]
    v = bm_cells.verdict(bm_cells.cell_table(short), "wall bridges", pairs)
    assert v["verdict"] == "open" and any("c*K 10" in m and "2/5" in m for m in v["cells_short_of_seeds"])
    # the matched SD cell has 1 seed: open, and what is missing names SD there
    twin_short = [r for r in rows if not (r["design"] == "SD" and r["cstarK"] == 10.0)] + [row("SD", 10.0)]
    v = bm_cells.verdict(bm_cells.cell_table(twin_short), "wall bridges", pairs)
    assert v["verdict"] == "open" and v["cells_short_of_seeds"] == ["SD c*K 10 (1/5 seeds, the matched cell of irregular SW)"]


def test_the_factor_sentence_says_what_the_factor_does_from_the_counts():
    rows = ([row("VW", 7.5, outcome="wall film", residue=r, share=sh, t90=1.9, td=4.0, seed=s)
             for s, (r, sh) in enumerate([(0.09, 0.81), (0.12, 1.0)] * 2 + [(0.1, 0.9)])] +
            [tail("VW", 4.5, seed=s, td=5.0 + s) for s in range(5)] + [slow("VW", 10.5, seed=s) for s in range(5)] +
            [arch("VW", 18.0, seed=s) for s in range(5)] +
            [row("VD", x, seed=s) for x in (4.5, 7.5, 10.5, 18.0) for s in range(5)] + [arch("VD", 30.0, seed=s) for s in range(5)])
    text = bm_cells.factor_sentence(bm_cells.cell_table(rows), "wall bridges", [("VW", "VD")])
    assert text == ("Wall bridges: VW against VD: a wall film of 9-12 % of the mass (81-100 % of it on the walls) at "
                    "c*K 7.5 (5 of 5 seeds; VD: 0); a tail (T_d 5.0-9.0x dry with t90 1.3x) at c*K 4.5 (5 of 5 seeds; "
                    "VD: 0); a slowed body (t90 3.5x dry) at c*K 10.5 (5 of 5 seeds; VD: 0); every seed arches from "
                    "c*K 18 on (VD: 30).")


def test_the_design_answers_are_yes_no_or_open():
    cells = bm_cells.cell_table([slow("VW", 10.5, seed=s) for s in range(3)] + [row("VW", 10.5, seed=s) for s in (3, 4)] +
                          [row("SD", 1.0)] + [row("SW", 3.0, seed=s) for s in range(5)] + [slow("VD", 2.0)])
    assert bm_cells.design_answers(cells, "VW")[0] == "yes"
    assert bm_cells.design_answers(cells, "SD")[0] == "no"           # one seed, not irregular: nothing to wait for
    assert bm_cells.design_answers(cells, "SW")[0] == "no"
    assert bm_cells.design_answers(cells, "VD")[0] == "open"         # 1 of 1 irregular: 4 more seeds could make 3
    assert bm_cells.design_answers(cells, "VW", "paper_like")[0] == "no"


def test_the_band_is_where_outcomes_change_plus_one_each_side():
    rows = [row("VD", x) for x in (1.0, 3.0, 6.0)] + [arch("VD", 10.0, arrest=0.1)] + \
           [arch("VD", x, arrest=0.1) for x in (20.0, 40.0)]
    assert bm_cells.band(bm_cells.cell_table(rows), "VD") == [3.0, 6.0, 10.0, 20.0]


def test_band_plan_fills_every_band_cell_and_its_matched_cell_to_five_seeds(tmp_path):
    def seeded(maker, design, x, seed, cstar=0.5, **kw):
        r = maker(design, x, seed=seed, **kw)
        r.update(cstar=cstar, K=x / cstar)
        return r
    rows = ([seeded(row, "SW", 2.0, 1), seeded(row, "SW", 5.0, 1), seeded(slow, "SW", 10.0, 1), seeded(slow, "SW", 10.0, 3),
             seeded(arch, "SW", 20.0, 1), seeded(arch, "SW", 40.0, 1)] +
            [seeded(row, "SD", 10.0, s, cstar=0.75) for s in range(1, 6)] + [seeded(arch, "SD", 20.0, 2)])
    cells = bm_cells.cell_table(rows)
    assert bm_cells.band(cells, "SW") == [5.0, 10.0, 20.0, 40.0]
    plan = bm_plan.band_plan(rows, cells, planned={"SW-K40-c0.50-s2"})
    by = lambda d, x: [(c, k, s) for dd, c, k, s in plan if dd == d and c * k == x]
    assert by("SW", 10.0) == [(0.5, 20.0, 2), (0.5, 20.0, 4), (0.5, 20.0, 5)]        # seeds 1 and 3 exist
    assert by("SW", 20.0) == [(0.5, 40.0, 3), (0.5, 40.0, 4), (0.5, 40.0, 5)]        # s2 is in another table
    assert by("SW", 2.0) == [] and by("SD", 10.0) == []
    assert by("SD", 5.0) == [(0.5, 10.0, s) for s in range(1, 6)]                     # no record: SW's (c*, K)
    text, cpu = bm_plan.plan_table(plan, {"SW": {"cpu_s": {"median": 360.0}}})
    lines = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert lines[0].split() == ["description", "cstar", "seed", "law", "walls", "force_factor", "t_max", "stall_t"]
    assert "SW-K20-c0.50-s2 0.50 2 'scholtes' 'wet' 20.0 40.0 1.0".split() in [ln.split() for ln in lines]
    assert len(lines) == len(plan) + 1 and cpu == pytest.approx(360.0 * sum(d == "SW" for d, *_ in plan))
    import sweep_table  # the sweep runner reads the table: one silo.py command per case
    (tmp_path / "plan.table").write_text(text)
    cases = sweep_table.read_table(tmp_path / "plan.table", sweep_table.silo_options())
    assert [c[1] for c in cases] == [bm_plan.plan_case_name(*p) for p in plan]
    (tmp_path / "bridge-model-4-x.table").write_text("# x\ndescription cstar\nSW-K20-c0.50-s3 0.5\n")
    assert bm_plan.planned_cases(tmp_path) == {"SW-K20-c0.50-s3"}
    for d in ("bm", "tr"):
        (tmp_path / d).mkdir()
    args = ["--bridge-model", str(tmp_path / "bm"), "--transition", str(tmp_path / "tr"), "--plan", str(tmp_path / "plan.table")]
    assert bridge_main.main(args) == 2 and (tmp_path / "plan.table").read_text() == text


def vibrated_rows(late_irregular=3):
    """SD c*K 11.25: seeds 1-10 without vibration (none irregular), and at Gamma 0.2 seeds 1-5 with one
    intermittent seed and seeds 6-10 with `late_irregular` irregular ones (the extension)."""
    rows = [row("SD", 11.25, seed=s) for s in range(1, 11)]
    rows += [row("SD", 11.25, gamma=0.2, seed=s, shape="intermittent" if s == 5 else "mass flow", td=2.7 if s == 5 else 1.3)
             for s in range(1, 6)]
    rows += [slow("SD", 11.25, gamma=0.2, seed=s) if s - 5 <= late_irregular else row("SD", 11.25, gamma=0.2, seed=s)
             for s in range(6, 11)]
    return rows


def test_the_perturbation_verdict_rests_on_seeds_one_to_five():
    """3 irregular seeds among seeds 6-10 would meet the rule on 10 seeds; the verdict reads seeds 1-5 only: open."""
    rows = vibrated_rows(late_irregular=3)
    cells = bm_cells.cell_table(rows)
    assert cells["SD|11.25|0.2"]["irregular"]                     # what the extension would have said
    v = perturbation.perturbation_verdict(perturbation.pre_registered_cells(rows, cells))
    assert v["verdict"] == "open" and v["seeds"] == [1, 2, 3, 4, 5]
    assert v["cells_short_of_seeds"][0].startswith("SD c*K 11.25 Gamma 0.2 undecided: 1 of 5 seeds irregular")
    pre, ext = perturbation.vibration_comparison(rows, cells)
    assert (pre["seeds"], pre["exploratory"], pre["irregular_with"], pre["n_with"]) == ("seeds 1-5", False, 1, 5)
    assert (ext["exploratory"], ext["irregular_with"], ext["n_with"], ext["irregular_without"]) == (True, 4, 10, 0)
    assert (ext["difference"], ext["difference_lo"], ext["difference_hi"]) == pytest.approx(perturbation.diff_interval(4, 10, 0, 10))
    # 3 of seeds 1-5 irregular: supported by the seeds fixed in advance
    early = [r for r in rows if r["vib_gamma"] == 0 or r["seed"] > 3] + [slow("SD", 11.25, gamma=0.2, seed=s) for s in (1, 2, 3)]
    assert perturbation.perturbation_verdict(perturbation.pre_registered_cells(early, bm_cells.cell_table(early)))["verdict"] == "supported"


def test_the_difference_in_proportions_has_an_exact_conservative_interval():
    d, lo, hi = perturbation.diff_interval(3, 10, 1, 10)
    level = 0.95 ** 0.5
    _, lo1, hi1 = clopper_pearson(3, 10, level)
    _, lo0, hi0 = clopper_pearson(1, 10, level)
    assert d == pytest.approx(0.2) and (lo, hi) == pytest.approx((lo1 - hi0, hi1 - lo0))
    assert lo < 0 < hi and hi - lo > clopper_pearson(3, 10)[2] - clopper_pearson(3, 10)[1]
    # coverage: at p1 = p0 = 0.3, n = 5, the interval holds 0 in at least 95 % of the outcomes
    pmf = scipy.stats.binom.pmf(np.arange(6), 5, 0.3)
    cover = sum(pmf[a] * pmf[b] for a in range(6) for b in range(6)
                if perturbation.diff_interval(a, 5, b, 5)[1] <= 0 <= perturbation.diff_interval(a, 5, b, 5)[2])
    assert cover >= 0.95


def test_dry_reference_gives_the_classifiers_reference_and_the_start_up_pace():
    class Rec:
        def __init__(self, td, rate):
            self.t, self.mass, _ = discharge(lambda x: rate, t_end=2.0 / rate + 0.2)
            self.meta, self.case = {"T_d_s": td}, f"dry-{td}"
    ref, d = load.dry_reference([Rec(1.02, 1.0), Rec(0.98, 1.1), Rec(1.10, 0.9)])
    assert ref.n == 3 and ref.T_d == 1.02 and (d["T_d_min_s"], d["T_d_max_s"]) == (0.98, 1.10)
    assert d["steady_rate_kg_s"] == pytest.approx(1.0, rel=0.02)
    assert d["t90_s"] == ref.t90 == pytest.approx(0.9 * 2.0 / 1.0, rel=0.02)       # 90 % of m0 = 2 kg


def test_physical_row_sets_the_k1_records_beside_the_paper():
    def r(design, cstar, K, td, outcome="empty", gamma=0.0):
        return {"design": design, "cstar": cstar, "K": K, "vib_gamma": gamma, "outcome": outcome, "T_d": td,
                "shape": None if outcome == "arched" else "mass flow", "T_d_over_dry": None if td is None else td / 1.0}
    rows = [r("VW", 0.1, 1.0, 1.0), r("VW", 0.1, 1.0, 1.2), r("VW", 0.1, 14.0, 5.0),    # K 14: not the row
            r("VW", 0.1, 1.0, 9.0, gamma=0.2), r("SW", 0.25, 1.0, None, "arched")]
    out = bm_cells.physical_row(rows)
    assert out["0.1"]["paper_T_s"] == 25.34 and out["0.1"]["paper_over_dry"] == pytest.approx(25.34 / 0.88)
    vw = out["0.1"]["VW"]
    assert vw["n"] == 2 and vw["T_d_s"]["median"] == pytest.approx(1.1) and vw["T_d_over_dry"]["max"] == 1.2
    assert out["0.25"]["SW"]["outcomes"] == {"arched": 1} and out["0.25"]["SW"]["T_d_s"]["n"] == 0
    assert out["0.5"]["paper_T_s"] is None and "VW" not in out["0.5"]


def test_the_report_opens_with_the_headline_and_stays_short(tmp_path):
    (tmp_path / "bm").mkdir()
    (tmp_path / "tr").mkdir()
    summary = bs.analyse(tmp_path / "bm", tmp_path / "tr")
    text = br.report(summary)
    lines = text.splitlines()
    assert lines[0].startswith("# ") and lines[2] == summary["headline"]
    assert "A label depends on the stop rule: open" in summary["headline"]
    assert len(text.encode()) < 8000


def fit_of(alpha, rmse, half=0.01, partial=False):
    return {"fits": {"mass": {"whole": {"success": False, "alpha": alpha, "rmse": rmse, "partial": partial,
                                        "intervals": {"alpha": {"lo2": alpha - half, "hi2": min(alpha + half, 1.0)}}}}}}


def alpha_rows(design, alphas_rmse):
    """(rows, fits) of emptied records (h_bed 0.2 m) at (c*K, alpha, rmse m) each."""
    rows, fits = [], {}
    for i, (x, a, rmse) in enumerate(alphas_rmse):
        d = "dry-V" if x == 0 else design
        r = row(d, x, seed=i) | {"case": f"bridge-model/{d}-{x}-s{i}", "h_bed_m": 0.2}
        rows.append(r)
        fits[r["case"]] = fit_of(a, rmse)
    return rows, fits


def test_alpha_announces_blockage_only_over_fits_that_describe_the_records():
    """A fall of alpha with c*K among fits within 3 % of h_bed: yes. The same fall carried by records that eq. (8)
    misses by 13 % of h_bed: no, and the misfits are named."""
    good = [(0.0, 1.0, 0.003)] * 3 + [(1.0, 0.95, 0.003), (2.0, 0.9, 0.004), (4.0, 0.8, 0.004), (6.0, 0.7, 0.005)]
    rows, fits = alpha_rows("VW", good)
    b = alpha_trend.alpha_block(rows, fits)["VW"]
    assert b["announces_blockage"] == "yes" and b["rank_alpha_cK"]["rho"] < 0 and b["n_described"] == 7
    bad = [(0.0, 1.0, 0.003)] * 3 + [(1.0, 1.0, 0.003), (4.5, 0.2, 0.027), (7.5, 0.35, 0.028), (10.5, 0.6, 0.02)]
    rows, fits = alpha_rows("VW", bad)
    b = alpha_trend.alpha_block(rows, fits)["VW"]
    assert b["announces_blockage"] == "no" and b["rank_alpha_cK_all_flowed"]["rho"] < 0
    assert b["not_described_cstarK"] == [4.5, 7.5, 10.5] and b["not_described_rmse_pct"]["max"] == pytest.approx(14.0)
    assert "misses 3 by 10.0-14.0 % at c*K 4.5, 7.5, 10.5 (alpha 0.20-0.60: no reading); announces blockage: no" in \
        alpha_trend.alpha_sentence({"VW": b})
    # a partial fit (made to the stop rule's arch) of a wall film is left out
    rows[-1]["outcome"] = "wall film"
    fits[rows[-1]["case"]]["fits"]["mass"]["whole"]["partial"] = True
    assert alpha_trend.alpha_block(rows, fits)["VW"]["partial_left_out"] == [rows[-1]["case"]]


def stop_row(seed, stall, n_left, design="SD", rule="erasure", outcome="arched", tag="", shape=None, stop=None, t_max=40.0):
    """A study row as record_row makes it, with only what the stop-rule pairing reads."""
    return {"case": f"{design}-s{seed}-{stall}{tag}", "design": design, "cstarK": 11.25, "cstar": 0.75, "K": 15.0,
            "vib_gamma": 0.0, "seed": seed, "stall_t_s": stall, "outcome": outcome, "shape": shape,
            "stop_outcome": stop or outcome, "sim_end_s": 1.0 + stall, "n_left": n_left, "exit_rule": rule,
            "T_d": None, "t90": 0.2, "T_d_over_dry": None, "t_max_s": t_max, "h_bed_m": 0.2062}


def test_stop_rule_reruns_are_set_beside_their_twins_with_both_labels():
    """A 5 s rerun leaves the study's rows and is paired with its 1 s twin (same design, c*, K, Gamma, seed); the
    label (outcome, shape) is compared; fewer spheres left than the twin reads as a restart."""
    rows, pairs = load.stop_rule_pairs([stop_row(3, 1.0, 2882), stop_row(5, 1.0, 2785), stop_row(3, 5.0, 2882),
                                      stop_row(5, 5.0, 0, outcome="empty", shape="slowed body"), stop_row(7, 5.0, 100)])
    assert [x["case"] for x in rows] == ["SD-s3-1.0", "SD-s5-1.0"]
    assert [(x["twin"], x["label_changed"], x["restarted"]) for x in pairs] == [
        ("SD-s3-1.0", False, False), ("SD-s5-1.0", True, True), (None, None, None)]
    assert (pairs[1]["twin_outcome"], pairs[1]["outcome"], pairs[1]["shape"]) == ("arched", "empty", "slowed body")
    # another (c*, K) at the same c*K is another scene, not a twin
    other = stop_row(3, 1.0, 2882) | {"cstar": 0.6, "K": 18.75, "case": "other"}
    assert load.stop_rule_pairs([other, stop_row(3, 5.0, 2882)])[1][0]["twin"] is None
    # still flowing at a 15 s cap beside a 40 s twin: undecided, not a change
    capped = stop_row(3, 5.0, 300, outcome="still flowing", shape="slowed body", stop=records.CENSORED, t_max=15.0)
    (p,) = load.stop_rule_pairs([stop_row(3, 1.0, 300, outcome="wall film", shape="slowed body"), capped])[1]
    assert p["label_changed"] is None and p["censored_by_cap"]
    csv_text = br.stoprule_csv({"stop_rule": [p]})
    assert csv_text.splitlines()[0].startswith("rerun,kind,stall_t_s,exit_rule,t_max_s,outcome,shape,T_d_s,t90_s,sim_end_s,twin")
    assert csv_text.splitlines()[1].startswith("SD-s3-5.0,stall window,5,erasure,15,still flowing,slowed body,,0.2,6,SD-s3-1.0")


def test_a_crossing_rule_rerun_takes_its_erasure_twins_place_in_the_cells():
    """The same seed rerun under the outlet-crossing exit rule replaces the older record in the study's rows and
    is shown beside it; a 5 s crossing rerun is paired with the 1 s crossing record."""
    old = stop_row(3, 1.0, 359, outcome="wall film", shape="slowed body")
    new = stop_row(3, 1.0, 120, rule="crossing", outcome="wall film", shape="slowed body", tag="-x")
    new5 = stop_row(3, 5.0, 120, rule="crossing", outcome="wall film", shape="slowed body", tag="-x5")
    fresh = stop_row(4, 1.0, 0, rule="crossing", outcome="empty", shape="mass flow")
    rows, pairs = load.stop_rule_pairs([old, stop_row(5, 1.0, 300), new, fresh, new5])
    assert sorted(x["case"] for x in rows) == ["SD-s3-1.0-x", "SD-s4-1.0", "SD-s5-1.0"]
    assert [(x["case"], x["twin"], x["kind"], x["label_changed"]) for x in pairs] == [
        ("SD-s3-5.0-x5", "SD-s3-1.0-x", "stall window", False), ("SD-s3-1.0-x", "SD-s3-1.0", "exit rule", False)]
    # capped at 15 s and still flowing there: shown beside its twin, which keeps its place
    capped = new | {"stop_outcome": records.CENSORED, "outcome": "still flowing", "t_max_s": 15.0}
    rows, pairs = load.stop_rule_pairs([old, capped])
    assert [x["case"] for x in rows] == ["SD-s3-1.0"] and [x["twin"] for x in pairs] == ["SD-s3-1.0"]


def test_records_stopped_within_a_window_of_their_last_outlet_crossing_are_listed():
    def one(t_crossed, end, outcome="arched"):
        return stop_row(1, 1.0, 300, outcome=outcome) | {"t_crossed_s": t_crossed, "sim_end_s": end, "crossed_in_window": 2}
    rows = [one(6.0, 6.1, "empty-with-residue") | {"case": "flow"}, one(0.04, 1.0) | {"case": "opening"},
            one(3.0, 4.0) | {"case": "waited"}, one(None, 1.0) | {"case": "none-left"}]
    early = load.ended_early(rows)
    assert [(x["case"], x["at_opening"], x["since_crossing_s"]) for x in early] == [
        ("flow", False, pytest.approx(0.1)), ("opening", True, pytest.approx(0.96))]


def test_the_last_outlet_crossing_is_the_first_sample_at_the_lowest_count():
    t = np.arange(8) * 0.01
    assert records.last_crossing(t, [10, 10, 9, 10, 9, 8, 9, 8]) == pytest.approx(0.05)   # flickers count once
    assert records.last_crossing(t, [10] * 8) is None


def as_design(rec, design, cstar=0.75, K=14.0, seed=1, stall=1.0, name=None):
    """Rewrite a written record's meta.json as a record of `design` (SW/VD/VW, or dry-V), and read it again."""
    path = Path(rec.path)
    meta = json.loads((path / "meta.json").read_text())
    law = "viscel-cap" if design[0] in "Vd" else "scholtes"
    meta.update(cstar=cstar, seed=seed, contact_law=law, case=name or path.name)
    meta["inputs"] |= {"capillary": {"force_factor": K}, "wall_bridges": {"model": "x"} if design.endswith("W") else None,
                       "record": {"stall_t_s": stall}, "t_max_s": 40.0}
    (path / "meta.json").write_text(json.dumps(meta))
    return records.read_case(path)


def test_the_study_labels_every_record_with_the_classifier_and_picks_up_new_reruns(tmp_path):
    """From record.csv to the summary: the rows carry the Label's fields, a tail is not irregular and a slowed body
    is; a *-stall5 rerun that appears later is paired with its twin on the next run, and stoprule.csv says so."""
    from analysis.core import classify
    from test_observables import write_record
    bm, tr = tmp_path / "bridge-model", tmp_path / "transition"
    for s in range(1, 4):
        as_design(write_record(bm / f"VD-dry-s{s}", T=1.0), "dry-V", cstar=0.0, seed=s)
    as_design(write_record(bm / "VW-K14-c0.75-s1", T=3.6), "VW")                 # slowed body
    tail_rec = write_record(bm / "VW-K14-c0.75-s2", T=1.0, t_end=1.2)
    t = np.round(np.arange(0, 4.0 + 0.005, 0.01), 10)
    gone = np.where(t <= 0.99, t, 0.99 + 0.01 * (t - 0.99) / 3.01)
    m0 = tail_rec.mass[0]
    (bm / "VW-K14-c0.75-s2" / "record.csv").write_text("t_s,h_m,mass_in_silo_kg,n_in_silo\n" + "".join(
        f"{a:.4f},{0.2 * (1 - g):.9f},{m0 * (1 - g):.9f},{int(round(3000 * (1 - g)))}\n" for a, g in zip(t, gone)))
    meta = json.loads((bm / "VW-K14-c0.75-s2" / "meta.json").read_text())
    meta.update(T_d_s=4.0, sim_end_s=4.0)
    (bm / "VW-K14-c0.75-s2" / "meta.json").write_text(json.dumps(meta))
    as_design(records.read_case(bm / "VW-K14-c0.75-s2"), "VW", seed=2)
    tr.mkdir()
    summary = bs.analyse(bm, tr)
    by = {r["case"].split("/", 1)[1]: r for r in summary["records"]}
    assert set(load.LABEL_FIELDS) <= set(by["VW-K14-c0.75-s1"])
    assert (by["VW-K14-c0.75-s1"]["shape"], by["VW-K14-c0.75-s1"]["irregular"]) == ("slowed body", True)
    assert (by["VW-K14-c0.75-s2"]["shape"], by["VW-K14-c0.75-s2"]["irregular"]) == ("tail", False)
    assert by["VW-K14-c0.75-s1"]["shape"] == classify.classify(records.read_case(bm / "VW-K14-c0.75-s1"),
                                                               classify.dry_reference([records.read_case(bm / f"VD-dry-s{s}")
                                                                                       for s in range(1, 4)])).shape
    assert summary["stop_rule"] == [] and "slowed_fraction" not in by["VW-K14-c0.75-s1"]
    # a case still being written (.tmp-*) is not read; once the campaign commits the 5 s rerun, the next run pairs it
    as_design(write_record(bm / ".tmp-1234-VW-K14-c0.75-s1-stall5", T=3.6), "VW", stall=5.0)
    assert bs.analyse(bm, tr)["stop_rule"] == []
    as_design(write_record(bm / "VW-K14-c0.75-s1-stall5", T=3.6), "VW", stall=5.0)
    summary = bs.analyse(bm, tr)
    (p,) = summary["stop_rule"]
    assert (p["case"], p["twin"], p["label_changed"]) == ("bridge-model/VW-K14-c0.75-s1-stall5",
                                                          "bridge-model/VW-K14-c0.75-s1", False)
    assert "VW-K14-c0.75-s1-stall5" not in {r["case"].split("/", 1)[1] for r in summary["records"]}
    tables = br.csv_tables(summary)
    assert tables["stoprule.csv"].count("\n") == 2 and "VW-K14-c0.75-s1-stall5" in tables["stoprule.csv"]
    assert "still flowing" in tables["cells.csv"].splitlines()[0].replace("_", " ")


def test_labels_old_new_sets_the_old_counts_beside_the_classifiers():
    cells = bm_cells.cell_table([slow("VW", 10.5, seed=s, outcome="wall film", residue=0.1, share=0.9) for s in range(5)])
    old = {"VW|10.5|0": {"n": 5, "n_irregular_seeds": 4, "outcomes": {"arched": 1, "empty-with-residue": 4}},
           "SD|1|0": {"n": 5, "n_irregular_seeds": 0, "outcomes": {"empty": 5}}}
    out = bm_cells.labels_old_new(cells, old)
    assert [(x["design"], x["irregular_old"], x["irregular_new"]) for x in out] == [("SD", 0, None), ("VW", 4, 5)]
    text = br.labels_old_new_csv({"labels_old_new": out})
    assert "VW,10.5,0,5,5,4,5,0,arched 1; empty-with-residue 4,wall film 5,slowed body 5" in text


def test_fracosc_classes_are_counted_against_the_classifiers_outcome():
    import fracosc
    from fracosc import regime
    low, mid = regime.BLOCKED_MAX / 2, (regime.BLOCKED_MAX + regime.MASS_FLOW_MIN) / 2
    made = [(row("VW", 1.0, seed=1), 1.0), (row("VW", 1.0, seed=2), mid), (slow("VW", 4.5, seed=1), low),
            (slow("VW", 4.5, seed=2), mid), (arch("VW", 18.0, seed=1), low)]
    rows, fits = [], {}
    for r, a in made:
        r = r | {"h_bed_m": 0.2}
        rows.append(r)
        fits[r["case"]] = fit_of(a, 0.002)
    block = alpha_trend.alpha_block(rows, fits, fracosc)
    assert block["VW"]["vs_dem"] == {"flowed": {"mass flow": 1, "irregular flow": 1},
                                     "irregular": {"blocked": 1, "irregular flow": 1}, "arched": {"blocked": 1}}
