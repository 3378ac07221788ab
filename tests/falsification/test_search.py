"""Search that sees structure: the evaluation cache, the parts the optimizer sees, the bandit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from falsification.campaign import CACHE_QUANTUM, Campaign, _RunEvaluator, run_campaign
from falsification.executors import SerialExecutor
from falsification.objectives import make_objective
from falsification.optimizers import DEFAULT_OPTIMIZER, OPTIMIZERS, StopSearch


@pytest.mark.parametrize("optimizer", ["dual_annealing", "nelder_mead", "cmaes"])
def test_no_point_is_simulated_twice(optimizer: str, make_campaign, tmp_path: Path) -> None:
    """Local searches re-ask points (a converged simplex, finite-difference probes clipped at
    a bound); the cache answers them."""
    log = tmp_path / "points.log"
    c = make_campaign(f"falsification.synthetic:ball(radius=0.0,log={log})",
                      optimizer=optimizer, budget=150, runs=1)
    result = run_campaign(c)
    points = [line.split(" ", 1)[1] for line in log.read_text().splitlines()]
    assert len(points) == result.sims_total == 150
    assert len(set(points)) == len(points)


def test_cache_answers_repeats_without_simulating(make_campaign, tmp_path: Path) -> None:
    log = tmp_path / "points.log"
    c = make_campaign(f"falsification.synthetic:ball(log={log})", optimizer="random",
                      budget=50, runs=1)
    objective = make_objective(c.objective, space=c.space, scenario=c.scenario,
                               controller=c.controller)
    ev = _RunEvaluator(c, 0, objective, 0, SerialExecutor(), None, None)
    u = np.array([[0.1, 0.2, 0.3], [0.1, 0.2, 0.3 + CACHE_QUANTUM / 10], [0.5, 0.5, 0.5]])
    first = ev(u)
    assert first[0] == first[1] and len(ev.points) == 2
    again = ev(u[::-1])
    assert list(again) == list(first[::-1]) and len(ev.points) == 2
    assert len(log.read_text().splitlines()) == 2


def test_evaluator_exposes_parts(make_campaign) -> None:
    c = make_campaign("falsification.synthetic:plateau", optimizer="random", budget=10)
    objective = make_objective(c.objective, space=c.space, scenario=c.scenario,
                               controller=c.controller)
    ev = _RunEvaluator(c, 0, objective, 0, SerialExecutor(), None, None)
    values, parts = ev.evaluate_parts(np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]))
    assert parts.shape == (2, 2) and np.array_equal(values, parts.min(axis=1))
    assert parts[0, 0] == parts[1, 0] == 0.1 and parts[0, 1] != parts[1, 1]
    assert ev.stopped is False
    with pytest.raises(StopSearch):  # a point inside the ball: the run ends there
        ev.evaluate_parts(np.array([[0.8, 0.2, 0.8], [0.0, 1.0, 0.0]]))
    assert len(ev.points) == 3


def _fr(make_campaign, objective: str, optimizer: str) -> float:
    return run_campaign(make_campaign(objective, optimizer=optimizer, budget=100, runs=10,
                                      seed=3)).falsification_rate


def test_bandit_climbs_the_part_that_the_minimum_hides(make_campaign) -> None:
    """Known answer: on a plateau the minimum is flat, the ball's part is not. The bandit
    falsifies every run; with the parts hidden (the control) it does no better than random."""
    seen = _fr(make_campaign, "falsification.synthetic:plateau", "bandit")
    hidden = _fr(make_campaign, "falsification.synthetic:plateau(hide_parts=1)", "bandit")
    rnd = _fr(make_campaign, "falsification.synthetic:plateau", "random")
    assert seen == 1.0
    assert hidden <= 0.5 and rnd <= 0.5


def test_default_optimizer_is_registered_and_used() -> None:
    assert DEFAULT_OPTIMIZER in OPTIMIZERS
    assert Campaign.__dataclass_fields__["optimizer"].default == DEFAULT_OPTIMIZER


def test_optimizer_options_reach_the_optimizer() -> None:
    from falsification.optimizers import get_optimizer

    assert get_optimizer("cmaes", [("popsize", "12"), ("sigma0", "0.1")]).popsize == 12
    assert get_optimizer("dual_annealing", [("no_local_search", "True")]).no_local_search
    assert get_optimizer("de", [("mutation", "(0.4, 0.9)")]).mutation == (0.4, 0.9)
    from falsification.errors import InvalidCampaign

    with pytest.raises(InvalidCampaign, match="no option 'pop'; its options are sigma0, popsize"):
        get_optimizer("cmaes", [("pop", "3")])
    with pytest.raises(InvalidCampaign, match="popsize is a int"):
        get_optimizer("cmaes", [("popsize", "1.5")])
    with pytest.raises(InvalidCampaign, match="is a bool"):
        get_optimizer("dual_annealing", [("no_local_search", "1")])


def test_optimizer_option_on_the_cli(box_file: Path, tmp_path: Path) -> None:
    import json

    from click.testing import CliRunner

    from falsification.cli import falsify

    base = ["--controller", "edsr", "--space", str(box_file), "--objective",
            "falsification.synthetic:ball(radius=0.2)", "--budget", "40", "--json"]
    res = CliRunner().invoke(falsify, [*base, "--optimizer", "cmaes", "--optimizer-option",
                                       "popsize=40", "--out", str(tmp_path / "a")])
    assert res.exit_code in (0, 1), res.output
    assert json.loads(res.stdout)["runs_detail"][0]["sims"] <= 40
    res = CliRunner().invoke(falsify, [*base, "--optimizer", "cmaes", "--optimizer-option",
                                       "nope=1", "--out", str(tmp_path / "b")])
    assert res.exit_code == 2 and "no option 'nope'" in res.output


def test_a_plugin_objective_leaves_an_mcap_that_replay_reproduces(tmp_path: Path) -> None:
    import json

    from click.testing import CliRunner

    from edsr.replay_cli import replay
    from falsification.cli import falsify

    res = CliRunner().invoke(falsify, [
        "paper_drivable", "--controller", "baseline", "--optimizer", "random", "--budget", "2",
        "--objective", "_falsification_support:speed_plugin(margin=100)", "--out",
        str(tmp_path / "c"), "--json"])
    assert res.exit_code == 1, res.output
    (path,) = json.loads(res.stdout)["counterexamples"]
    assert path.endswith(".mcap")
    res = CliRunner().invoke(replay, [path, "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["reproduced"] is True


def test_bandit_lhs_design_covers_every_stratum() -> None:
    from falsification.optimizers import get_optimizer

    asked: list[np.ndarray] = []

    def evaluate(batch: np.ndarray) -> np.ndarray:
        asked.append(np.asarray(batch))
        raise StopSearch

    with pytest.raises(StopSearch):
        get_optimizer("bandit", [("design", "'lhs'"), ("initial", "8")]).minimize(
            evaluate, 3, budget=50, seed=np.random.SeedSequence(1))
    from falsification.errors import InvalidCampaign

    with pytest.raises(InvalidCampaign, match="'uniform' or 'lhs'"):
        get_optimizer("bandit", [("design", "'sobol'")])
    first = asked[0]
    assert first.shape == (8, 3)
    for col in first.T:
        assert sorted(np.floor(col * 8).astype(int)) == list(range(8))


_OPT_TOML = """
[dims]
x = [-5.0, 5.0]
y = [0.0, 1.0]

