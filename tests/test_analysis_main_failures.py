"""`python3 -m analysis`: failures are loud and write nothing; censored records are
kept and fitted; the figures say what the data say.

Every run here uses the fake fracosc of conftest (fast, known alpha)."""
import json
import math
import shutil
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from analysis import __main__ as entry
from analysis.sweep import figures
from analysis.alpha import fitting
from analysis.core import records

from conftest import DATA, FIGURES, fake_fracosc, write_table

matplotlib.use("Agg")


@pytest.fixture
def fake(monkeypatch):
    monkeypatch.setattr(fitting, "load_fracosc", lambda: (fake_fracosc(), None))


def _setup(tmp_path, cases=None):
    """A copy of the synthetic records, a sweep table of them, and committed-looking outputs
    (results/fits.json, results/report.md, figures/*.png|pdf) with sentinel content."""
    dem = tmp_path / "dem"
    shutil.copytree(DATA, dem)
    res, figs = tmp_path / "results", tmp_path / "figures"
    res.mkdir()
    figs.mkdir()
    (res / "fits.json").write_text('{"sentinel": true}\n')
    (res / "report.md").write_text("sentinel report\n")
    for name in FIGURES:
        for ext in ("png", "pdf"):
            (figs / f"{name}.{ext}").write_text(f"sentinel {name}.{ext}\n")
    table = write_table(tmp_path / "sweep.table",
                        cases if cases is not None else sorted(p.name for p in dem.iterdir()))
    return dem, res, figs, table


def _snapshot(*dirs):
    return {p: p.read_bytes() for d in dirs for p in sorted(Path(d).rglob("*")) if p.is_file()}


def _main(res, figs, dem, table, *extra):
    return entry.main(["--results", str(res), "--figures", str(figs), "--dem", str(dem),
                       "--sweep-table", str(table), *extra])


def _assert_untouched(before, res, figs):
    assert _snapshot(res, figs) == before      # same files, same bytes: no temp file left either


def _assert_exit_1_untouched(capsys, res, figs, dem, table, *needles):
    """python3 -m analysis exits 1, its stderr holds every needle, and no output changed."""
    before = _snapshot(res, figs)
    assert _main(res, figs, dem, table) == 1
    err = capsys.readouterr().err
    for needle in needles:
        assert needle in err, err
    _assert_untouched(before, res, figs)


# --- failures are loud at the make level ------------------------------------------

def test_refused_record_exits_1_names_case_and_reason_and_overwrites_nothing(tmp_path, fake, capsys):
    dem, res, figs, table = _setup(tmp_path)
    meta = json.loads((dem / "synthetic-cstar-0.25" / "meta.json").read_text())
    meta["status"] = "crashed"
    (dem / "synthetic-cstar-0.25" / "meta.json").write_text(json.dumps(meta))
    _assert_exit_1_untouched(capsys, res, figs, dem, table, "ERROR synthetic-cstar-0.25: ", "status is 'crashed'",
                             "nothing written")


