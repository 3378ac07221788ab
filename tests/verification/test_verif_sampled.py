"""Sampled-data analysis: the linear part, the blow-up mechanism, and the simulator check."""

import math

import pytest

from verification.sampled import (
    attack_limited_horizon_s,
    chatter_onset_s,
    clf_qp_input,
    compare_with_simulator,
    linear_speed_loop,
    predict,
    scenario_for,
    simulator_available,
)


def test_linear_part_stable_at_paper_ts_and_unstable_past_critical():
    lp = linear_speed_loop(c3=1.0, ts_s=0.05)
    assert lp.stable and lp.a_d == pytest.approx(0.975)
    assert lp.lyapunov_p == pytest.approx(1 / (1 - 0.975**2))
    assert not linear_speed_loop(c3=1.0, ts_s=4.5).stable


def test_clf_qp_input_gain():
    assert clf_qp_input(100.0) == pytest.approx(-50.0, rel=1e-3)  # about -(c3/2) eps
    assert abs(clf_qp_input(1e-3)) < 1e-8  # no linear gain at the origin


def test_formulas():
    assert chatter_onset_s(step_s=0.05) == pytest.approx(math.sqrt(math.log(40)))
    assert attack_limited_horizon_s(step_s=0.05, eta=5, kappa=0.5, bound=1.0) == \
        pytest.approx(2 * math.log(8))
    assert attack_limited_horizon_s(step_s=0.05, eta=0, kappa=0.5, bound=1.0) == math.inf


def test_held_compensator_escapes_without_attack():
    pred = predict(scenario_for(0.05, "hold", 15.0, 0.0, 0.0))
    assert pred.t_escape_s is not None and pred.t_escape_s < 15.0 and not pred.survives


def test_continuous_compensator_survives_slow_attack():
    pred = predict(scenario_for(0.05, "continuous", 15.0, 5.0, 0.1))
    assert pred.survives


@pytest.mark.slow
@pytest.mark.skipif(not simulator_available(), reason="edsr.simulator not importable yet")
def test_prediction_agrees_with_simulator():
    cmp = compare_with_simulator((0.05, "hold", 15.0, 0.0, 0.0))
    assert cmp.agrees


def test_the_reduced_model_reads_every_setting_it_models_and_refuses_the_rest() -> None:
    """A negative eta gave an infinite attack-limited horizon; a piecewise attack was read as
    none (``survives`` where the simulator diverges at 13.2 s); rho0, the attack's onset and
    qp.alpha_u were ignored (rho0 = 5 gave the same prediction as 0)."""
    assert attack_limited_horizon_s(step_s=0.001, eta=-5.0, kappa=0.5, bound=1.0) == \
        pytest.approx(attack_limited_horizon_s(step_s=0.001, eta=5.0, kappa=0.5, bound=1.0))
    base = scenario_for(0.05, "continuous", 15.0, 5.0, 0.1)
    ref = predict(base)
    assert predict(base.with_overrides(["compensator.rho0=[0.0, 5.0]"])).final_rho_hat != \
        ref.final_rho_hat
    assert predict(base.with_overrides(["qp.alpha_u=[1.0, 100.0]"])) != ref
    late = predict(base.with_overrides(["attack.onset_s=[0.0, 100.0]"]))
    calm = predict(scenario_for(0.05, "continuous", 15.0, 0.0, 0.1))
    assert late.max_abs_eps_tail == pytest.approx(calm.max_abs_eps_tail)
    piecewise = base.with_overrides([
        "attack.kind=piecewise", "attack.knots_s=[0.0]", "attack.eta_values_A=[0.0]",
        "attack.eta_values_B=[5.0]", "attack.kappa_values_A=[0.0]",
        "attack.kappa_values_B=[0.5]"])
    with pytest.raises(ValueError, match=r"attack\.kind='piecewise'"):
        predict(piecewise)
    with pytest.raises(ValueError, match=r"compensator\.error"):
        predict(base.with_overrides(["compensator.error=reference_model"]))


@pytest.mark.parametrize("evaluation", ["hold", "continuous"])
def test_a_speed_error_of_exactly_zero_does_not_escape(evaluation):
    """eq24 is 0/0 at eps = 0 once exp(-c t^2) has underflowed (t > sqrt(745 / c): 0.86 s at
    c = 1000); its limit there is 0 (edsr.compensator.gamma_hat_of, MODEL_CHOICES "eq24 where
    eps = 0"). The reduced model computed the quotient, caught the ZeroDivisionError as an
    escape, and predicted a blow-up at 0.864 s for a CAV at v_d with no attack, which the
    simulator runs to the horizon with eps = 0 (a probe by helper 101, 2026-12-25)."""
    from verification.sampled import reduced_run

    t, eps, rho, t_esc = reduced_run(eps0=0.0, ts_s=0.05, inner_dt_s=0.01,
                                     evaluation=evaluation, horizon_s=2.0, eta=0.0, kappa=0.0,
                                     c=1000.0)
    assert t_esc is None
    assert t[-1] == pytest.approx(2.0) and not eps.any() and not rho.any()