[optimizer]
{table}
"""


@pytest.mark.parametrize(("table", "field", "message"), [
    ('name = "cmaes"\npopsize = 1.5', "optimizer.popsize", "cmaes's popsize is a int"),
    ('name = "cmaes"\npop = 4', "optimizer.pop", "cmaes has no option 'pop'"),
    ("popsize = 2.5", "optimizer.popsize", "bandit_gp's popsize is a int"),
    ('name = "nope"', "optimizer.name", "name = 'nope' is unknown"),
    ('name = "cmaes"\nsigma0 = -0.1', "optimizer.sigma0", "cmaes's sigma0 must be finite and > 0"),
    ("beta = -1.0", "optimizer.beta", "bandit_gp's beta must be finite and >= 0"),
    ("beta = inf", "optimizer.beta", "bandit_gp's beta must be finite and >= 0"),
    ("boundary = nan", "optimizer.boundary", "bandit_gp's boundary must be finite and in"),
    ("name = 3", "optimizer.name", "name must be a string"),
])
def test_optimizer_table_in_a_space_file_is_checked(table: str, field: str | None, message: str,
                                                    tmp_path: Path) -> None:
    import json

    from click.testing import CliRunner

    from falsification.cli import falsify

    path = tmp_path / "s.toml"
    path.write_text(_OPT_TOML.format(table=table))
    res = CliRunner().invoke(falsify, ["--controller", "edsr", "--space", str(path),
                                       "--objective", "falsification.synthetic:ball",
                                       "--budget", "5", "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 2, res.output
    err = json.loads(res.stdout)["error"]
    assert message in err["message"] and "[optimizer]" in err["message"]
    if field:
        assert err["field"] == field


def test_optimizer_table_in_a_space_file_sets_the_campaign(tmp_path: Path) -> None:
    """The file's [optimizer] picks the optimizer and its options (in the fingerprint);
    --optimizer-option wins on the same key; another --optimizer drops the file's options."""
    import json

    from click.testing import CliRunner

    from falsification.cli import falsify
    from falsification.ledger import Ledger

    path = tmp_path / "s.toml"
    path.write_text(_OPT_TOML.format(table='name = "cmaes"\npopsize = 40\nsigma0 = 0.1'))
    base = ["--controller", "edsr", "--space", str(path), "--objective",
            "falsification.synthetic:ball(radius=0.0)", "--budget", "40", "--json"]

    def run(*extra: str, out: str) -> dict:
        res = CliRunner().invoke(falsify, [*base, *extra, "--out", str(tmp_path / out)])
        assert res.exit_code == 0, res.output
        ledger = Ledger(tmp_path / out / "ledger.sqlite")
        try:
            return {"json": json.loads(res.stdout),
                    "fingerprint": ledger.get_meta("config")}
        finally:
            ledger.close()

    a = run(out="a")
    assert a["json"]["optimizer"] == "cmaes"
    assert a["fingerprint"]["optimizer_options"] == [["popsize", "40"], ["sigma0", "0.1"]]
    b = run("--optimizer-option", "popsize=12", out="b")
    assert b["fingerprint"]["optimizer_options"] == [["sigma0", "0.1"], ["popsize", "12"]]
    c = run("--optimizer", "random", out="c")
    assert c["json"]["optimizer"] == "random" and "optimizer_options" not in c["fingerprint"]


