"""Pinned counterexamples (docs/FINDINGS.md): each a :class:`Case` the suite replays first.

``MINIMAL`` is what Hypothesis shrinks every case toward: the paper's scenario with no attack,
a constant HDV without disturbance, seed 0, and the suite's base settings.
"""

from __future__ import annotations

from .strategies import Case

#: F1, F3, F4, F5, F6: the paper's scenario without attack and with a deterministic HDV.
MINIMAL = Case()

#: F2 (baseline loses forward invariance): constant exponential attack, constant HDV.
BASELINE_UNSAFE = Case(
    attack=("attack.kind=piecewise", "attack.knots_s=[0.0]", "attack.eta_values_A=[1.053]",
            "attack.eta_values_B=[1.284]", "attack.kappa_values_A=[0.299]",
            "attack.kappa_values_B=[-0.5]"),
    hdv=("hdv.policy=constant", "hdv.disturbance_bound=[0.406, 0.095, 0.263, 0.182]"),
    initial=("vehicles.A=[47.17, 4.034, -0.0022, 27.97]",
             "vehicles.B=[23.76, -0.132, 0.0107, 25.27]",
             "vehicles.H=[8.03, 3.861, -0.0023, 29.8]",
             "vehicles.U=[63.15, -0.143, 0.0002, 18.89]"),
    perturbation=("cav.ellipse_a=[0.609, 0.573]", "cav.ellipse_b=[0.102, 0.099]",
                  "cav.v_desired_mps=31.99"),
    seed=60149)

#: F7 (EDSR speed error above the UUB bound): eq30-family attack with late onsets.
EDSR_UUB = Case(
    attack=("attack.kind=sinusoid", "attack.eta=[1.288, 0.326]", "attack.kappa=[0.445, 0.296]",
            "attack.omega=[4.71, 7.37]", "attack.phase=[2.06, 0.574]",
            "attack.onset_s=[4.15, 0.9]"),
    hdv=("hdv.policy=scripted", "hdv.script_knots_s=[0.0]", "hdv.script_u=[-0.258]",
         "hdv.script_phi=[-0.0044]", "hdv.disturbance_bound=[0.231, 0.192, 0.276, 0.25]"),
    initial=("vehicles.A=[54.59, 4.15, 0.009, 28.44]",
             "vehicles.B=[23.83, -0.065, -0.0063, 26.15]",
             "vehicles.H=[12.33, 4.15, -0.0101, 29.5]",
             "vehicles.U=[61.34, 0.054, -0.0094, 20.23]"),
    perturbation=("cav.ellipse_a=[0.586, 0.654]", "cav.ellipse_b=[0.104, 0.11]",
                  "cav.v_desired_mps=28.6"),
    seed=2654)

#: F8 (baseline QP infeasible): a slowly growing attack on B from 2.3 s, scripted HDV.
BASELINE_INFEASIBLE = Case(
    attack=("attack.kind=sinusoid", "attack.eta=[0.019, 0.696]", "attack.kappa=[0.462, 0.022]",
            "attack.omega=[1.09, 0.0]", "attack.phase=[2.049, 0.295]",
            "attack.onset_s=[3.8, 2.3]"),
    hdv=("hdv.policy=scripted", "hdv.script_knots_s=[0.0, 0.7, 1.8, 2.7]",
         "hdv.script_u=[-0.006, -1.45, 0.296, 0.294]",
         "hdv.script_phi=[-0.0031, 0.0099, -0.0082, -0.0051]",
         "hdv.disturbance_bound=[0.09, 0.411, 0.029, 0.315]"),
    initial=("vehicles.A=[51.2, 4.12, 0.0022, 30.21]",
             "vehicles.B=[23.67, -0.192, -0.0072, 25.62]",
             "vehicles.H=[7.2, 4.03, -0.0034, 27.47]",
             "vehicles.U=[57.56, 0.006, -0.0126, 19.48]"),
    perturbation=("cav.ellipse_a=[0.573, 0.545]", "cav.ellipse_b=[0.093, 0.098]",
                  "cav.v_desired_mps=31.24"),
    seed=82)

