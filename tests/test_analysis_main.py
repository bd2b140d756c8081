"""`python3 -m analysis` end to end on SYNTHETIC records (tests/data), and without records."""
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from analysis import __main__ as entry
from analysis.alpha import fitting
from analysis.core import records
from conftest import DATA, FIGURES, fake_fracosc, run_analysis


def reports(res):
    """(index, sweep report): results/report.md and the sweep study's results/dem/report.md."""
    return (res / "report.md").read_text(), (res / "dem" / "report.md").read_text()


REPO = Path(__file__).resolve().parents[1]
#: results/report.md is an index: at most this many bytes
INDEX_MAX_BYTES = 40_000


def repeated_sentences(text, longer_than=40):
    """The sentences (split on '. ') longer than `longer_than` characters that occur more than once."""
    import collections
    counts = collections.Counter(s.strip() for s in text.split(". ") if len(s.strip()) > longer_than)
    return {s: n for s, n in counts.items() if n > 1}


def read_csv(path):
    import csv
    with open(path, newline="") as f:
        return list(csv.DictReader(f))

@pytest.mark.slow
def test_pipeline_on_synthetic_records(tmp_path, monkeypatch, capsys):
    code, res, figs = run_analysis(tmp_path, DATA, monkeypatch)
    out = capsys.readouterr()
    assert code == 0
    for name in FIGURES:
        for ext in ("png", "pdf"):
            path = figs / f"{name}.{ext}"
            assert path.stat().st_size > 1000
            assert f"wrote {path}" in out.out
    assert not list(figs.glob(".*tmp*")) and not list(res.glob(".*tmp*"))
    assert "SYNTHETIC" in out.err
    fits = json.loads((res / "fits.json").read_text())
    index, report = reports(res)
    assert "SYNTHETIC test records are in this report" in index and "SYNTHETIC test records" in report
    assert "no record" not in index + report and "LENIENT" not in index + report
    assert "[dem/report.md](dem/report.md)" in index
    assert len(index.encode()) <= INDEX_MAX_BYTES and repeated_sentences(index) == {}
    assert repeated_sentences(report) == {}
    recs, _ = records.read_all(DATA)
    for rec in recs:
        entry_ = fits["cases"][rec.case]
        t, hstar = fitting.discharge_window(rec)
        expected = round(0.5 + 0.5 * hstar.max() / 0.215, 4)
        assert entry_["fit"]["alpha"] == pytest.approx(expected)
        # the report's alpha table carries exactly the fitted numbers
        line = next(l for l in report.splitlines() if l.startswith(f"| {rec.case} | {rec.cstar:g} | {expected:.4g}"))
        assert "± 0.012" in line and "| 3 ± 0.5 | 4 ± 0.5 |" in line
        assert entry_["regime"] in line
    blocked = fits["cases"]["synthetic-cstar-1"]["early_warning"]
    by_mass = [w for w in blocked if w["basis"] == "mass"]
    assert all(not w["success"] and "never reaches" in w["message"] for w in by_mass if w["fraction"] < 1)
    assert [w["n_points"] for w in by_mass if w["fraction"] == 1] == [int(recs[-1].window.sum())] * 2
    assert {w["signal"] for w in blocked} == {"height", "mass"}
    summary = next(row for row in read_csv(res / "dem" / "early_warning_summary.csv")
                   if row["case"] == "synthetic-cstar-1")
    assert summary["outcome"] == "blocked"
    assert [v for k, v in summary.items() if k.endswith("_never_discharged")].count("10 %") == 2
    partial = read_csv(res / "dem" / "early_warning.csv")
    assert len(partial) == sum(len(fits["cases"][r.case]["early_warning"]) for r in recs)
    assert f"[early_warning.csv](early_warning.csv): {len(partial)} partial fits of {len(recs)} record(s)" in report
    assert fits["provenance"]["synthetic-cstar-0"]["synthetic"] is True


def test_pipeline_without_any_record_fails_and_writes_nothing(tmp_path, capsys):
    empty = tmp_path / "dem"
    empty.mkdir()
    code, res, figs = run_analysis(tmp_path, empty, cases=[])
    assert code == 1
    err = capsys.readouterr().err
    assert "no DEM record found or accepted" in err and "c* = 1 (Fig. 7d): no record" in err
    assert "nothing written" in err
    assert list(res.iterdir()) == [] and not figs.exists()


@pytest.mark.slow
def test_pipeline_without_any_record_lenient(tmp_path, capsys):
    empty = tmp_path / "dem"
    empty.mkdir()
    code, res, figs = run_analysis(tmp_path, empty, cases=[], extra=["--lenient"])
    assert code == 0
    captured = capsys.readouterr()
    assert "0 record(s) accepted" in captured.out
    assert "WARNING (lenient) missing: c* = 1 (Fig. 7d): no record" in captured.err
    index, sweep = reports(res)
    report = index + sweep
    assert "No DEM record was found or accepted" in sweep and "LENIENT RUN" in index and "LENIENT RUN" in sweep
    assert len(re.findall(r"\(Fig. 7[abcd]\): no record", index)) == 4      # the problems, in the index
    assert len(re.findall(r"\(Fig. 7[abcd]\): no record", sweep)) == 4      # the missing list
    assert "SYNTHETIC" not in report
    assert "no DEM wall-stress record" in report
    # Table 1 / b_crit prose carries the computed numbers (assumption A: b_si sigma_cp / sigma_cs)
    assert f"cross at {100 * 0.0425 * 271 / 358:.2f} cm (11.06 %) and {100 * 0.0425 * 484 / 427:.2f} cm" in report
    for name in FIGURES:
        assert (figs / f"{name}.png").exists()