def test_gp_lcb_picks_the_predicted_minimum_or_the_unknown() -> None:
    """Known answers of the GP arms' choice: with beta = 0 the predicted minimum of a smooth
    part (x - 0.7)^2; with a large beta the middle of the widest gap in the data (the most
    uncertain); a periodic coordinate is measured around the circle (0.01 is near 0.99)."""
    from falsification.optimizers.surrogate import lcb_pick

    X = np.array([[0.0], [0.1], [0.6], [0.7], [0.8], [1.0]])
    y = (X[:, 0] - 0.7) ** 2
    grid = np.linspace(0.0, 1.0, 201)[:, None]
    flat = np.zeros(1, dtype=bool)
    assert abs(lcb_pick(X, y, grid, periodic=flat, beta=0.0)[0] - 0.7) < 0.03
    assert abs(lcb_pick(X, y, grid, periodic=flat, beta=50.0)[0] - 0.35) < 0.05
    from falsification.optimizers.surrogate import _embed

    e = _embed(np.array([[0.01, 0.5], [0.99, 0.5], [0.51, 0.5]]), np.array([True, False]))
    assert abs(np.linalg.norm(e[0] - e[1]) - 0.02) < 1e-4  # across the wrap: near
    assert abs(np.linalg.norm(e[0] - e[2]) - 1 / np.pi) < 1e-9  # opposite: the diameter


def test_ard_lengths_find_the_dimension_the_part_depends_on() -> None:
    """Known answer: a part that varies along coordinate 2 only (a narrow dip, as the hdv
    problem's speed margins along phi_H at the first knot), over 6-D: the fit gives coordinate
    2 the shortest length scale, shorter than every other by 4x; a periodic coordinate gets
    one length for its two embedded columns."""
    from falsification.optimizers.surrogate import fit_lengths, modelled

    rng = np.random.default_rng(0)
    X = rng.random((120, 6))
    y = 1.0 - np.exp(-0.5 * ((X[:, 2] - 0.6) / 0.05) ** 2)
    periodic = np.array([False, True, False, False, False, False])
    lengths = None
    for _ in range(8):
        lengths = fit_lengths(*modelled(X, y), periodic, lengths)
    assert lengths is not None and lengths.shape == (6,)
    others = np.delete(lengths, 2)
    assert int(np.argmin(lengths)) == 2 and lengths[2] * 4 <= others.min()


