"""``osl tree``: the ASCII tree on stdout, a PNG and a .dot beside it, for every strategy."""

from __future__ import annotations

import pytest

from autonomy.strategies import STRATEGIES
from scenarios.cli import main


@pytest.mark.parametrize("strategy", sorted(STRATEGIES))
def test_osl_tree_prints_and_draws(strategy, tmp_path, capsys):
    out = tmp_path / "pictures" / f"{strategy}.png"
    assert main(["tree", "--strategy", strategy, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Initial Plume Search" in text and "--> Moving" in text and "Trigger Conditions" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    dot = out.with_suffix(".dot").read_text()
    assert dot.startswith("digraph") and "Moving" in dot


def test_osl_tree_hybrid_has_the_papers_branches(tmp_path, capsys):
    assert main(["tree", "--strategy", "hybrid", "--out", str(tmp_path / "h.png")]) == 0
    text = capsys.readouterr().out
    for name in ("Hybrid Fast-Cognitive", "Hybrid OSL", "Deliberative", "Memory Recovery", "Source Declaration",
                 "Source-Directed Vector v_e", "Crossflow Vector v_x", "Evaluating Odour State"):
        assert name in text


def test_osl_tree_rejects_an_unknown_strategy(capsys):
    with pytest.raises(SystemExit):
        main(["tree", "--strategy", "gradient"])
    assert "invalid choice" in capsys.readouterr().err
