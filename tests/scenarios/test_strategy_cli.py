"""``osl tree``: the ASCII tree on stdout, a PNG and a .dot beside it, for every strategy; policy
strategies on ``osl run`` and ``osl campaign``."""

from __future__ import annotations

import json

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


def test_osl_run_flies_a_policy_given_as_a_file(tmp_path, capsys):
    path = tmp_path / "mine.py"
    path.write_text("from autonomy.strategies.policy import hybrid_switch as act\n")
    assert main(["run", "--scenario", "s1", "--strategy", f"policy:{path}:act", "--seed", "3", "--json"]) == 0
    policy = json.loads(capsys.readouterr().out)
    assert main(["run", "--scenario", "s1", "--strategy", "hybrid", "--seed", "3", "--json"]) == 0
    hybrid = json.loads(capsys.readouterr().out)
    timing = ("computation_time_s", "search_time_s", "compute_per_decision_ms")
    assert {k: v for k, v in policy.items() if k not in timing} == {k: v for k, v in hybrid.items() if k not in timing}


def test_osl_run_and_campaign_refuse_a_policy_that_does_not_load(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["run", "--strategy", "policy:no_such_module:act"])
    assert "cannot import no_such_module" in capsys.readouterr().err
    code = main(["campaign", "--scenarios", "s1", "--strategies", "hybrid,policy:autonomy:nothing", "--runs", "1",
                 "--out", str(tmp_path / "c")])
    assert code != 0
    assert "--strategies: 'policy:autonomy:nothing': autonomy has no callable 'nothing'" in capsys.readouterr().err