def test_default_optimizer_climbs_the_part_that_the_minimum_hides(make_campaign) -> None:
    """The default (``bandit_gp``: GP arms, per-dimension lengths, faces, LHS, patience) on the
    plateau: every run falsified at budget 100; with the parts hidden (the control) it sees a
    flat minimum and does no better than random (measured: 10/10 vs 1/10, random 3/10)."""
    seen = _fr(make_campaign, "falsification.synthetic:plateau", DEFAULT_OPTIMIZER)
    hidden = _fr(make_campaign, "falsification.synthetic:plateau(hide_parts=1)",
                 DEFAULT_OPTIMIZER)
    assert seen == 1.0 and hidden <= 0.5


def test_gp_arm_patience_leaves_a_part_that_stalls(make_campaign) -> None:
    """Known answer: ``decoy``'s first part draws the bandit (its minimum is near zero for its
    spread) but never falsifies. A gp arm that has not improved its part for ``patience`` plays
    is rested, so the arm of the part that leads to the ball gets played: at budget 40 (10 runs,
    seed 3) patience 5 falsifies every run; without it (patience 0, the control) most runs stay
    on the decoy (measured: 10/10 vs 3/10)."""
    def fr(patience: int) -> float:
        c = make_campaign("falsification.synthetic:decoy(floor=0.001,radius=0.08)",
                          optimizer="bandit_gp", optimizer_options=(("patience", str(patience)),),
                          budget=40, runs=10, seed=3)
        return run_campaign(c).falsification_rate

    assert fr(5) == 1.0
    assert fr(0) <= 0.5


def test_faces_put_one_coordinate_on_a_bound() -> None:
    """``faces`` candidates: each of the points with one non-periodic coordinate at 0, then 1."""
    from falsification.optimizers.bandit import _faces

    x = np.array([[0.3, 0.6, 0.9]])
    f = _faces(x, np.array([False, True, False]))
    assert f.shape == (4, 3)
    expected = [[0.0, 0.6, 0.9], [1.0, 0.6, 0.9], [0.3, 0.6, 0.0], [0.3, 0.6, 1.0]]
    assert np.array_equal(f, np.array(expected))


def test_gp_arm_candidates_leave_out_the_points_already_evaluated() -> None:
    """A simulation is deterministic, so a known point is never a candidate: a copy (within the
    cache's 1e-6 grid) and, across a periodic coordinate's wrap, 0.9999999 ~ 0 are dropped; a
    point 1e-5 away is kept. (A best point already on a face is its own projection onto it.)"""
    from falsification.optimizers.bandit import _unseen

    X = np.array([[0.0, 0.5], [0.3, 1.0]])
    cand = np.array([[0.0, 0.5], [0.3, 1.0 - 4e-7], [0.99999995, 0.5], [0.3 + 1e-5, 1.0]])
    periodic = np.array([True, False])
    assert np.array_equal(_unseen(cand, X, periodic), cand[3:])
    assert np.array_equal(_unseen(cand, X, np.array([False, False])), cand[2:])


def test_probability_of_falsification_looks_where_the_part_may_be_below_zero() -> None:
    """Known answer of ``acquisition="pof"`` (the largest ``(0 - mean) / sd``): the part dips
    to 0.2 at 0.5 and is 1 elsewhere on the data. Beside the best point the GP is sure the part
    is ~0.2 > 0, so pof picks a point far from the data (uncertain), while LCB with beta 0
    picks beside the best point; with a dip to -0.05 (a value below the threshold predicted
    there) pof picks beside it too."""
    from falsification.optimizers.surrogate import lcb_pick

    X = np.array([[0.05], [0.3], [0.5], [0.7], [0.95]])
    y = np.array([1.0, 1.0, 0.2, 1.0, 1.0])
    cand = np.array([[0.51], [0.16], [0.83]])
    flat = np.zeros(1, dtype=bool)
    assert lcb_pick(X, y, cand, periodic=flat, beta=0.0)[0] == 0.51
    assert lcb_pick(X, y, cand, periodic=flat, beta=0.0, acquisition="pof")[0] != 0.51
    y_below = np.array([1.0, 1.0, -0.05, 1.0, 1.0])
    assert lcb_pick(X, y_below, cand, periodic=flat, beta=0.0, acquisition="pof")[0] == 0.51


