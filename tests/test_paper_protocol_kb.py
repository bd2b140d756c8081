"""analysis.paper_protocol.kb: the K_b search of the paper's protocol (fixed before its runs) on synthetic
labels, and the sweep tables it writes parse as the sweep runner's."""
import pytest

from analysis.core.classify import Label
from analysis.paper_protocol import kb
from conftest import REPO


def labels(runs):
    """{(1.0, K, seed): Label} of {(K, seed): outcome}."""
    return {(1.0, K, s): Label(case=f"K{K}-s{s}", outcome=o, residue=0.5 if o == "arched" else 0.05)
            for (K, s), o in runs.items()}


def test_the_coarse_pass_runs_up_the_grid_until_one_arches():
    st = kb.kb_state(labels({(4.0, 1): "empty", (6.0, 1): "wall film", (8.0, 1): "wall film"}))
    assert st["first_arched"] is None and not st["done"] and st["next"] == [(K, 1) for K in kb.K_GRID[3:]]
    assert kb.next_table(st) is None


def test_a_wall_film_never_counts_as_an_arch_and_the_grid_can_run_out():
    st = kb.kb_state(labels({(K, 1): "wall film" for K in kb.K_GRID}))
    assert st["done"] and st["K_b"] is None and "K_b is beyond the grid" in kb.sentence(st)


def test_five_seeds_at_the_first_arching_k_and_the_k_below():
    runs = {(K, 1): "wall film" for K in kb.K_GRID[:4]} | {(16.0, 1): "arched", (24.0, 1): "arched"}
    st = kb.kb_state(labels(runs))
    assert st["first_arched"] == 16.0 and st["next"] == [(12.0, s) for s in (2, 3, 4, 5)] + [
        (16.0, s) for s in (2, 3, 4, 5)]
    name, text = kb.next_table(st)
    assert name == "paper-protocol-1b-kb-seeds.table" and text.count("PP-VW-K16-c1.00-s") == 4


@pytest.mark.parametrize("arched_12, arched_16, K_b", [(4, 5, 12.0), (3, 4, 16.0), (0, 5, 16.0)])
def test_k_b_is_the_smaller_of_the_two_with_four_of_five(arched_12, arched_16, K_b):
    runs = {(K, 1): "wall film" for K in kb.K_GRID[:3]}
    for K, k in ((12.0, arched_12), (16.0, arched_16)):
        runs |= {(K, s): "arched" if s <= k else "wall film" for s in range(1, 6)}
    runs[16.0, 1] = "arched"
    if arched_12 >= 1:                     # seed 1 of K 12 decides the coarse pass: keep it not arched
        runs[12.0, 1], runs[12.0, 5] = "wall film", "arched"
    st = kb.kb_state(labels(runs))
    assert st["first_arched"] == 16.0 and st["K_b"] == K_b and st["done"]
    name, text = kb.next_table(st)
    assert name == "paper-protocol-1-stage1.table"
    assert f"PP-VW-K{K_b:g}-c0.10-s5" in text and "PP-VW-dry-s1" in text and f"PP-VW-K{K_b:g}-c1.00-s3" in text


def test_neither_passing_asks_for_the_next_k_up():
    runs = {(K, 1): "wall film" for K in kb.K_GRID[:3]}
    runs |= {(12.0, s): "wall film" for s in range(1, 6)} | {(16.0, s): ("arched" if s <= 3 else "empty")
                                                             for s in range(1, 6)}
    st = kb.kb_state(labels(runs))
    assert st["K_b"] is None and st["next"] == [(24.0, s) for s in range(1, 6)]


def test_the_stage1_table_is_a_valid_sweep_table(tmp_path):
    """Every case passes silo.py's own checks (a dry control at c* = 0 without wet walls or a K)."""
    import sweep_table
    runs = {(4.0, s): "arched" for s in range(1, 6)}
    name, text = kb.next_table(kb.kb_state(labels(runs)))
    path = tmp_path / name
    path.write_text(text)
    cases = sweep_table.load(str(path))
    assert name == "paper-protocol-1-stage1.table" and len(cases) == len(kb.STAGE1_CSTAR) * kb.SEEDS
    assert {c[1] for c in cases} >= {"PP-VW-dry-s1", "PP-VW-K4-c0.25-s2", "PP-VW-K4-c1.00-s5"}