@pytest.mark.slow
def test_refused_record_fails_strictly_and_lenient_lists_it(tmp_path, monkeypatch, capsys):
    dem = tmp_path / "dem"
    shutil.copytree(DATA, dem)
    shutil.copytree(DATA / "synthetic-cstar-0.25", dem / "broken")
    (dem / "broken" / "meta.json").write_text('{"status": "running"}')
    code, res, figs = run_analysis(tmp_path, dem, monkeypatch)
    assert code == 1
    err = capsys.readouterr().err
    assert re.search(r"ERROR broken: .*broken/meta.json: missing keys", err)
    assert not (res / "report.md").exists() and not figs.exists()
    code, res, _ = run_analysis(tmp_path, dem, monkeypatch, extra=["--lenient"])
    assert code == 0
    assert "WARNING (lenient) broken:" in capsys.readouterr().err
    index, sweep = reports(res)
    assert "`broken`:" in sweep and "LENIENT RUN" in index
    assert "sweep case `broken` (yade_scripts/sweep.table): record refused" in index


def test_real_fracosc_recovers_synthetic_alpha():
    fracosc, reason = fitting.load_fracosc()
    if fracosc is None:
        pytest.skip(reason)
    recs, _ = records.read_all(DATA)
    for rec in recs:
        if rec.blocked:
            continue
        fit = fitting.fit_record(fracosc, rec)
        assert fit["success"], fit["message"]
        alpha_true = rec.meta["alpha_true"]
        assert abs(fit["alpha"] - alpha_true) < max(3 * (fit["alpha_se"] or 0), 0.03)
        assert fit["rmse"] < 0.002                         # 1 mm noise


def test_fits_are_reused_only_for_identical_inputs(tmp_path, monkeypatch):
    monkeypatch.setattr(fitting, "load_fracosc", lambda: (fake_fracosc(), None))
    dem = tmp_path / "dem"
    shutil.copytree(DATA / "synthetic-cstar-0.25", dem / "a")
    messages = []
    first, _ = fitting.fit_all(records.read_all(dem)[0], progress=messages.append)
    again, _ = fitting.fit_all(records.read_all(dem)[0], cache=first, progress=messages.append)
    assert again == first and messages[-1] == "fits of a: inputs unchanged, reused from fits.json"
    csv_path = dem / "a" / "record.csv"
    csv_path.write_text(csv_path.read_text().replace("0.21324", "0.21300"))
    changed, _ = fitting.fit_all(records.read_all(dem)[0], cache=first, progress=messages.append)
    assert messages[-1].startswith("fitting a ")
    assert changed["a"]["input_sha256"] != first["a"]["input_sha256"]


def test_paper_beta_conventions():
    assert fitting.paper_beta("sect4") == pytest.approx(5 ** 0.01)
    assert fitting.paper_beta("sect3") == pytest.approx(5 ** 0.99)
    with pytest.raises(ValueError, match="convention"):
        fitting.paper_beta("sect5")


def test_regime_bands_follow_classify():
    from analysis.sweep import figures
    bands = figures.regime_bands(fake_fracosc(), n=1000)
    assert [b[2] for b in bands] == ["blocked", "irregular flow", "mass flow"]
    assert bands[0][0] == 0.0 and bands[-1][1] == pytest.approx(1.0)
    assert bands[0][1] == pytest.approx(0.6, abs=2e-3) and bands[2][0] == pytest.approx(0.9, abs=2e-3)


def test_committed_report_is_a_short_index_and_no_report_repeats_a_sentence():
    """results/report.md (committed, from the committed records) is an index of at most 40 KB linking a
    report per study; neither it nor the study reports it links say a sentence twice."""
    index = (REPO / "results" / "report.md").read_text()
    assert len(index.encode()) <= INDEX_MAX_BYTES
    links = re.findall(r"\]\(([^)]+\.md)\)", index)
    assert {"dem/report.md", "transition/report.md", "FINDINGS.md", "bridge_model.md", "jenike.md"} <= set(links)
    for text in [index] + [(REPO / "results" / name).read_text() for name in ("dem/report.md", "transition/report.md")]:
        assert repeated_sentences(text) == {}
    for name in re.findall(r"\]\(([^)]+\.csv)\)", index):
        assert (REPO / "results" / name).is_file(), name


def test_grouped_notes_say_each_clause_once_with_its_number_range():
    from analysis.sweep.notes import grouped_notes
    notes = [("a", "ok: alpha at its bound 1; the residuals are 15.0 x the noise"),
             ("b", "ok: the residuals are 19.7 x the noise"), ("c", "ok")]
    text = grouped_notes(notes, "Notes:")
    assert "- 2 of 3 (`a`, `b`): the residuals are 15.0 to 19.7 x the noise" in text
    assert "- 1 of 3 (`a`): alpha at its bound 1" in text
    assert grouped_notes([("c", "ok")], "Notes:") == ""