def test_bandit_acquisition_is_checked() -> None:
    from falsification.errors import InvalidCampaign
    from falsification.optimizers import get_optimizer

    with pytest.raises(InvalidCampaign, match="acquisition"):
        get_optimizer("bandit_gp", (("acquisition", "ei"),))
    assert get_optimizer("bandit_gp", (("acquisition", "pof"),)).acquisition == "pof"


def test_forest_models_a_band_that_jumps() -> None:
    """Known answer of the ``bandit_forest`` arms' model: a part that is -1 on a band of
    coordinate 2 ([0.55, 0.65], as the hdv problem's phi_H0) and +1 elsewhere, over 5-D with
    the other coordinates inert, from 150 uniform points. The forest's mean has the right sign
    on at least 95 % of 400 fresh points more than 0.03 from the band's edges (nearer, the
    trees' random thresholds fall anywhere in the gap between the data), and its value within
    0.2 of the part's on the median of them; LCB with beta 0 picks a point in the band."""
    from falsification.optimizers.forest import forest_pick, forest_posterior

    rng = np.random.default_rng(1)
    X = rng.random((150, 5))

    def part(P: np.ndarray) -> np.ndarray:
        return np.where(np.abs(P[:, 2] - 0.6) <= 0.05, -1.0, 1.0)

    test = rng.random((400, 5))
    mean, sd, zero = forest_posterior(X, part(X), test, np.random.default_rng(2))
    away = np.minimum(np.abs(test[:, 2] - 0.55), np.abs(test[:, 2] - 0.65)) > 0.03
    assert np.mean(((mean < zero) == (part(test) < 0))[away]) >= 0.95
    y = part(X)
    in_data_units = y.mean() + y.std() * mean  # the trees' mean, not a sum of their leaves
    assert np.median(np.abs(in_data_units - part(test))[away]) < 0.2  # measured: 0.07
    assert sd.shape == (400,) and (sd >= 0).all() and sd.max() > 0
    pick = forest_pick(X, part(X), test, np.random.default_rng(2), beta=0.0, acquisition="lcb")
    assert part(pick[None, :])[0] < 0


def test_forest_of_a_flat_part_is_certain() -> None:
    """Every tree of a constant part is one leaf: mean 0, spread 0 (standardised) at every
    candidate; 0 in the part's units is at -2 standardised (the data are all 2, sd taken as 1)."""
    from falsification.optimizers.forest import forest_posterior

    rng = np.random.default_rng(0)
    mean, sd, zero = forest_posterior(rng.random((20, 3)), np.full(20, 2.0), rng.random((7, 3)),
                                      rng)
    assert np.array_equal(mean, np.zeros(7)) and np.array_equal(sd, np.zeros(7))
    assert zero == -2.0


def test_bandit_local_is_checked() -> None:
    from falsification.errors import InvalidCampaign
    from falsification.optimizers import get_optimizer

    with pytest.raises(InvalidCampaign, match="'cmaes', 'gp' or 'forest'"):
        get_optimizer("bandit_gp", (("local", "tree"),))
    assert get_optimizer("bandit_forest").local == "forest"


def test_boundary_play_bisects_toward_a_step() -> None:
    """``boundary_midpoint``: the midpoint of the pair across which a part jumps most per unit
    distance; once bisected a pair is not asked again, so the next call halves the half that
    holds the step (a part that is constant is not live and plays no role)."""
    from falsification.optimizers.bandit import boundary_midpoint

    periodic = np.array([False, False])
    X = np.array([[0.1, 0.5], [0.9, 0.5]])
    A = np.array([[10.0, 1.0], [5.6, 1.0]])
    done: set[tuple[int, int]] = set()
    mid = boundary_midpoint(X, A, [0], periodic, 0.002, done)
    assert mid is not None and np.allclose(mid, [0.5, 0.5])
    X2, A2 = np.vstack([X, mid]), np.vstack([A, [5.6, 1.0]])  # the step is below 0.5
    mid2 = boundary_midpoint(X2, A2, [0], periodic, 0.002, done)
    assert mid2 is not None and np.allclose(mid2, [0.3, 0.5])


