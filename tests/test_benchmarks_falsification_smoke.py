"""The falsification benchmark still runs and has its documented shape (figures are printed by
`python -m benchmarks.falsification`, never asserted)."""

from __future__ import annotations

import json

from benchmarks.falsification import PROBLEMS, main, run_all
from falsification.optimizers import DEFAULT_OPTIMIZER


def test_quick_run_has_the_documented_shape() -> None:
    out = run_all(quick=True)
    assert out["default_optimizer"] == DEFAULT_OPTIMIZER
    assert len(out["problems"]) == 2
    for p in out["problems"]:
        assert {"name", "dimension", "random_fr", "results"} <= set(p)
        assert set(p["results"]) == {"random", DEFAULT_OPTIMIZER}
        for r in p["results"].values():
            assert set(r) == {"fr", "mean_sims", "median_sims", "best"}
            assert 0.0 <= r["fr"] <= 1.0
            assert (r["mean_sims"] is None) == (r["fr"] == 0.0)
        assert p["random_fr"] == p["results"]["random"]["fr"]


def test_problem_set_covers_what_the_issue_asks() -> None:
    assert len(PROBLEMS) >= 6
    assert {p.controller for p in PROBLEMS} >= {"edsr", "baseline"}
    assert any(p.spec for p in PROBLEMS)
    assert max(len(p.space()["dims"]) for p in PROBLEMS) >= 10


def test_cli_prints_one_json_object(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["--json", "--quick", "--problems", PROBLEMS[1].name, "--optimizers",
                 "random"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in data["problems"]] == [PROBLEMS[1].name]
