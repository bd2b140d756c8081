"""results/FINDINGS.md: generated from the summaries, every number read back from its source."""
import json
import shutil

import pytest

from analysis.findings import __main__ as findings_main, page as findings

REPO = findings.REPO
RESULTS = REPO / "results"


@pytest.fixture(scope="module")
def page():
    return findings.build(RESULTS)


def test_committed_findings_is_the_generated_page(page):
    text, _ = page
    assert (RESULTS / "FINDINGS.md").read_text() == text


@pytest.mark.slow
def test_every_fact_equals_its_source_value(page):
    _, facts = page
    assert len(facts) >= 10
    for key, fact in facts.items():
        assert findings.source_value(fact) == fact.value, key


def test_every_number_on_the_page_is_a_fact(page):
    text, facts = page
    assert findings.unsourced_numbers(text, facts) == []
    # a number typed by hand, or a fact changed on the page, is caught
    slow = facts["dry.T_d"].text
    assert findings.unsourced_numbers(text.replace(f"{slow} s", f"{slow} s (about 123.4 s)"), facts) == ["123.4"]
    assert findings.unsourced_numbers(text.replace(f"T_d = {slow}", "T_d = 0.111"), facts) == ["0.111"]


def test_page_is_short_and_answers_in_6_to_10_sentences(page):
    text, _ = page
    answer = text.split("**Answer.**", 1)[1].split("<table>", 1)[0]
    items = [line for line in answer.splitlines() if line[:1].isdigit()]
    assert 6 <= len(items) <= 10
    assert 4 <= text.count("<img ") <= 6
    assert "| claim | evidence | figure |" in text
    assert len(text.split()) < 1100               # two screens of prose, figures aside


def test_bridge_model_sentence_only_with_its_summary(tmp_path):
    shutil.copy(RESULTS / findings.SUMMARY, tmp_path / findings.SUMMARY)
    text, _ = findings.build(tmp_path)
    assert "is under way" in text
    (tmp_path / findings.BRIDGE_SUMMARY).write_text(json.dumps({"sentence": "Wall bridges arch the silo."}))
    text, facts = findings.build(tmp_path)
    assert "Wall bridges arch the silo." in text and "is under way" not in text
    # its evidence row names its own summary and figure, not the transition summary
    assert ("| bridge-model campaign | `results/bridge_model_summary.json` | `figures/fig_bridge_model_map.png` |"
            in text)
    assert findings.source_value(facts["bridge.sentence"]) == "Wall bridges arch the silo."


def test_cli_without_summary_writes_nothing(tmp_path, capsys):
    assert findings_main.main(["--results", str(tmp_path)]) == 1
    assert "missing" in capsys.readouterr().err and not list(tmp_path.iterdir())
    assert findings_main.main(["--results", str(tmp_path / "nope")]) == 2
