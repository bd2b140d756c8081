"""The fit cache is keyed on what a fit computes from, and a refit from scratch gives back the
committed fits within a stated tolerance per quantity."""
import json
import shutil

import pytest

from analysis.transition import compute as transition
from analysis.alpha import fitting
from analysis.core import records
from analysis import __main__ as cli
from conftest import REPO

KEYED = fitting.FIT_SOURCES + (("analysis/transition/compute.py", transition.FIT_FUNCTIONS),)


@pytest.fixture
def tree(tmp_path):
    """A copy of the analysis and fracosc sources."""
    for name in ("analysis", "fracosc"):
        shutil.copytree(REPO / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def _edit(path, old, new):
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1))


@pytest.mark.slow
def test_comment_and_docstring_edits_leave_the_key_and_the_report_hash(tree):
    before, report_before = fitting.code_key(KEYED, tree), cli.sources_sha256(tree)
    _edit(tree / "fracosc" / "fitting.py", "import math\n", "import math  # a comment\n# another one\n")
    _edit(tree / "fracosc" / "scheme.py", '"""', '"""A changed docstring. ')
    _edit(tree / "fracosc" / "cli_guards.py", "import", "# a comment of a non-fit module\nimport")
    assert fitting.code_key(KEYED, tree) == before
    assert cli.sources_sha256(tree) == report_before


def test_figure_and_report_edits_leave_the_key(tree):
    before = fitting.code_key(KEYED, tree)
    _edit(tree / "analysis" / "sweep" / "figures.py", "def ", "def _a_new_figure_helper():\n    return 1\n\n\ndef ")
    _edit(tree / "analysis" / "transition" / "render.py", "def report_sections(summary, figures_written=()):\n",
          "def report_sections(summary, figures_written=()):\n    figures_written = tuple(figures_written)\n")
    _edit(tree / "analysis" / "transition" / "__main__.py", "def main(argv=None):\n", "def main(argv=None):\n    argv = argv or None\n")
    _edit(tree / "fracosc" / "__main__.py", "def ", "def _a_new_cli_helper():\n    return 1\n\n\ndef ")
    assert fitting.code_key(KEYED, tree) == before


def test_an_edit_of_the_lambda_identification_changes_the_key(tree):
    """lam_identified decides which lambda a fit entry keeps, so it is fit code (in alpha/fitting.py)."""
    before = fitting.code_key(KEYED, tree)
    _edit(tree / "analysis" / "alpha" / "fitting.py", "if se >= abs(lam):", "if se >= 0.5 * abs(lam):")
    assert fitting.code_key(KEYED, tree) != before


def test_a_code_edit_of_a_fit_module_changes_the_key(tree):
    before = fitting.code_key(KEYED, tree)
    _edit(tree / "analysis" / "alpha" / "fitting.py", "MIN_POINTS = 6", "MIN_POINTS = 7")
    assert fitting.code_key(KEYED, tree) != before


def test_the_numeric_environment_is_in_the_key(monkeypatch):
    recs, _ = records.read_all(REPO / "results" / "dem")
    rec = next(r for r in recs if r.case == "cstar-0")
    key = fitting.input_key(rec)
    env = fitting.numeric_environment()
    assert set(env) == {"numpy", "scipy", "blas"} and env["blas"]
    monkeypatch.setattr(fitting, "numeric_environment", lambda: dict(env, scipy="0.0"))
    assert fitting.input_key(rec) != key


#: per-quantity tolerance of a refit against the committed fits.json: the Fig. 7 fits (profile-
#: likelihood intervals) to a relative 1e-5 (se 1e-4); early-warning fits within fitting.EW_TOLERANCE,
#: and their (regime, sure) verdict exactly unless fitting.regime_fragile says it is fragile
MAIN_REL = {"alpha": 1e-5, "beta": 1e-5, "alpha_se": 1e-4, "beta_se": 1e-4}


@pytest.mark.parametrize("case", ["cstar-0", "cstar-0.8"])
@pytest.mark.slow
def test_a_refit_from_scratch_gives_the_committed_fits(case):
    committed = json.loads((REPO / "results" / "fits.json").read_text())["cases"][case]
    recs, _ = records.read_all(REPO / "results" / "dem")
    fits, problem = fitting.fit_all([r for r in recs if r.case == case], cache=None)
    assert problem is None
    new = fits[case]
    for name, rel in MAIN_REL.items():
        assert new["fit"][name] == pytest.approx(committed["fit"][name], rel=rel, abs=1e-9), name
    assert new["regime"] == committed["regime"] and new["regime_sure"] == committed["regime_sure"]
    tol = fitting.EW_TOLERANCE
    for got, want in zip(new["early_warning"], committed["early_warning"]):
        where = (got["signal"], got["basis"], got["fraction"])
        assert (got["signal"], got["basis"], got["fraction"]) == (want["signal"], want["basis"], want["fraction"])
        if got.get("alpha") is None or want.get("alpha") is None:
            assert got.get("alpha") == want.get("alpha"), where
            continue
        assert abs(got["alpha"] - want["alpha"]) <= tol["alpha"], where
        # at the bound alpha = 1 the linearised se comes from a one-sided Jacobian along a flat
        # valley: on another CPU it moved 6x (0.094 -> 0.015, cstar-0.8 mass/time 25 %) while
        # alpha and the verdict ('mass flow', not sure) stayed; regime_fragile ignores it there too
        if max(got["alpha"], want["alpha"]) < 1.0 - fitting.ALPHA_BOUND_TOL:
            assert abs(got["alpha_se"] - want["alpha_se"]) <= tol["alpha_se_rel"] * want["alpha_se"], where
        if not (got["regime_fragile"] or want.get("regime_fragile")):
            assert (got["regime"], got["regime_sure"]) == (want["regime"], want["regime_sure"]), where


def test_every_fracosc_module_a_fit_imports_is_keyed():
    """A fit module split in two must not drop out of the key: every fracosc module that fracosc.fit
    reaches by its package-relative imports (parsed statically) is in FIT_SOURCES."""
    import ast
    seen, todo = set(), ["__init__"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for node in ast.walk(ast.parse((REPO / "fracosc" / f"{name}.py").read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                todo += [node.module] if node.module else [a.name for a in node.names]
    assert {f"fracosc/{m}.py" for m in seen} <= set(fitting.FIT_SOURCES)
    assert len(seen) >= 5 and not set(fitting.FRACOSC_NOT_FIT) & {f"{m}.py" for m in seen}