@pytest.mark.parametrize(("X", "A", "periodic", "done", "expected"), [
    ([[0.1], [0.9]], [[2.0], [2.2]], [False], set(), None),  # 10 % of the margin
    ([[0.1], [0.9]], [[1e12], [5.6]], [False], set(), None),  # a failed simulation's penalty
    ([[0.1], [0.101]], [[10.0], [5.6]], [False], set(), None),  # closer than boundary_min
    ([[0.95], [0.15]], [[10.0], [5.6]], [True], set(), [0.05]),  # the short way round
    # the pairs with 0.5005 were bisected, and 0.5 is within boundary_min / 2 of it:
    ([[0.1], [0.9], [0.5005]], [[10.0], [5.6], [7.0]], [False], {(0, 2), (1, 2)}, None),
])
def test_boundary_midpoint_skips_what_is_no_boundary(X, A, periodic, done, expected) -> None:  # type: ignore[no-untyped-def]
    from falsification.optimizers.bandit import boundary_midpoint

    mid = boundary_midpoint(np.array(X, dtype=float), np.array(A, dtype=float), [0],
                            np.array(periodic), 0.002, set(done))
    assert (mid is None) if expected is None else np.allclose(mid, expected)


def test_boundary_plays_find_a_band_at_a_regime_switch(make_campaign) -> None:
    """Known answer: ``switch`` fails only on a band 0.004 wide where a part steps from 10 to
    5.6, and the failing part is flat elsewhere, so no model slope leads there. Boundary plays
    bisect the step: at budget 60 (10 runs, seed 0) ``boundary=0.3`` falsifies every run; the
    same optimizer without them (the control) falsifies few (measured: 10/10 vs 1/10, random
    2/10)."""
    def fr(boundary: str) -> float:
        c = make_campaign("falsification.synthetic:switch", optimizer="bandit_gp",
                          optimizer_options=(("boundary", boundary),), budget=60, runs=10,
                          seed=0)
        return run_campaign(c).falsification_rate

    assert fr("0.3") == 1.0
    assert fr("0") <= 0.3


def test_switch_plays_find_a_band_that_exists_for_some_other_coordinates(make_campaign) -> None:
    """Known answer: ``switch(gate=0.7)`` fails on the band at the step only where the second
    coordinate is >= 0.7, so boundary plays that bisect the step at one setting of it find the
    band 3 times in 10. Switch plays redraw the coordinates the step does not depend on, next
    to the located step (measured at budget 100, 20 runs, seed 0: FR 0.70 with
    ``switch=0.8``, 0.35 without, the control)."""
    def fr(options: tuple[tuple[str, str], ...]) -> float:
        c = make_campaign("falsification.synthetic:switch(gate=0.7,width=0.02)",
                          optimizer="bandit_gp", optimizer_options=options, budget=100,
                          runs=20, seed=0)
        return run_campaign(c).falsification_rate

    assert fr((("boundary", "0.5"), ("switch", "0.8"))) >= 0.6
    assert fr((("boundary", "0.5"),)) <= 0.45


def test_a_switch_point_keeps_the_jumps_coordinates_and_redraws_the_others(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The pair (0.49, 0.3, 0.3) / (0.51, 0.3, 0.3) straddles a step in the first coordinate
    (part 0: 10 below, 5.6 above), and part 0's length scales say only that coordinate matters
    (fixed here: a GP's fit to a pure step is noisy). The point is the midpoint 0.50 moved up to
    ``width`` toward the lower (5.6) end, the other two coordinates uniform."""
    from falsification.optimizers import surrogate
    from falsification.optimizers.bandit import switch_point

    monkeypatch.setattr(surrogate, "fit_lengths", lambda *_a, **_k: np.array([0.05, 1.0, 1.0]))
    rng = np.random.default_rng(3)
    X = rng.random((40, 3))
    X[:2] = [[0.49, 0.3, 0.3], [0.51, 0.3, 0.3]]
    A = np.where(X[:, :1] < 0.5, 10.0, 5.6)
    pts = np.array([switch_point(X, A, [0], [(0, 1)], np.zeros(3, dtype=bool), {}, rng, 0.02)
                    for _ in range(50)])
    assert ((pts[:, 0] >= 0.5) & (pts[:, 0] <= 0.52)).all()
    assert pts[:, 1].std() > 0.2 and pts[:, 2].std() > 0.2