@pytest.mark.slow
def test_lenient_run_writes_and_lists_what_was_left_out(tmp_path, fake, capsys):
    dem, res, figs, table = _setup(tmp_path)
    (dem / "synthetic-cstar-0.25" / "record.csv").write_text("t_s,h_m\n")
    assert _main(res, figs, dem, table, "--lenient") == 0
    assert "WARNING (lenient) synthetic-cstar-0.25:" in capsys.readouterr().err
    report = (res / "report.md").read_text()
    assert "LENIENT RUN (`--lenient`)" in report and "- synthetic-cstar-0.25: " in report
    assert "LENIENT RUN (`--lenient`)" in (res / "dem" / "report.md").read_text()
    fits = json.loads((res / "fits.json").read_text())
    assert "synthetic-cstar-0.25" in fits["refused"] and fits["lenient_problems"]
    assert "synthetic-cstar-0.25" not in fits["cases"]
    for name in FIGURES:
        assert (figs / f"{name}.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("which", ["results", "dem", "sweep-table"])
def test_nonexistent_directory_is_a_bad_argument_exit_2(tmp_path, fake, capsys, which):
    dem, res, figs, table = _setup(tmp_path)
    before = _snapshot(res, figs)
    args = {"results": res, "dem": dem, "sweep-table": table}
    args[which] = tmp_path / "typo"
    assert entry.main(["--results", str(args["results"]), "--figures", str(figs),
                       "--dem", str(args["dem"]), "--sweep-table", str(args["sweep-table"])]) == 2
    err = capsys.readouterr().err
    assert f"--{which} {tmp_path / 'typo'}: no such" in err and "nothing written" in err
    assert not (tmp_path / "typo").exists()
    _assert_untouched(before, res, figs)


def test_results_typo_without_dem_exits_2_and_writes_no_report(tmp_path, fake, capsys):
    figs = tmp_path / "figures"
    assert entry.main(["--results", str(tmp_path / "typo"), "--figures", str(figs)]) == 2
    err = capsys.readouterr().err
    assert "--results" in err and "--dem" in err
    assert not (tmp_path / "typo").exists() and not figs.exists()


def test_sweep_case_without_record_exits_1(tmp_path, fake, capsys):
    dem, res, figs, table = _setup(tmp_path)
    write_table(table, sorted(p.name for p in dem.iterdir()) + ["cstar-0.42"])
    _assert_exit_1_untouched(capsys, res, figs, dem, table,
                             "ERROR missing: sweep case `cstar-0.42` (yade_scripts/sweep.table): no record")


def test_fig7_cstar_without_record_exits_1(tmp_path, fake, capsys):
    dem, res, figs, table = _setup(tmp_path, cases=["synthetic-cstar-0", "synthetic-cstar-0.1",
                                                    "synthetic-cstar-0.25"])
    shutil.rmtree(dem / "synthetic-cstar-1")
    _assert_exit_1_untouched(capsys, res, figs, dem, table, "ERROR missing: c* = 1 (Fig. 7d): no record")


def test_missing_dry_wall_stress_exits_1(tmp_path, fake, capsys):
    dem, res, figs, table = _setup(tmp_path)
    (dem / "synthetic-cstar-0" / "wall_stress.csv").unlink()
    _assert_exit_1_untouched(capsys, res, figs, dem, table, "ERROR synthetic-cstar-0: ",
                             "wall_stress.csv: missing (Fig. 5")


@pytest.mark.parametrize("case", ["synthetic-cstar-0", "synthetic-cstar-0.25"])
def test_broken_wall_stress_exits_1(tmp_path, fake, capsys, case):
    dem, res, figs, table = _setup(tmp_path)
    (dem / case / "wall_stress.csv").write_text("z_m,sigma_n_Pa\n0.1,oops\n0.2,3\n")
    _assert_exit_1_untouched(capsys, res, figs, dem, table, f"ERROR {case}: broken wall stress: ",
                             "'oops' is not a number")


def test_no_fracosc_fit_exits_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(fitting, "load_fracosc", lambda: (None, "fracosc has no fit yet"))
    dem, res, figs, table = _setup(tmp_path)
    _assert_exit_1_untouched(capsys, res, figs, dem, table, "ERROR fracosc: no eq. (8) fits: fracosc has no fit yet")


@pytest.mark.slow
def test_failure_while_drawing_leaves_every_output_untouched(tmp_path, fake, monkeypatch):
    dem, res, figs, table = _setup(tmp_path)
    before = _snapshot(res, figs)

    def boom(*_, **__):
        raise RuntimeError("drawing failed")
    monkeypatch.setattr(figures, "fig_early_warning", boom)    # the last figure: others were made
    with pytest.raises(RuntimeError, match="drawing failed"):
        _main(res, figs, dem, table)
    _assert_untouched(before, res, figs)


@pytest.mark.slow
def test_whole_run_replaces_the_outputs(tmp_path, fake):
    dem, res, figs, table = _setup(tmp_path)
    assert _main(res, figs, dem, table) == 0
    assert "sentinel" not in (res / "report.md").read_text()
    assert json.loads((res / "fits.json").read_text())["lenient_problems"] == []
    assert sorted(p.name for p in figs.iterdir()) == sorted(f"{n}.{e}" for n in FIGURES for e in ("png", "pdf"))
    assert sorted(p.name for p in res.iterdir()) == ["dem", "fits.json", "report.md"]
    assert sorted(p.name for p in (res / "dem").iterdir()) == ["early_warning.csv", "early_warning_summary.csv",
                                                              "fits.csv", "report.md"]


# --- a censored record is kept and fitted -----------------------------------------

def test_censored_record_is_read():
    rec = records.read_case(DATA / "synthetic-cstar-0.1")
    assert rec.outcome == "t_max reached while flowing" and rec.censored
    assert not rec.blocked and not rec.emptied and not rec.residue
    assert rec.T_d is None and rec.T == pytest.approx(3.0) and rec.T_d_text == "> 3.0 s"
    assert rec.window.all()
    assert 0.3 < rec.discharged_fraction < 0.45


def test_censored_record_is_fitted_as_partial(monkeypatch):
    calls = []
    fake = fake_fracosc()
    real_fit = fake.fit

    def spy(t, hstar, **kw):
        calls.append(kw)
        return real_fit(t, hstar, **kw)
    fake.fit = spy
    monkeypatch.setattr(fitting, "load_fracosc", lambda: (fake, None))
    rec = records.read_case(DATA / "synthetic-cstar-0.1")
    cases, _ = fitting.fit_all([rec])
    entry_ = cases[rec.case]
    assert entry_["censored"] and entry_["T_d_s"] is None and "censored" in entry_["T_is"]
    whole = calls[:2]                       # sect4 and sect3 whole-record fits
    assert all(kw["partial"] is True and kw["T"] is None and kw["h_end"] == rec.h_bed for kw in whole)
    assert all(kw["partial"] for kw in calls[2:] if "partial" in kw)   # early warning: partial too
    assert entry_["T_d_fit_s"] == pytest.approx(entry_["fit"]["T"] * rec.T)


def test_real_fracosc_fits_the_censored_record():
    fracosc, reason = fitting.load_fracosc()
    if fracosc is None:
        pytest.skip(reason)
    rec = records.read_case(DATA / "synthetic-cstar-0.1")
    fit = fitting.fit_record(fracosc, rec)
    assert fit["success"] and fit.get("partial") is True
    assert abs(fit["alpha"] - rec.meta["alpha_true"]) < 0.03
    assert fit["T"] * rec.T == pytest.approx(rec.meta["T_d_true_s"], rel=0.1)   # T_d beyond t_max


@pytest.mark.slow
def test_censored_record_is_reported_as_censored(tmp_path, fake, capsys):
    dem, res, figs, table = _setup(tmp_path)
    assert _main(res, figs, dem, table) == 0
    assert "synthetic-cstar-0.1: still flowing at t_max, censored record (T_d > 3.0 s)" in capsys.readouterr().out
    report = (res / "dem" / "report.md").read_text()
    row = next(l for l in report.splitlines() if l.startswith("| synthetic-cstar-0.1 | 0.1 | 0.2150"))
    assert "> 3.0 s (censored)" in row and "t_max reached while flowing" in row
    assert "Censored case `synthetic-cstar-0.1`" in report
    assert "still flowing at t_max (censored) at c* = 0.1;" in (res / "report.md").read_text()
    fits = json.loads((res / "fits.json").read_text())
    assert fits["cases"]["synthetic-cstar-0.1"]["censored"] is True


def test_unknown_outcome_is_refused_naming_it_and_the_known_ones(tmp_path):
    case = tmp_path / "c"
    shutil.copytree(DATA / "synthetic-cstar-0.25", case)
    meta = json.loads((case / "meta.json").read_text())
    meta["outcome"] = "exploded"
    (case / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(records.RecordError) as info:
        records.read_case(case)
    message = str(info.value)
    assert "unknown outcome 'exploded'" in message
    for known in ("'empty'", "'empty-with-residue'", "'blocked'", "'t_max reached while flowing'"):
        assert known in message


@pytest.mark.parametrize("outcome, changes, phrase", [
    ("blocked", {}, "means blocked=True"),                              # outcome vs blocked flag
    ("t_max reached while flowing", {}, "T_d_s=3.0 (must be null"),    # censored with a T_d
    ("empty", {"T_d_s": None}, "T_d_s=None"),
])
def test_outcome_inconsistent_with_meta_is_refused(tmp_path, outcome, changes, phrase):
    case = tmp_path / "c"
    shutil.copytree(DATA / "synthetic-cstar-0.25", case)
    meta = json.loads((case / "meta.json").read_text())
    meta.update(outcome=outcome, **changes)
    (case / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(records.RecordError, match="meta.json") as info:
        records.read_case(case)
    assert phrase in str(info.value)


def test_meta_without_outcome_still_reads(tmp_path):
    case = tmp_path / "c"
    shutil.copytree(DATA / "synthetic-cstar-1", case)
    meta = json.loads((case / "meta.json").read_text())
    del meta["outcome"]
    (case / "meta.json").write_text(json.dumps(meta))
    assert records.read_case(case).outcome == "blocked"


# --- figures that mislead ----------------------------------------------------------

@pytest.fixture
def captured(monkeypatch):
    """Figures drawn but not saved: {name: matplotlib Figure}."""
    out = {}

    def save(fig, figures_dir, name):
        out[name] = fig
        return []
    monkeypatch.setattr(figures, "save_figure", save)
    return out


def _records_and_fits(fake_fracosc=None):
    recs, _ = records.read_all(DATA)
    fits, _ = fitting.fit_all(recs)
    return recs, fits


def test_fig7d_says_discharged_not_left(fake, captured, tmp_path):
    recs, fits = _records_and_fits()
    figures.fig7_fits(recs, fits, fake_fracosc(), tmp_path)
    blocked = next(r for r in recs if r.blocked)
    gone = 100 * (1 - blocked.mass[-1] / blocked.mass[0])
    texts = " ".join(t.get_text() for t in captured["fig7_height_loss"].axes[3].texts)
    assert f"{gone:.1f} % of the mass discharged ({100 - gone:.1f} % left)" in texts
    assert f"{gone:.1f} % of the mass left" not in texts


def _fits_with_lambda(recs, lam_of):
    fits = {}
    for r in recs:
        lam, se, message = lam_of(r)
        fit = {"success": True, "alpha": 0.8, "alpha_se": 0.01, "lam": lam, "lam_se": se,
               "message": message, "convention": "sect4"}
        fits[r.case] = {"fit": fit, "fit_sect3": dict(fit, convention="sect3")}
    return fits


def test_fig8b_draws_lambda_only_where_identified(captured, tmp_path):
    recs, _ = records.read_all(DATA)
    bad = {"synthetic-cstar-1": (1e-88, 1e-70, "ok"),                     # se >> lambda
           "synthetic-cstar-0.1": (4.0, float("inf"), "ok"),              # no finite se
           "synthetic-cstar-0.25": (2.0, 0.1, "x; beta at its bound 10000")}
    fits = _fits_with_lambda(recs, lambda r: bad.get(r.case, (3.0, 0.5, "ok")))
    figures.fig8_params(recs, fits, tmp_path)
    ax_l = captured["fig8_alpha_lambda"].axes[1]
    ys = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax_l.lines
                         if len(line.get_ydata())])
    assert 3.0 in ys and 1e-88 not in ys and 4.0 not in ys and 2.0 not in ys
    assert ax_l.get_yscale() == "linear"
    note = " ".join(t.get_text() for t in ax_l.texts)
    assert "lambda NOT identified" in note and "c* = 0.1, 0.25, 1" in note


def test_fig8b_says_so_when_no_lambda_is_identified(captured, tmp_path):
    recs, _ = records.read_all(DATA)
    figures.fig8_params(recs, _fits_with_lambda(recs, lambda r: (1e-40, 1e-20, "ok")), tmp_path)
    ax_l = captured["fig8_alpha_lambda"].axes[1]
    assert ax_l.get_yscale() == "linear"
    assert "for any of our fits" in " ".join(t.get_text() for t in ax_l.texts)


def _thirteen_records(tmp_path):
    dem = tmp_path / "dem13"
    values = (0, 0.05, 0.1, 0.15, 0.25, 0.35, 0.5, 0.75, 0.8, 0.85, 0.9, 0.95)
    for c in values:
        shutil.copytree(DATA / "synthetic-cstar-0.25", dem / f"c{c:g}")
        meta = json.loads((dem / f"c{c:g}" / "meta.json").read_text())
        meta["cstar"] = c
        (dem / f"c{c:g}" / "meta.json").write_text(json.dumps(meta))
    shutil.copytree(DATA / "synthetic-cstar-1", dem / "c1")
    recs, refused = records.read_all(dem)
    assert not refused and len(recs) == 13
    return recs


@pytest.mark.slow
def test_early_warning_gives_each_of_13_cases_its_own_colour(fake, captured, tmp_path):
    recs = _thirteen_records(tmp_path)
    fits, _ = fitting.fit_all(recs)
    figures.fig_early_warning(recs, fits, tmp_path, fake_fracosc())
    ax = captured["early_warning"].axes[1]               # h*, by time: every case has points
    colours = {matplotlib.colors.to_hex(line.get_color()) for line in ax.lines
               if line.get_linestyle() not in ("None", "") and len(line.get_xdata()) > 1
               and matplotlib.colors.to_hex(line.get_color()) != "#ff0000"}
    assert len(colours) == 13


def test_early_warning_draws_a_blocked_case_at_the_mass_it_discharged(fake, captured, tmp_path):
    recs, fits = _records_and_fits()
    figures.fig_early_warning(recs, fits, tmp_path, fake_fracosc())
    blocked = next(r for r in recs if r.blocked)
    gone = 100 * blocked.discharged_fraction
    assert gone < 5
    ax = captured["early_warning"].axes[0]               # h*, by mass discharged
    points = [(float(x), line) for line in ax.lines
              if line.get_marker() not in (None, "None", "", "_", "|")      # data, not error caps
              for x in line.get_xdata()]
    at_gone = [line for x, line in points if math.isclose(x, gone, rel_tol=1e-6)]
    assert at_gone and all(line.get_markerfacecolor() == "none" for line in at_gone)
    assert "arched" in " ".join(t.get_text() for t in ax.texts)
    # nothing of the blocked case at "100 % discharged"
    colour = [line.get_color() for line in at_gone][0]
    assert not [x for x, line in points if x == 100 and line.get_color() == colour]


def test_fig4_b_si_label_is_not_under_the_legend(captured, tmp_path):
    from analysis.core import silo_theory
    figures.fig4_bcrit(silo_theory.table1_recomputed(), tmp_path)
    fig = captured["fig4_bcrit"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:2]:
        label = next(t for t in ax.texts if "b_{si}" in t.get_text())
        legend = ax.get_legend()
        assert not label.get_window_extent(renderer).overlaps(legend.get_window_extent(renderer))


def test_records_of_two_calibrations_are_not_mixed(tmp_path, fake, capsys):
    """One report, one calibration: an old-law record beside new ones is an error."""
    dem, res, figs, table = _setup(tmp_path)
    for case, name in (("synthetic-cstar-0.25", "scholtes-K3"), ("synthetic-cstar-1", "regime-F10")):
        meta = json.loads((dem / case / "meta.json").read_text())
        meta.pop("synthetic", None)
        meta["calibration"] = name
        (dem / case / "meta.json").write_text(json.dumps(meta))
    _assert_exit_1_untouched(capsys, res, figs, dem, table, "different calibrations would be mixed",
                             "regime-F10: synthetic-cstar-1")
