"""analysis/transition on SYNTHETIC records with known outcomes."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

from analysis.transition import __main__ as tr_main, compute as tr, render as tr_render
from analysis.core import records, stats

H_BED = 0.2
N0 = 1000
M0 = 0.5
DT = 0.01


def _meta(name, cstar, seed, K, outcome, T_d, sim_end, stall_t=1.0, n_left=0, overrides=None, extra=None):
    cap = None
    if cstar > 0:
        cap = {"force_factor": K, "calibration": {"name": "scholtes-K1" + ("" if K == 1 else "+override"),
                                                  "bridge_force_factor": K}}
    inputs = {"capillary": cap, "record": {"stall_t_s": stall_t},
              "friction": {"mu_st": 0.92, "phi_w_deg": 21.0}, "contact_params": {"betan": 0.1}}
    if overrides:
        for key, value in overrides.items():
            (inputs["contact_params"] if key == "betan" else inputs["friction"])[key] = value
        inputs["overrides"] = list(overrides)
    meta = {"case": name, "cstar": cstar, "seed": seed, "h_bed_m": H_BED, "T_d_s": T_d,
            "blocked": outcome == "arched", "outcome": outcome, "n_left": n_left, "sim_end_s": sim_end,
            "yade_version": "synthetic", "git_commit": None, "status": "complete", "synthetic": True,
            "contact_law": "scholtes" if cstar > 0 else "hertz",
            "calibration": None if cstar == 0 else ("scholtes-K1" + ("" if K == 1 else "+override")),
            "inputs": inputs}
    meta.update(extra or {})
    return meta


def write_case(root, name, *, cstar, seed, K=1.0, outcome="empty", T_d=1.0, rate=None, stop_at=None,
               t_max=8.0, stall_t=1.0, stalls=(), overrides=None, residue=0):
    """A synthetic case: the spheres leave at a constant rate (fraction of N0 per s; default 1/T_d)
    with the flat `stalls` [(t0, t1)] inserted; 'arched' stops at the discharged fraction `stop_at`
    and stays for stall_t; 'censored' runs to t_max; 'empty-with-residue' leaves `residue` spheres."""
    folder = Path(root) / name
    folder.mkdir(parents=True)
    rate = rate if rate is not None else 1.0 / T_d
    end_frac = {"arched": stop_at, "t_max reached while flowing": None}.get(outcome, 1.0 - residue / N0)
    t, n, clock, gone = [0.0], [N0], 0.0, 0.0
    while True:
        clock = round(clock + DT, 6)
        if not any(a <= clock < b for a, b in stalls):
            gone = min(gone + rate * DT, 1.0 if end_frac is None else end_frac)
        t.append(clock)
        n.append(int(round(N0 * (1 - gone))))
        if outcome == "t_max reached while flowing" and clock >= t_max - 1e-9:
            break
        if end_frac is not None and gone >= end_frac - 1e-12:
            if outcome in ("empty",):
                break
            hold = stall_t
            for _ in range(int(round(hold / DT))):
                clock = round(clock + DT, 6)
                t.append(clock)
                n.append(n[-1])
            break
    t, n = np.array(t), np.array(n, float)
    if outcome == "empty":
        T_meta, sim_end = float(t[-1]), float(t[-1])
    elif outcome == "empty-with-residue":
        exits = np.flatnonzero(np.diff(n) < 0)
        T_meta, sim_end = float(t[exits[-1] + 1]), float(t[-1])
    else:
        T_meta, sim_end = None, float(t[-1])
    h = H_BED * n / N0
    with open(folder / "record.csv", "w") as f:
        f.write("t_s,h_m,mass_in_silo_kg,n_in_silo\n")
        for ti, hi, ni in zip(t, h, n):
            f.write(f"{ti:.4f},{hi:.6f},{M0 * ni / N0:.6f},{int(ni)}\n")
    meta = _meta(name, cstar, seed, K, outcome, T_meta, sim_end, stall_t, int(n[-1]), overrides)
    (folder / "meta.json").write_text(json.dumps(meta))
    return folder


def _analyse(root, dry=None, tables=None, fracosc=None):
    study = tr.load(root, dry, tables)
    return study, tr.analyse(study, fracosc)


def _cell(summary, K, cstar):
    return next(c for c in summary["cells"] if c["K"] == K and c["cstar"] == cstar)


def test_clopper_pearson_is_scipys_exact_interval():
    p, lo, hi = stats.clopper_pearson(3, 10)
    ci = scipy.stats.binomtest(3, 10).proportion_ci(method="exact")
    assert p == 0.3 and lo == pytest.approx(ci.low) and hi == pytest.approx(ci.high)
    assert lo == pytest.approx(0.0667, abs=1e-4) and hi == pytest.approx(0.6525, abs=1e-4)
    assert stats.clopper_pearson(0, 0) == (None, None, None)
    assert stats.rate_dict(0, 0, "arched record")["text"].startswith("undefined")


def test_three_arched_of_ten_seeds_and_T_d_median(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    T_ds = [1.0, 1.1, 1.2, 1.3, 1.5, 1.6, 2.0]
    for seed in range(1, 11):
        if seed <= 3:
            write_case(root, f"K1-c0.50-s{seed}", cstar=0.5, seed=seed, outcome="arched", stop_at=0.4)
        else:
            write_case(root, f"K1-c0.50-s{seed}", cstar=0.5, seed=seed, T_d=T_ds[seed - 4])
    study, s = _analyse(root)
    assert not study.problems
    c = _cell(s, 1.0, 0.5)
    ci = scipy.stats.binomtest(3, 10).proportion_ci(method="exact")
    assert c["n"] == 10 and c["counts"] == {"empty": 7, "arched": 3}
    assert c["P_arch"]["p"] == pytest.approx(0.3)
    assert (c["P_arch"]["lo"], c["P_arch"]["hi"]) == pytest.approx((ci.low, ci.high))
    assert c["T_d"]["n"] == 7 and c["T_d"]["median"] == pytest.approx(1.3, abs=0.011)
    assert c["T_d"]["min"] == pytest.approx(1.0, abs=0.011) and c["T_d"]["max"] == pytest.approx(2.0, abs=0.011)
    assert c["T_d"]["q25"] < c["T_d"]["median"] < c["T_d"]["q75"]
    # T_d / dry: seed 1's dry record for seed 1, the median dry T_d for the others (said so)
    rows = {x["seed"]: x for x in s["records"] if x["cstar"] == 0.5}
    assert rows[4]["dry_ref"] == "median of the dry seeds" and rows[4]["T_d_over_dry"] == pytest.approx(1.0, abs=0.02)
    assert "3/10 = 0.30" in "\n".join(tr_render.report_sections(s))


def test_censored_case_is_counted_as_censored_not_dropped(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    write_case(root, "K10-c0.25-s1", cstar=0.25, seed=1, K=10.0, T_d=1.5, t_max=4.0)
    write_case(root, "K10-c0.25-s2", cstar=0.25, seed=2, K=10.0, T_d=1.7, t_max=4.0)
    write_case(root, "K10-c0.25-s3", cstar=0.25, seed=3, K=10.0, outcome="t_max reached while flowing",
               rate=0.1, t_max=4.0)
    _, s = _analyse(root)
    c = _cell(s, 10.0, 0.25)
    assert c["n"] == 3 and c["n_censored"] == 1 and c["counts"][records.CENSORED] == 1
    assert c["T_d"]["n"] == 2 and c["censored_T_d_text"] == ["> 4.0 s"]
    assert c["P_arch"]["k"] == 0 and c["P_arch"]["n"] == 3
    # still flowing at t_max = 4 s, past 3 x the dry t90 without reaching 90 %: a slowed body, irregular; one
    # irregular seed of three is short of a regime (3 of at least 5), and said so
    row = next(x for x in s["records"] if x["outcome"] == records.CENSORED)
    assert row["irregular"] and row["shape"] == "slowed body"
    assert s["irregular"]["exists"] is False and "short of a regime" in s["irregular"]["sentence"]


def test_irregular_sentence_for_a_slow_case(tmp_path):
    root = tmp_path / "transition"
    for seed in (1, 2, 3, 4, 5):
        write_case(root, f"K1-c0.00-s{seed}", cstar=0.0, seed=seed, T_d=1.0)
        write_case(root, f"K1-c0.50-s{seed}", cstar=0.5, seed=seed, T_d=1.1)
        write_case(root, f"K30-c0.75-s{seed}", cstar=0.75, seed=seed, K=30.0, T_d=3.5 if seed <= 3 else 1.2)
        write_case(root, f"K20-c0.75-s{seed}", cstar=0.75, seed=seed, K=20.0, T_d=3.5 if seed <= 2 else 1.2)
    _, s = _analyse(root)
    ans = s["irregular"]
    assert ans["exists"] is True and ans["cells"] == ["K30-c0.75"]        # 3 of 5 slow; K = 20 has 2 of 5
    assert ans["sentence"].startswith("Yes")
    assert "c* = 0.75, K = 30: 3 of 5 seeds (slowed body, slowed body, slowed body)" in ans["sentence"]
    assert "t90 = 3.50 x dry" in ans["sentence"] and "c* = 0.75, K = 20 (2 of 5)" in ans["sentence"]


def test_no_irregular_regime_is_said_plainly_with_numbers(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    write_case(root, "K3-c0.50-s1", cstar=0.5, seed=1, K=3.0, T_d=1.4)
    write_case(root, "K3-c1.00-s1", cstar=1.0, seed=1, K=3.0, outcome="arched", stop_at=0.2)
    _, s = _analyse(root)
    ans = s["irregular"]
    assert ans["exists"] is False and ans["sentence"].startswith("No: of 2 wet records")
    assert "t90 = 1.40 x dry" in ans["sentence"] and "arched 1" in ans["sentence"]


def test_intermittent_flow_is_measured_and_makes_the_cell_irregular(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    for seed in (1, 2, 3, 4, 5):
        write_case(root, f"K3-c0.25-s{seed}", cstar=0.25, seed=seed, K=3.0, T_d=1.2,
                   stalls=[(0.2, 0.4), (0.6, 0.75), (0.9, 1.0)] if seed <= 3 else ())
    _, s = _analyse(root)
    c = _cell(s, 3.0, 0.25)
    row = next(x for x in s["records"] if x["cstar"] == 0.25)
    assert row["stalls"]["n"] == 3 and row["stalls"]["total_s"] == pytest.approx(0.45, abs=0.03)
    assert row["intermittent"] and not row["slow"]
    assert c["stalls"]["n_total"] == 9 and c["n_intermittent"] == 3
    assert s["irregular"]["exists"] and "intermittent" in s["irregular"]["sentence"]


def test_an_arched_record_is_not_intermittent_by_its_final_arrest(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c1.00-s1", cstar=1.0, seed=1, outcome="arched", stop_at=0.3, stall_t=1.0)
    _, s = _analyse(root)
    row = s["records"][0]
    assert row["stalls"]["n"] == 0 and row["arrest_s"] == pytest.approx(0.3, abs=0.02)


def _forecast_set(root, seeds=(1, 2, 3)):
    """Arched records flow at 0.4 of the mass per s before arching at 70 %; the others at 1/s."""
    for seed in seeds:
        write_case(root, f"K1-c0.00-s{seed}", cstar=0.0, seed=seed, T_d=1.0)
        write_case(root, f"K10-c0.50-s{seed}", cstar=0.5, seed=seed, K=10.0, T_d=1.05)
        write_case(root, f"K10-c1.00-s{seed}", cstar=1.0, seed=seed, K=10.0, outcome="arched", stop_at=0.7, rate=0.4)
        write_case(root, f"K30-c1.00-s{seed}", cstar=1.0, seed=seed, K=30.0, outcome="arched", stop_at=0.7,
                   rate=0.35)


def test_forecast_of_a_separable_set_scores_hit_rate_1_and_no_false_alarm(tmp_path):
    _forecast_set(tmp_path / "transition")
    _, s = _analyse(tmp_path / "transition")
    rate = [f for f in s["forecast"] if f["feature"] == "rate"]
    assert {(f["basis"], f["fraction"]) for f in rate} == {(b, x) for b in tr.FORECAST_BASES
                                                          for x in tr.FORECAST_FRACTIONS}
    for f in rate:
        assert f["n_arched"] == 6 and f["n_not_arched"] == 6, f
        assert f["hits"] == 6 and f["false_alarms"] == 0
        assert f["hit_rate"]["p"] == 1.0 and f["false_alarm_rate"]["p"] == 0.0
        ci = scipy.stats.binomtest(6, 6).proportion_ci(method="exact")
        assert f["hit_rate"]["lo"] == pytest.approx(ci.low)
        assert f["held_out_seeds"] == [1, 2, 3]
        assert 0.4 < f["threshold_all_seeds"] < 1.0


def test_forecast_counts_a_record_that_arches_before_the_point(tmp_path):
    root = tmp_path / "transition"
    _forecast_set(root, seeds=(1, 2))
    write_case(root, "K10-c1.00-s3", cstar=1.0, seed=3, K=10.0, outcome="arched", stop_at=0.2, rate=0.4)
    _, s = _analyse(root)
    f = next(f for f in s["forecast"] if f["feature"] == "rate" and f["basis"] == "mass" and f["fraction"] == 0.5)
    assert f["n_arched_before_point"] == 1 and f["n_arched"] == 4


def test_forecast_without_arched_records_is_undefined_not_zero(tmp_path):
    root = tmp_path / "transition"
    for seed in (1, 2):
        write_case(root, f"K1-c0.00-s{seed}", cstar=0.0, seed=seed, T_d=1.0)
        write_case(root, f"K1-c0.50-s{seed}", cstar=0.5, seed=seed, T_d=1.1)
    _, s = _analyse(root)
    for f in s["forecast"]:
        assert f["hit_rate"]["p"] is None and f["hit_rate"]["text"].startswith("undefined")
        if f["feature"] == "rate":             # (alpha: no fracosc here, nothing scored at all)
            assert f["false_alarm_rate"]["p"] == 0.0 and f["n_not_arched"] == 4
    assert "undefined" in "\n".join(tr_render.report_sections(s))
    assert "0/0" not in "\n".join(tr_render.report_sections(s))


def test_missing_planned_cases_are_reported(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    tables = tmp_path / "tables"
    tables.mkdir()
    (tables / "transition-K1-s1.table").write_text("description cstar seed\nK1-c0.00-s1 0 1\nK1-c0.50-s1 0.5 1\n")
    (tables / "dry-sensitivity-s1.table").write_text("description cstar seed mu\nmu0.05-s1 0 1 0.05\n")
    study, s = _analyse(root, dry=tmp_path / "dry-sensitivity", tables=tables)
    assert study.missing == ["transition/K1-c0.50-s1", "dry-sensitivity/mu0.05-s1"]
    assert not study.problems                  # a campaign not yet finished is status, not a data problem
    assert "transition/K1-c0.50-s1" in s["missing"]
    text = "\n".join(tr_render.report_sections(s))
    assert "1 of 3 planned cases have a record" in text
    assert "Partly run: transition-K1-s1.table (1/2)" in text and "Not run yet: dry-sensitivity-s1.table" in text


def test_K_comes_from_meta_not_from_the_name_and_inconsistent_meta_is_refused(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c0.50-s2", cstar=0.5, seed=2, K=3.0, T_d=1.2)      # the name lies
    bad = write_case(root, "K10-c0.50-s1", cstar=0.5, seed=1, K=10.0, T_d=1.2)
    meta = json.loads((bad / "meta.json").read_text())
    meta["calibration"] = "scholtes-K1"                                       # K != 1 without +override
    (bad / "meta.json").write_text(json.dumps(meta))
    study = tr.load(root, None, None)
    assert [(c.K, c.seed) for c in study.cases] == [(3.0, 2)]
    assert "transition/K10-c0.50-s1" in study.refused and "+override" in study.refused["transition/K10-c0.50-s1"]
    assert study.problems


def test_stop_rule_rerun_beside_its_twin(tmp_path):
    root = tmp_path / "transition"
    write_case(root, "K1-c1.00-s1", cstar=1.0, seed=1, outcome="arched", stop_at=0.3)
    write_case(root, "K1-c1.00-s1-stall3", cstar=1.0, seed=1, outcome="arched", stop_at=0.3, stall_t=3.0)
    write_case(root, "K1-c0.50-s1", cstar=0.5, seed=1, T_d=1.2)
    write_case(root, "K1-c0.50-s1-stall3", cstar=0.5, seed=1, outcome="arched", stop_at=0.9, stall_t=3.0)
    study, s = _analyse(root)
    assert len(study.cases) == 2 and len(study.reruns) == 2 and study.stall_t == 1.0
    rows = {r["case"]: r for r in s["stop_rule"]["rows"]}
    assert rows["transition/K1-c1.00-s1-stall3"]["same_outcome"] is True
    assert rows["transition/K1-c1.00-s1-stall3"]["twin"] == "transition/K1-c1.00-s1"
    assert rows["transition/K1-c0.50-s1-stall3"]["same_outcome"] is False
    assert s["stop_rule"]["sentence"].startswith("1 of 2 rerun(s)")
    assert "empty -> arched" in s["stop_rule"]["sentence"]
    assert all(x["stall_t_s"] == 1.0 for x in s["records"])     # the reruns are not counted twice


def test_dry_sensitivity_table(tmp_path):
    root, dry = tmp_path / "transition", tmp_path / "dry-sensitivity"
    for seed, T in ((1, 0.98), (2, 1.00)):
        write_case(root, f"K1-c0.00-s{seed}", cstar=0.0, seed=seed, T_d=T)
        # as sweep.py makes them: every column of the table given, so every parameter in overrides
        write_case(dry, f"mu0.05-s{seed}", cstar=0.0, seed=seed, T_d=T - 0.1,
                   overrides={"mu_st": 0.05, "phi_w_deg": 21.0, "betan": 0.1})
        write_case(dry, f"phiw30-s{seed}", cstar=0.0, seed=seed, T_d=T + 0.1,
                   overrides={"mu_st": 0.92, "phi_w_deg": 30.0, "betan": 0.1})
    _, s = _analyse(root, dry=dry)
    ds = s["dry_sensitivity"]
    rows = {r["variant"]: r for r in ds["rows"]}
    assert set(rows) == {"mu0.05", "phiw30"}
    mu = rows["mu0.05"]
    assert mu["params"] == ["mu_st"] and mu["values"] == {"mu_st": [0.05]} and mu["base_values"] == {"mu_st": [0.92]}
    assert mu["T_d_mean_s"] == pytest.approx(0.89, abs=0.011)
    assert mu["change_s"] == pytest.approx(-0.10, abs=0.011) and mu["in_band"]
    assert rows["phiw30"]["params"] == ["phi_w_deg"] and rows["phiw30"]["values"] == {"phi_w_deg": [30.0]}
    assert not rows["phiw30"]["in_band"] and not ds["base"]["in_band"]
    assert "mu_dy = 0.05" in ds["sentence"] and "inside the band" in ds["sentence"]
    assert "mu0.05 (mu_st = 0.05" in ds["sentence"]


@pytest.mark.slow
def test_summary_is_strict_json_and_figures_are_byte_reproducible(tmp_path):
    _forecast_set(tmp_path / "transition", seeds=(1, 2))
    _, s = _analyse(tmp_path / "transition")
    path = tr.write_summary(tmp_path / "out" / tr.SUMMARY_NAME, s)

    def no_constant(name):
        raise ValueError(f"non-strict JSON constant {name}")
    json.loads(path.read_text(), parse_constant=no_constant)
    a = tr_render.make_figures(s, tmp_path / "a")
    b = tr_render.make_figures(s, tmp_path / "b")
    assert sorted(p.name for p in a) == sorted(f"{n}.{e}" for n in ("fig_parch", "fig_regime_map", "fig8a_alpha_seeds",
                                                                           "fig_alpha_beta_observables")
                                                for e in ("png", "pdf"))
    for pa, pb in zip(a, b):
        assert pa.read_bytes() == pb.read_bytes(), pa.name


@pytest.mark.slow
def test_cli_strict_fails_on_a_refused_record_not_on_a_campaign_in_progress(tmp_path, capsys, monkeypatch):
    from conftest import fake_fracosc             # the exit codes and outputs, not the fits, are tested here
    from analysis.alpha import fitting
    monkeypatch.setattr(fitting, "load_fracosc", lambda: (fake_fracosc(), None))
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    write_case(root, "K1-c0.20-s1", cstar=0.2, seed=1, T_d=1.0)
    (root / "K1-c0.20-s1" / "meta.json").write_text("{broken")
    tables = tmp_path / "tables"
    tables.mkdir()
    (tables / "transition-x.table").write_text("description cstar\nK1-c0.00-s1 0\nK1-c0.10-s1 0.1\n")
    args = ["--transition", str(root), "--dry-sensitivity", str(tmp_path / "none"), "--tables", str(tables),
            "--results", str(tmp_path / "res"), "--figures", str(tmp_path / "figs")]
    assert tr_main.main(args) == 1
    err = capsys.readouterr().err
    assert "K1-c0.20-s1" in err and "nothing written" in err
    assert not (tmp_path / "res").exists() and not (tmp_path / "figs").exists()
    assert tr_main.main(args + ["--lenient", "--report", str(tmp_path / "t.md")]) == 0
    summary = json.loads((tmp_path / "res" / tr.SUMMARY_NAME).read_text())
    assert summary["missing"] == ["transition/K1-c0.10-s1"]
    import shutil
    shutil.rmtree(root / "K1-c0.20-s1")
    shutil.rmtree(tmp_path / "res")
    assert tr_main.main(args) == 0                  # only a planned case not yet run: strict passes, says so
    assert json.loads((tmp_path / "res" / tr.SUMMARY_NAME).read_text())["missing"] == ["transition/K1-c0.10-s1"]
    assert (tmp_path / "figs" / "fig_regime_map.png").is_file()
    assert "## Transition: regime map" in (tmp_path / "t.md").read_text()
    assert tr_main.main(["--transition", str(tmp_path / "nope")]) == 2


@pytest.mark.slow
def test_alpha_fits_of_the_flowing_discharge_and_the_cache(tmp_path):
    """Real fracosc: a linear emptying gives alpha near 1 (mass flow); an arched record is fitted
    only up to its arrest; a rerun with the cache refits nothing."""
    fracosc = pytest.importorskip("fracosc")
    root = tmp_path / "transition"
    write_case(root, "K1-c0.00-s1", cstar=0.0, seed=1, T_d=1.0)
    write_case(root, "K1-c1.00-s1", cstar=1.0, seed=1, outcome="arched", stop_at=0.6)
    study, s = _analyse(root, fracosc=fracosc)
    dry, arched = sorted(s["records"], key=lambda x: x["cstar"])
    assert dry["fit_success"] and dry["alpha"] == pytest.approx(1.0, abs=0.05)
    fit = s["fits"]["transition/K1-c1.00-s1"]["flow_fit"]
    assert fit["window_end_s"] == pytest.approx(0.6, abs=0.02) and "arrest" in fit["how"]
    c = _cell(s, None, 0.0)
    assert c["n_fitted"] == 1 and c["alpha"]["median"] == pytest.approx(dry["alpha"])
    called = []
    s2 = tr.analyse(study, fracosc, cache=s["fits"], progress=called.append)
    assert called == [] and s2["fits"] == s["fits"]
    (root / "K1-c0.00-s1" / "meta.json").write_text((root / "K1-c0.00-s1" / "meta.json").read_text() + " ")
    tr.analyse(tr.load(root, None, None), fracosc, cache=s["fits"], progress=called.append)
    assert called == ["transition: fitting transition/K1-c0.00-s1",
                      "observables: fitting transition/K1-c0.00-s1 (3 observables x 2 windows)"]


def test_the_index_links_each_study_report_with_its_line():
    """results/report.md lists one row per study: its title, a link relative to the index, what it holds."""
    from pathlib import Path
    from analysis.sweep import index
    studies = [("Transition over seeds", Path("/r/transition/report.md"), "P(arch) per cell"),
               ("Jenike", Path("/r/jenike.md"), "b_crit")]
    text = index.index_report(results_dir=Path("/r"), records=[], fits={}, table1_rows=[], code_sha="x",
                               dem_dir="dem", studies=studies)
    assert "| Transition over seeds | [transition/report.md](transition/report.md) | P(arch) per cell |" in text
    assert "| Jenike | [jenike.md](jenike.md) | b_crit |" in text


@pytest.mark.slow
def test_python_m_analysis_runs_the_transition_hook(tmp_path, monkeypatch, capsys):
    """`python3 -m analysis` (fake fracosc, the synthetic DEM records of tests/data): a planned
    transition case not yet run is reported as campaign status (the strict run passes) with the
    summary, the three figures and the report sections."""
    from conftest import DATA, run_analysis
    root = tmp_path / "results" / "transition"
    _forecast_set(root, seeds=(1, 2))
    tables = tmp_path / "tables"
    tables.mkdir()
    (tables / "transition-a.table").write_text("description cstar\nK1-c0.00-s1 0\nK1-c0.10-s9 0.1\n")
    (tmp_path / "no-snapshots").mkdir()         # these synthetic records carry no snapshots.npz
    extra = ["--transition-tables", str(tables), "--snapshots", str(tmp_path / "no-snapshots")]
    code, res, figs = run_analysis(tmp_path, DATA, monkeypatch, extra=extra)
    assert code == 0
    summary = json.loads((res / tr.SUMMARY_NAME).read_text())
    assert summary["n_records"] == 8 and summary["missing"] == ["transition/K1-c0.10-s9"]
    for name in ("fig_parch", "fig_regime_map", "fig8a_alpha_seeds"):
        assert (figs / f"{name}.png").is_file()
    text = (root / "report.md").read_text()          # the transition study's report, in its folder
    assert "## Transition: P(arch)" in text and "Partly run: transition-a.table (1/2)" in text
    assert "[../report.md](../report.md)" in text
    index = (res / "report.md").read_text()
    assert "[transition/report.md](transition/report.md)" in index and "## Transition: P(arch)" not in index
    assert "Transition over seeds: 8 record(s)" in index
    code, *_ = run_analysis(tmp_path, DATA, monkeypatch, extra=["--transition", str(tmp_path / "nope")])
    assert code == 2


@pytest.mark.slow
def test_an_empty_campaign_folder_reports_everything_missing_and_draws(tmp_path):
    (tmp_path / "transition" / "logs").mkdir(parents=True)
    study, s = _analyse(tmp_path / "transition", dry=tmp_path / "dry-sensitivity", tables=tr.TABLES_DIR)
    assert s["n_records"] == 0 and s["cells"] == [] and s["forecast"] == []
    assert len(s["missing"]) == len(tr.planned_cases(tr.TABLES_DIR, tr.TRANSITION_TABLES)) + \
        len(tr.planned_cases(tr.TABLES_DIR, tr.DRY_TABLES)) > 0
    assert s["irregular"]["exists"] is None and s["irregular"]["sentence"].startswith("Undefined")
    text = "\n".join(tr_render.report_sections(s))
    assert "(no transition record yet)" in text and "stop-rule check is not done" in text
    assert len(tr_render.make_figures(s, tmp_path / "figs")) == 8     # 3 transition figures + alpha/beta* per observable


def test_parch_and_regime_map_are_drawn_for_half_a_page(tmp_path, monkeypatch):
    """fig_parch draws an interval bar only for a cell of several seeds (one seed's spans nearly [0, 1]) and
    the dry cell once; fig_regime_map is at most 7.5 in wide with its legend below the map."""
    from pathlib import Path
    summary = json.loads((Path(__file__).resolve().parents[1] / "results" / tr.SUMMARY_NAME).read_text())
    got = {}
    monkeypatch.setattr(tr_render, "save_figure", lambda fig, d, name: got.setdefault(name, fig) and [])
    tr_render.fig_parch(summary, tmp_path)
    tr_render.fig_regime_map(summary, tmp_path)
    ax = got["fig_parch"].axes[0]
    several = [c for c in summary["cells"] if c["n"] > 1]
    bars = [seg for coll in ax.collections for seg in coll.get_segments()]
    assert len(bars) == len(several) and several
    assert got["fig_regime_map"].get_size_inches()[0] <= 7.5
    legend = got["fig_regime_map"].axes[0].get_legend()
    assert legend.get_bbox_to_anchor().y0 < got["fig_regime_map"].axes[0].get_window_extent().y0