#: F10 (Hypothesis-shrunk from a forward_invariance-baseline failure, 337 calls): no attack,
#: only an HDV heading-rate disturbance; DAQP reports numerical_error from t = 1.25 s and the
#: held input leaves the road, where Clarabel stays safe (but has 10 infeasible solves from 2.2 s).
DAQP_NUMERICAL = Case(hdv=("hdv.policy=constant", "hdv.disturbance_bound=[0.0, 0.0, 0.455, 0.0]"))

#: F9: the paper's literal HDV policy (i.i.d. phi_H in +-0.2 pi every Ts), paper's termination.
LITERAL = Case(hdv=("hdv.policy=literal",),
               base=("sim.t_final_s=1.0", "sim.stop_on_completion=false"))

#: F16 (EDSR, UUB with a feasible QP): an attack on A from 4.2 s growing as e^{0.5 t}; every QP
#: usable, |eps_A| = 2.014 m/s > B = 2 at 4.993 s. Generated under the ``dev`` profile (a
#: planted-bug sweep's control run, 2026-12-24); the derandomized ``ci`` profile never drew it.
EDSR_UUB_FEASIBLE = Case(
    attack=("attack.kind=sinusoid", "attack.eta=[0.544, 0.005]", "attack.kappa=[0.5, 0.0]",
            "attack.omega=[0.26, 0.0]", "attack.phase=[0.0, 0.0]", "attack.onset_s=[4.2, 1.25]"),
    hdv=("hdv.policy=constant", "hdv.disturbance_bound=[0.51, 0.473, 0.5, 0.001]"),
    initial=("vehicles.A=[50.0, 4.001, 0.0098, 29.01]", "vehicles.B=[20.0, 0.004, 0.0001, 25.0]",
             "vehicles.H=[10.0, 4.0, 0.0, 28.0]", "vehicles.U=[60.0, 0.0, 0.0001, 20.0]"),
    perturbation=("cav.ellipse_a=[0.6, 0.6]", "cav.ellipse_b=[0.1, 0.1]",
                  "cav.v_desired_mps=29.74"),
    seed=1, fallback=("qp.on_infeasible=hold",))

#: F17 (EDSR unsafe with every QP feasible, no attack): a drivable HDV (the scenario's defaults,
#: seed 0) and a perturbed start; eq24's relay (|gamma_hat_B| ~ 30) cancels the QP's braking
#: u_B^s = -7 while B's eq19 row is active, and B-U < 0 at 4.869 s with all 100 solves optimal.
#: Drawn by ``cases(fallback=fallbacks())`` under the ``ci`` profile in a probe (helper 72,
#: 2026-12-25; the test's own ci draws never reached it), then simplified by hand.
EDSR_UNSAFE_FEASIBLE = Case(
    hdv=("hdv.policy=drivable",),
    initial=("vehicles.B=[22.08, 0.112, 0.0105, 26.28]",
             "vehicles.H=[10.25, 3.897, -0.0184, 28.9]",
             "vehicles.U=[59.36, 0.117, 0.0178, 20.49]"),
    perturbation=("cav.ellipse_a=[0.646, 0.658]", "cav.ellipse_b=[0.101, 0.11]",
                  "cav.v_desired_mps=28.17"))

ALL = {"MINIMAL": MINIMAL, "BASELINE_UNSAFE": BASELINE_UNSAFE, "EDSR_UUB": EDSR_UUB,
       "BASELINE_INFEASIBLE": BASELINE_INFEASIBLE, "DAQP_NUMERICAL": DAQP_NUMERICAL,
       "LITERAL": LITERAL, "EDSR_UUB_FEASIBLE": EDSR_UUB_FEASIBLE,
       "EDSR_UNSAFE_FEASIBLE": EDSR_UNSAFE_FEASIBLE}
