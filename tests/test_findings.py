"""The claims table and what is generated from it: FINDINGS.md, claims.csv, the README's summary line and
the study reports' headlines answer every question the same way, and FINDINGS stays an abstract."""
import re
import shutil

import pytest

from analysis.findings import __main__ as findings_main, claims as claims_mod, page

REPO = page.REPO
RESULTS = REPO / "results"
#: the outputs that state claims (each marks them with claims.MARKER)
OUTPUTS = ("README.md", "results/FINDINGS.md", "results/bridge_model.md", "results/jenike.md",
           "results/report.md", "results/transition/report.md")


@pytest.fixture(scope="module")
def built():
    return page.build(RESULTS)


def test_committed_findings_and_claims_are_the_generated_ones(built):
    findings, table, claims = built
    assert (RESULTS / "FINDINGS.md").read_text() == findings
    assert (RESULTS / "claims.csv").read_text() == table
    readme = (REPO / "README.md").read_text()
    assert page.with_readme_summary(readme, claims) == readme


def test_every_output_answers_as_the_claims_table(built):
    _, _, claims = built
    texts = {name: (REPO / name).read_text() for name in OUTPUTS if (REPO / name).is_file()}
    assert claims_mod.disagreements(texts, claims) == []
    stated = {cid for t in texts.values() for cid in claims_mod.markers(t)}
    assert {"irregular", "paper_regime", "alpha", "jenike", "transition.irregular", "VW.irregular"} <= stated


def test_a_contradiction_between_two_outputs_is_caught(built):
    _, _, claims = built
    c = next(c for c in claims if c.id == "paper_regime")
    other = "yes" if c.answer != "yes" else "no"
    texts = {"FINDINGS": f"... {c.marker}", "README": f"... <!-- claim:{c.id}={other} -->"}
    bad = claims_mod.disagreements(texts, claims)
    assert [cid for cid, _ in bad] == [c.id]
    assert claims_mod.disagreements({"x": "<!-- claim:no_such_claim=yes -->"}, claims)[0][0] == "no_such_claim"
    assert claims_mod.disagreements({"x": c.marker, "y": c.marker}, claims) == []


def test_findings_is_an_abstract(built):
    findings, _, claims = built
    assert page.word_count(findings) <= page.MAX_WORDS
    items = [ln for ln in findings.splitlines() if re.match(r"\d+\. ", ln)]
    assert 1 <= len(items) <= page.MAX_FINDINGS
    for item in items:
        body = claims_mod.MARKER.sub("", item).strip()
        assert body.count("](../figures/") == 1, item           # each finding links its figure
        assert not re.search(r"\.\s+[A-Z]", body.split(" ([figure]")[0][3:]), item   # one sentence
    for code in ("SD =", "SW =", "VD =", "VW =", "c*K is"):
        assert findings.count(code) == 1, code
    assert "\nThis does not show that" in findings            # the closing line: what the study does not show
    assert "supported" not in findings


def test_each_claim_is_one_answer_with_its_evidence(built):
    _, _, claims = built
    ids = [c.id for c in claims]
    assert len(ids) == len(set(ids))
    for c in claims:
        assert c.answer in claims_mod.ANSWERS and c.question.endswith("?") and c.evidence
        assert c.sentence.endswith(".")
        if c.figure:
            assert (REPO / c.figure).is_file(), c.figure
    with pytest.raises(ValueError):
        claims_mod.Claim("x", "q?", "supported", "s.", "e")


def test_cli_without_summaries_writes_nothing(tmp_path, capsys):
    assert findings_main.main(["--results", str(tmp_path), "--figures", str(tmp_path / "f")]) == 1
    assert "missing" in capsys.readouterr().err and not list(tmp_path.iterdir())
    assert findings_main.main(["--results", str(tmp_path / "nope")]) == 2


def test_cli_writes_findings_claims_and_the_readme_line(tmp_path):
    results = tmp_path / "results"
    shutil.copytree(RESULTS, results, ignore=shutil.ignore_patterns("*.npz", "wall_stress.csv", "logs"))
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{page.README_START}\nold text\n{page.README_END}\n\nrest\n")
    assert findings_main.main(["--results", str(results), "--figures", str(tmp_path / "fig"),
                               "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old text" not in text and "In short:" in text and text.endswith("rest\n")
    assert (tmp_path / "fig" / "fig_answer.png").is_file() and (results / "claims.csv").is_file()
