"""The proof of Theorem 1 (eq27-eq29 and the paragraph after them) as a list of formal claims.

Each :class:`~verification.spec.Claim` is one step, from the first line of eq27 to the UUB
conclusion, including the final step as the paper literally states it. Pointwise steps are
polynomial inequalities after an explicit polynomialization; trajectory-level steps (the
existence of t1, UUB) name the :mod:`verification.conditions` predicate the audit checks.

Polynomial variables used throughout (CAV index i dropped):

- ``r = |eps|`` >= 0, the speed error magnitude (eq22);
- ``w = sign(eps) u_s`` and ``q = sign(eps) gamma``: with eps = sign(eps) r these make every
  product of eps with u_s or gamma a polynomial (eps u_s = r w, eps gamma = r q), and
  eps gamma_hat = r^2 z / (r + s) exactly; |q| <= g;
- ``g = |gamma|`` >= 0 (eq5); ``s = exp(-c t^2)`` in (0, 1] (eq24); ``z = exp(rho_hat)`` >= 1
  (eq25 with rho_hat(0) = 0 makes rho_hat >= 0); ``delta`` the CLF slack (eq16).

Soundness rule: a polynomialization may only forget relations between the new variables (for
example that s and e are both functions of t): the polynomial hypotheses then describe a
superset of the original points, so a certificate proves the original step, while a
polynomial counterexample proves nothing until it is re-checked in the original expressions.
Strict inequalities are relaxed to their closure for the same reason.

Example
-------
>>> from verification.claims import CLAIMS, claim_named
>>> claim_named("eq29_drop_clf_terms").equation
'eq29, 2nd inequality'
"""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction
from typing import Any

from edsr.errors import UnknownName
from edsr.scenario import Scenario

from .cells import CellProblem
from .poly import var
from .precision import Num
from .spec import Claim, Hypothesis, OriginalCondition, Variable

F = Fraction


def _q(x: float) -> Fraction:
    return Fraction(str(x))


def paper_parameters(scenario: Scenario | None = None) -> dict[str, Fraction]:
    """Exact parameters of the claims, from a scenario's defaults (CAV B, the larger attack).

    Keys: ``c3`` (eq16), ``c`` (eq24), ``alpha`` (eq25), ``kappa`` (attack rate and radius of
    Upsilon), ``eta_bar``, ``kappa_bar`` (Assumption 1), ``p`` (eq20 weight of the speed CLF
    slack), ``delta_bar`` = c3 / (4 p), the largest slack the speed-only QP produces.
    """
    sc = scenario if scenario is not None else Scenario()
    p = _q(sc.qp.p[0])
    c3 = _q(sc.clf.c3)
    return {
        "c3": c3,
        "c": _q(sc.compensator.c[1]),
        "alpha": _q(sc.compensator.alpha[1]),
        "kappa": _q(sc.attack.kappa[1]),
        "eta_bar": _q(sc.attack.eta_bar),
        "kappa_bar": _q(sc.attack.kappa_bar),
        "p": p,
        "delta_bar": c3 / (4 * p),
    }


P = paper_parameters()

r, w, q, g, s, z, delta = var("r", "w", "q", "g", "s", "z", "delta")
e, t, k = var("e", "t", "k")
v, vd, vdot, eps, u_s, gh, gm = var("v", "vd", "vdot", "eps", "u_s", "gh", "gm")

# ---- variables ------------------------------------------------------------------------------

V_R = Variable(name="r", meaning="|eps|, speed error magnitude (m/s), eq22", domain="r >= 0")
V_W = Variable(name="w", meaning="sign(eps) * u_s, nominal input along eps (m/s^2), eq16",
               domain="real")
V_Q = Variable(name="q", meaning="sign(eps) * gamma, attack along eps (m/s^2), eq5",
               domain="-g <= q <= g")
V_G = Variable(name="g", meaning="|gamma|, attack magnitude (m/s^2), eq5", domain="g >= 0")
V_S = Variable(name="s", meaning="exp(-c t^2), eq24 denominator term", domain="0 < s <= 1")
V_Z = Variable(name="z", meaning="exp(rho_hat), eq24-eq25 adaptive gain", domain="z >= 1")
V_D = Variable(name="delta", meaning="CLF slack delta_i(t) of eq16 (m^2/s^3)",
               domain="real (>= 0 where sqrt(delta/c3) is used)")
V_E = Variable(name="e", meaning="exp(kappa_bar t), Assumption 1 envelope", domain="e >= 1")
V_T = Variable(name="t", meaning="time (s)", domain="t >= 0")
V_K = Variable(name="k", meaning="kappa_i(t), attack growth rate at time t (1/s)",
               domain="|k| <= kappa_bar")

# ---- original variables (search boxes for refutations) -------------------------------------

O_EPS = Variable(name="eps", meaning="speed error v - v_d (m/s), eq22", domain="real",
                 lower=F(-10), upper=F(10))
O_US = Variable(name="u_s", meaning="nominal QP input (m/s^2), eq20", domain="real",
                lower=F(-10), upper=F(10))
O_DELTA = Variable(name="delta", meaning="CLF slack (eq16)", domain="delta >= 0",
                   lower=F(0), upper=F(20))
O_GAMMA = Variable(name="gamma", meaning="attack value (m/s^2), eq5", domain="real",
                   lower=F(-20), upper=F(20))
O_RHO = Variable(name="rho_hat", meaning="adaptive exponent (eq25)", domain="rho_hat >= 0",
                 lower=F(0), upper=F(3))
O_T = Variable(name="t", meaning="time (s)", domain="t >= 0", lower=F(0), upper=F(4))
O_ETA = Variable(name="eta", meaning="eta_i(t) of Assumption 1", domain="|eta| <= eta_bar",
                 lower=-P["eta_bar"], upper=P["eta_bar"])
O_K = Variable(name="k", meaning="kappa_i(t) of Assumption 1", domain="|k| <= kappa_bar",
               lower=-P["kappa_bar"], upper=P["kappa_bar"])


def _n(m: Num, name: str) -> Any:
    return m.num(P[name])


def gamma_hat_original(x: Mapping[str, Any], m: Num) -> Any:
    """eq24: eps / (|eps| + exp(-c t^2)) * exp(rho_hat), in backend ``m``."""
    s_ = m.exp(-_n(m, "c") * x["t"] * x["t"])
    return x["eps"] / (m.abs(x["eps"]) + s_) * m.exp(x["rho_hat"])


def vdot_original(x: Mapping[str, Any], m: Num) -> Any:
    """eq27: 2 eps (u_s - gamma_hat + gamma)."""
    return 2 * x["eps"] * (x["u_s"] - gamma_hat_original(x, m) + x["gamma"])


def _eq29_lines(x: Mapping[str, Any], m: Num) -> tuple[Any, Any, Any]:
    rr = m.abs(x["eps"])
    gg = m.abs(x["gamma"])
    s_ = m.exp(-_n(m, "c") * x["t"] * x["t"])
    zz = m.exp(x["rho_hat"])
    comp = 2 * rr * rr / (rr + s_) * zz
    line2 = -_n(m, "c3") * x["eps"] * x["eps"] + x["delta"] - comp + 2 * rr * gg
    line3 = 2 * rr * gg - comp
    line4 = 2 * rr * (rr * gg + s_ * gg - rr * zz) / (rr + s_)
    return line2, line3, line4


def _h(name: str, fn: Any, strict: bool = False) -> OriginalCondition:
    return OriginalCondition(name=name, margin=fn, strict=strict)


H_CLF = _h("eq16: 2 eps u_s <= -c3 eps^2 + delta",
           lambda x, m: x["delta"] - _n(m, "c3") * x["eps"] ** 2 - 2 * x["eps"] * x["u_s"])
H_DELTA_NN = _h("delta >= 0", lambda x, m: x["delta"])
H_CHOICE = _h("choice |eps| >= sqrt(delta / c3)",
              lambda x, m: m.abs(x["eps"]) - m.sqrt(x["delta"] / _n(m, "c3")))
H_RHO_NN = _h("rho_hat >= 0 (eq25, rho_hat(0) = 0)", lambda x, m: x["rho_hat"])
H_T_NN = _h("t >= 0", lambda x, m: x["t"])
H_ETA_BOX = _h("Assumption 1: eta_bar - |eta| >= 0",
               lambda x, m: _n(m, "eta_bar") - m.abs(x["eta"]))
H_K_BOX = _h("Assumption 1: kappa_bar - |k| >= 0",
             lambda x, m: _n(m, "kappa_bar") - m.abs(x["k"]))
H_OUTSIDE = _h("outside Upsilon: |eps| > kappa",
               lambda x, m: m.abs(x["eps"]) - _n(m, "kappa"), strict=True)
H_ASSUMPTION1 = _h("Assumption 1: |gamma| <= eta_bar exp(kappa_bar t)",
                   lambda x, m: _n(m, "eta_bar") * m.exp(_n(m, "kappa_bar") * x["t"])
                   - m.abs(x["gamma"]))
H_T1 = _h("t1 step: |eps||gamma| - |eps| exp(rho_hat) <= 0",
          lambda x, m: m.abs(x["eps"]) * m.exp(x["rho_hat"]) - m.abs(x["eps"]) * m.abs(x["gamma"]))

# ---- polynomial hypotheses -------------------------------------------------------------------

Y_R = Hypothesis(name="r >= 0", poly=r, source="r = |eps|")
Y_GQ1 = Hypothesis(name="g - q >= 0", poly=g - q, source="q = sign(eps) gamma, |q| = g")
Y_GQ2 = Hypothesis(name="g + q >= 0", poly=g + q, source="q = sign(eps) gamma, |q| = g")
Y_S = Hypothesis(name="s > 0", poly=s, source="s = exp(-c t^2)", strict=True)
Y_S1 = Hypothesis(name="1 - s >= 0", poly=1 - s, source="s = exp(-c t^2), t >= 0")
Y_Z = Hypothesis(name="z - 1 >= 0", poly=z - 1, source="z = exp(rho_hat), rho_hat >= 0 (eq25)")
Y_CLF = Hypothesis(name="eq16 speed CLF", poly=delta - P["c3"] * r**2 - 2 * r * w,
                   source="eq16 with L_f V = 0, L_g V = 2 eps: 2 eps u_s <= -c3 eps^2 + delta")
Y_CHOICE = Hypothesis(name="choice |eps| >= sqrt(delta/c3)", poly=P["c3"] * r**2 - delta,
                      source="text before eq29; squared (both sides >= 0)")
Y_DELTA = Hypothesis(name="delta >= 0", poly=delta, source="sqrt(delta/c3) must be real")
Y_OUT = Hypothesis(name="outside Upsilon: r > kappa", poly=r - P["kappa"],
                   source="paragraph after eq29", strict=True)
Y_T1 = Hypothesis(name="t1 step: r z - r g >= 0", poly=r * z - r * g,
                  source="paragraph after eq29 (assumed here)")

VDOT_NUM = (r + s) * (2 * r * w + 2 * r * q) - 2 * r**2 * z  # (r + s) * Vdot, eq27

_SIGN_TRICK = ("eps = sign(eps) r with r = |eps|, and w = sign(eps) u_s, q = sign(eps) gamma "
               "(a bijection for fixed sign; at eps = 0 take sign = +1): eps u_s = r w, "
               "eps gamma = r q, eps gamma_hat = r^2 z / (r + s) exactly, and |q| = g gives "
               "-g <= q <= g (the equality |q| = g is relaxed to the two inequalities, which "
               "only enlarges the set). s = exp(-c t^2) > 0 and z = exp(rho_hat) >= 1 are "
               "treated as free variables in (0, 1] and [1, inf): their link to t and rho_hat "
               "is forgotten (a relaxation). ")


def _claims() -> tuple[Claim, ...]:
    c3, kb, c_, eta_bar = P["c3"], P["kappa_bar"], P["c"], P["eta_bar"]
    params = tuple(sorted(P.items()))
    V_SPEED = (
        Variable(name="v", meaning="speed v_i (m/s), eq1", domain="real"),
        Variable(name="vd", meaning="desired speed v_d (m/s)", domain="real"),
        Variable(name="vdot", meaning="dv_i/dt (m/s^2)", domain="real"),
    )
    V_EQ27 = (
        Variable(name="eps", meaning="speed error (m/s)", domain="real"),
        Variable(name="u_s", meaning="nominal input (m/s^2)", domain="real"),
        Variable(name="gh", meaning="gamma_hat, eq24 (m/s^2)", domain="real"),
        Variable(name="gm", meaning="gamma, eq5 (m/s^2)", domain="real"),
    )
    big = ("Multiplied through by r + s, which is > 0 on the original domain because "
           "s = exp(-c t^2) > 0 (so no sign flip and no division by zero).")
    lyap = (v - vd) ** 2
    lie_f = lyap.diff("v") * 0  # eq1: the speed row of f is 0
    lie_g = lyap.diff("v") * 1  # eq1: the speed row of g is [1, 0]; u_s on the speed channel
    u_applied = u_s - gh  # eq23
    line2 = (r + s) * (-c3 * r**2 + delta + 2 * r * g) - 2 * r**2 * z
    line3 = (r + s) * (2 * r * g) - 2 * r**2 * z
    line4 = 2 * r * (r * g + s * g - r * z)
    return (
        Claim(
            name="eq27_chain_rule", equation="eq27, 1st line",
            statement="V = (v - v_d)^2 gives dV/dt = 2 (v - v_d) dv/dt",
            variables=V_SPEED, relation="==",
            target=lyap.diff("v") * vdot - 2 * (v - vd) * vdot,
            sides=(lyap.diff("v") * vdot, 2 * (v - vd) * vdot),
            polynomialization="V is a polynomial in v; along an absolutely continuous v(t) the "
                              "chain rule gives dV/dt = (dV/dv) dv/dt; dV/dv is checked by exact "
                              "formal differentiation.",
            parameters=params,
        ),
        Claim(
            name="eq27_substitution", equation="eq27, 2nd-3rd lines (eq5, eq23)",
            statement="2 eps dv/dt = 2 eps u_bar = 2 eps (u_s - gamma_hat + gamma)",
            variables=V_EQ27, relation="==",
            target=2 * eps * (u_applied + gm) - 2 * eps * (u_s - gh + gm),
            sides=(2 * eps * (u_applied + gm), 2 * eps * (u_s - gh + gm)),
            polynomialization="eq5 dv/dt = u + gamma and eq23 u = u_s - gamma_hat substituted "
                              "as polynomial definitions; exact expansion.",
            parameters=params,
        ),
        Claim(
            name="eq29_expansion", equation="eq29, 1st line",
            statement="2 eps (u_s - gamma_hat + gamma) = 2 eps u_s - 2 eps gamma_hat + 2 eps gamma",
            variables=V_EQ27, relation="==",
            target=2 * eps * (u_s - gh + gm) - (2 * eps * u_s - 2 * eps * gh + 2 * eps * gm),
            sides=(2 * eps * (u_s - gh + gm), 2 * eps * u_s - 2 * eps * gh + 2 * eps * gm),
            polynomialization="distributivity; exact expansion.", parameters=params,
        ),
        Claim(
            name="eq16_speed_clf", equation="eq16 with V = eps^2 (text after eq27)",
            statement="L_f V = 0 and L_g V = 2 eps in eq16 give 2 eps u_s <= -c3 eps^2 + delta",
            variables=(*V_SPEED[:2], Variable(name="u_s", meaning="nominal input", domain="real"),
                       V_D),
            hypotheses=(Hypothesis(name="eq16 longitudinal row",
                                   poly=delta - (lie_f + lie_g * u_s + c3 * lyap),
                                   source="eq16 with eq1's f and g"),),
            target=-c3 * (v - vd) ** 2 + delta - 2 * (v - vd) * u_s,
            polynomialization="L_f V and L_g V computed by exact formal differentiation of "
                              "V = (v - v_d)^2 against eq1's speed row (f_v = 0, g_v = [1, 0]); "
                              "no relaxation.",
            parameters=params,
        ),
        Claim(
            name="eq29_compensator_and_attack", equation="eq29, 1st inequality",
            statement="2 eps u_s - 2 eps gamma_hat + 2 eps gamma <= -c3 eps^2 + delta "
                      "- 2 |eps|^2 exp(rho_hat) / (|eps| + exp(-c t^2)) + 2 |eps| |gamma|",
            variables=(V_R, V_W, V_Q, V_G, V_S, V_Z, V_D),
            hypotheses=(Y_R, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z, Y_CLF),
            target=line2 - VDOT_NUM,
            polynomialization=_SIGN_TRICK + big,
            parameters=params,
            original_variables=(O_EPS, O_US, O_DELTA, O_GAMMA, O_RHO, O_T),
            original_hypotheses=(H_CLF, H_RHO_NN, H_T_NN),
            original_target=_h("line2 - Vdot >= 0",
                               lambda x, m: _eq29_lines(x, m)[0] - vdot_original(x, m)),
        ),
        Claim(
            name="eq29_drop_clf_terms", equation="eq29, 2nd inequality",
            statement="with |eps| >= sqrt(delta/c3), dropping -c3 eps^2 + delta is an upper bound",
            variables=(V_R, V_G, V_S, V_Z, V_D),
            hypotheses=(Y_R, Y_S, Y_S1, Y_Z, Y_DELTA, Y_CHOICE),
            target=line3 - line2,
            polynomialization="r = |eps|, g = |gamma|, s, z as above. The choice "
                              "|eps| >= sqrt(delta/c3) with delta >= 0 is equivalent to "
                              "c3 r^2 - delta >= 0 (both sides >= 0, squaring is monotone). "
                              + big,
            parameters=params,
            original_variables=(O_EPS, O_DELTA, O_GAMMA, O_RHO, O_T),
            original_hypotheses=(H_DELTA_NN, H_CHOICE, H_RHO_NN, H_T_NN),
            original_target=_h("line3 - line2 >= 0",
                               lambda x, m: _eq29_lines(x, m)[1] - _eq29_lines(x, m)[0]),
            note="Holds, but only on {|eps| >= sqrt(delta/c3)}: the slack delta(t) of the QP "
                 "enters the ultimate bound. The proof never bounds delta; the speed-only QP "
                 "gives delta = c3 eps^2 / (1 + 4 p eps^2) <= c3 / (4 p), but active CBF rows "
                 "can force larger slacks.",
        ),
        Claim(
            name="eq29_common_fraction", equation="eq29, 3rd inequality",
            statement="2|eps||gamma| - 2|eps|^2 e^rho/(|eps|+s) <= "
                      "2|eps| (|eps||gamma| + s|gamma| - |eps| e^rho)/(|eps|+s)",
            variables=(V_R, V_G, V_S, V_Z), relation="==",
            target=line3 - line4, sides=(line3, line4),
            polynomialization="both sides multiplied by r + s > 0 (s = exp(-c t^2) > 0); the "
                              "paper's <= is in fact an equality, checked by exact expansion.",
            parameters=params,
        ),
        Claim(
            name="eq25_integral_solution", equation="paragraph after eq29 (eq25)",
            statement="exp(rho_hat(t)) = exp(rho_hat(0)) exp(alpha int_0^t |eps|), rho_hat(0)=0",
            trajectory=True, condition="rho_hat_integral", parameters=params,
            note="True for the exact solution of eq25 (fundamental theorem of calculus). It is a "
                 "property of how the simulator integrates rho_hat (held eps, step size), so the "
                 "audit checks it along runs.",
        ),
        Claim(
            name="attack_term_vanishes", equation="paragraph after eq29 (Assumption 1)",
            statement="lim_{t->inf} exp(-c t^2) |gamma(t)| = 0",
            variables=(V_T, V_K),
            hypotheses=(Hypothesis(name="t >= 0", poly=t, source="time"),
                        Hypothesis(name="kappa_bar - k >= 0", poly=kb - k, source="Assumption 1"),
                        Hypothesis(name="kappa_bar + k >= 0", poly=kb + k,
                                   source="Assumption 1")),
            target=(kb**2 / c_ - c_ / 2 * t**2) - (-c_ * t**2 + k * t),
            polynomialization="log space: log(exp(-c t^2)|gamma|) = -c t^2 + log|eta(t)| "
                              "+ k t with |eta| <= eta_bar, |k| <= kappa_bar (Assumption 1). The "
                              "claim -c t^2 + k t <= kappa_bar^2/c - c t^2/2 is equivalent (exp "
                              "is increasing) to exp(-c t^2)|gamma| <= eta_bar "
                              "exp(kappa_bar^2/c) exp(-c t^2/2), which tends to 0. No relaxation.",
            parameters=params,
            original_variables=(O_T, O_ETA, O_K),
            # eta and k within Assumption 1 are hypotheses, not only the search box: a point
            # refutation outside them (eta = 1000, or k = 50) refuted this true claim
            original_hypotheses=(H_T_NN, H_ETA_BOX, H_K_BOX),
            original_target=_h("envelope - exp(-c t^2)|eta| exp(k t) >= 0",
                               lambda x, m: _n(m, "eta_bar") * m.exp(m.num(kb**2 / c_))
                               * m.exp(-_n(m, "c") * x["t"] ** 2 / 2)
                               - m.exp(-_n(m, "c") * x["t"] ** 2) * m.abs(x["eta"])
                               * m.exp(x["k"] * x["t"])),
            note="True, but not enough: the term is > 0 at every finite t, so it cannot make "
                 "Vdot <= 0 (see vdot_nonpositive_outside_upsilon).",
        ),
        Claim(
            name="t1_dominance_pointwise", equation="paragraph after eq29",
            statement="outside Upsilon (|eps| > kappa): |eps||gamma| - |eps| exp(rho_hat) <= 0, "
                      "from what the proof knows at a time t (rho_hat >= 0, Assumption 1)",
            variables=(V_R, V_G, V_Z, V_E),
            hypotheses=(Y_OUT, Y_Z, Hypothesis(name="g >= 0", poly=g, source="g = |gamma|"),
                        Hypothesis(name="Assumption 1: eta_bar e - g >= 0",
                                   poly=eta_bar * e - g, source="Assumption 1, e = exp(kb t)"),
                        Hypothesis(name="e - 1 >= 0", poly=e - 1, source="t >= 0")),
            target=r * z - r * g,
            polynomialization="r = |eps|, g = |gamma|, z = exp(rho_hat), e = exp(kappa_bar t): "
                              "links to t and rho_hat forgotten (relaxation).",
            parameters=params,
            original_variables=(O_EPS, O_GAMMA, O_RHO, O_T),
            original_hypotheses=(H_OUTSIDE, H_RHO_NN, H_T_NN, H_ASSUMPTION1),
            original_target=_h("|eps| exp(rho_hat) - |eps||gamma| >= 0",
                               lambda x, m: m.abs(x["eps"]) * m.exp(x["rho_hat"])
                               - m.abs(x["eps"]) * m.abs(x["gamma"])),
            note="False pointwise: nothing at time t ties exp(rho_hat) to |gamma|. The paper "
                 "needs a trajectory argument (t1_dominance_exists).",
        ),
        Claim(
            name="t1_dominance_exists", equation="paragraph after eq29",
            statement="outside Upsilon there is t1 with |eps||gamma| - |eps| exp(rho_hat) <= 0 "
                      "for all t >= t1 (from eq25's integral solution and Assumption 1)",
            trajectory=True, condition="t1_dominance", refuter="pulse_train", parameters=params,
            note="Needs alpha int_0^t |eps| to outgrow kappa t + log eta. A trajectory that "
                 "spends most of each period inside Upsilon keeps rho_hat ~ alpha * (time "
                 "outside) * |eps| below kappa t, so no t1 exists. The audit checks the "
                 "condition along runs.",
        ),
        Claim(
            name="vdot_nonpositive_outside_upsilon", equation="paragraph after eq29",
            statement="outside Upsilon, for t >= t1 (t1 step holding), Vdot <= 0",
            variables=(V_R, V_W, V_Q, V_G, V_S, V_Z, V_D),
            hypotheses=(Y_R, Y_OUT, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z, Y_CLF, Y_DELTA, Y_CHOICE,
                        Y_T1),
            target=-VDOT_NUM,
            polynomialization=_SIGN_TRICK + big,
            parameters=params,
            original_variables=(O_EPS, O_US, O_DELTA, O_GAMMA, O_RHO, O_T),
            original_hypotheses=(H_CLF, H_DELTA_NN, H_CHOICE, H_OUTSIDE, H_T1, H_RHO_NN, H_T_NN,
                                 H_ASSUMPTION1),
            original_target=_h("-Vdot >= 0", lambda x, m: -vdot_original(x, m)),
            note="False: eq29's bound keeps + 2 |eps| exp(-c t^2) |gamma| / (|eps| + exp(-c t^2)) "
                 "> 0, and lim exp(-c t^2)|gamma| = 0 does not make it <= 0 at any finite t.",
        ),
        Claim(
            name="vdot_nonpositive_repaired", equation="repair of the paragraph after eq29",
            statement="outside Upsilon, if exp(rho_hat) >= |gamma| (1 + exp(-c t^2)/|eps|), "
                      "then Vdot <= 0",
            variables=(V_R, V_W, V_Q, V_G, V_S, V_Z, V_D),
            hypotheses=(Y_R, Y_OUT, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z, Y_CLF, Y_DELTA, Y_CHOICE,
                        Hypothesis(name="strong dominance: r z - g (r + s) >= 0",
                                   poly=r * z - g * (r + s),
                                   source="repair: multiplied by r > 0")),
            target=-VDOT_NUM,
            polynomialization=_SIGN_TRICK + big,
            parameters=params,
        ),
        Claim(
            name="vdot_decrease_repaired", equation="repair (for a UUB theorem)",
            statement="if delta <= delta_bar and exp(rho_hat) >= |gamma|(1 + exp(-c t^2)/|eps|), "
                      "then Vdot <= -(c3 eps^2 - delta_bar)",
            variables=(V_R, V_W, V_Q, V_G, V_S, V_Z, V_D),
            hypotheses=(Y_R, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z, Y_CLF,
                        Hypothesis(name="slack bound delta_bar - delta >= 0",
                                   poly=P["delta_bar"] - delta, source="repair"),
                        Hypothesis(name="strong dominance: r z - g (r + s) >= 0",
                                   poly=r * z - g * (r + s), source="repair")),
            target=-VDOT_NUM - (r + s) * (c3 * r**2 - P["delta_bar"]),
            polynomialization=_SIGN_TRICK + big,
            parameters=params,
            note="With this, Vdot <= -c3 eps^2 + delta_bar; if both hypotheses hold for "
                 "t >= t1 with t1 uniform in the initial state, Khalil's Thm 4.18 gives UUB "
                 "with bound sqrt(delta_bar / c3).",
        ),
        Claim(
            name="uub_conclusion", equation="last sentence of the proof (Definition 1)",
            statement="by LaSalle's invariance principle, eps_i(t) is UUB",
            trajectory=True, condition="uub", parameters=params,
            note="Does not follow: LaSalle needs an autonomous (or periodic) system, and this "
                 "one is time-varying (gamma(t), exp(-c t^2)); Vdot <= 0 (not < 0) outside "
                 "Upsilon for t >= t1 with a trajectory-dependent t1 bounds nothing uniformly "
                 "(Definition 1 needs t1 independent of t0 and a bound b fixed in advance), and "
                 "|eps| may grow without bound before t1. The audit checks UUB along runs.",
        ),
    )


def repaired_parameters() -> dict[str, Fraction]:
    """Exact parameters of Theorem 1''s envelope steps, from the repair's declared constants
    (:mod:`edsr.controllers.repaired`): ``margin`` m (exp(rho0) = (1 + m) eta_bar), ``bl`` the
    boundary layer eps_bl (m/s), ``h`` the integration step (s), ``rk4_bound`` the RK4
    stability bound on h exp(rho_hat) / eps_bl that H6 keeps, plus :data:`P`."""
    from edsr.controllers.repaired import BOUNDARY_LAYER_MPS, ENVELOPE_MARGIN, RK4_STEP_BOUND

    return {**P, "margin": _q(ENVELOPE_MARGIN), "bl": _q(BOUNDARY_LAYER_MPS),
            "h": _q(Scenario().sim.inner_dt_s), "rk4_bound": _q(RK4_STEP_BOUND)}


def _envelope_claims() -> tuple[Claim, ...]:
    """Theorem 1''s dominance and UUB steps for the envelope gain with a boundary layer
    (``compensator.rho_drift = kappa_bar``, ``compensator.boundary_layer = eps_bl >= 1``): with
    z = exp(rho_hat) >= (1 + m) eta_bar exp(kappa_bar t) >= (1 + m) |gamma| and
    gamma_hat = z e_c / (|e_c| + eps_bl), d/dt e_c^2 <= 0 wherever |e_c| >= eps_bl / m, so
    |e_c| <= eps_bl / m is forward invariant from e_c(t0) = 0 (continuous time)."""
    R = repaired_parameters()
    params = tuple(sorted(R.items()))
    m, bl, eta_bar = R["margin"], R["bl"], R["eta_bar"]
    x = var("x")[0]
    y_env = Hypothesis(name="envelope gain: z - (1 + m) eta_bar e >= 0",
                       poly=z - (1 + m) * eta_bar * e,
                       source="eq25 with rho_drift = kappa_bar: rho_hat(t) = ln((1 + m) eta_bar) "
                              "+ kappa_bar t + alpha int_0^t |e_c| >= ln((1 + m) eta_bar) + "
                              "kappa_bar t (audit: rho_hat_integral); exp is increasing")
    y_a1 = Hypothesis(name="Assumption 1: eta_bar e - g >= 0", poly=eta_bar * e - g,
                      source="Assumption 1, e = exp(kappa_bar t), |sin| <= 1")
    y_g = Hypothesis(name="g >= 0", poly=g, source="g = |gamma|")
    y_dom = Hypothesis(name="dominance: z - (1 + m) g >= 0", poly=z - (1 + m) * g,
                       source="claim repaired_envelope_dominance")
    y_layer = Hypothesis(name="outside the layer: m r - eps_bl >= 0", poly=m * r - bl,
                         source="|e_c| >= eps_bl / m")
    V_ZE = Variable(name="z", meaning="exp(rho_hat), the envelope gain", domain="z >= 0")
    V_RC = Variable(name="r", meaning="|e_c| = |v - v_ref| (m/s)", domain="r >= 0")
    V_QC = Variable(name="q", meaning="sign(e_c) gamma (m/s^2)", domain="-g <= q <= g")
    layer = ("eq24 with the boundary layer: gamma_hat = z e_c / (|e_c| + max(exp(-c t^2), "
             "eps_bl)) and eps_bl >= 1 >= exp(-c t^2), so the denominator is |e_c| + eps_bl "
             "exactly; multiplied through by |e_c| + eps_bl > 0. " + _SIGN_TRICK)
    v_x = (Variable(name="x", meaning="h exp(rho_hat) / eps_bl", domain="x >= 0"),)
    y_x = (Hypothesis(name="x >= 0", poly=x, source="h, exp(rho_hat), eps_bl > 0"),
           Hypothesis(name="rk4_bound - x >= 0", poly=R["rk4_bound"] - x,
                      source="H6: the horizon keeps h exp(rho_hat) / eps_bl here"))
    # RK4's amplification on y' = -lambda y, x = h lambda
    rk4 = 1 - x + F(1, 2) * x**2 - F(1, 6) * x**3 + F(1, 24) * x**4
    return (
        Claim(
            name="repaired_envelope_dominance", equation="Theorem 1' (envelope gain)",
            statement="with rho_hat' = alpha |e_c| + kappa_bar and exp(rho_hat(0)) = (1 + m) "
                      "eta_bar: exp(rho_hat(t)) >= (1 + m) |gamma(t)| for every t >= 0 and every "
                      "attack of Assumption 1, whatever its onset",
            variables=(V_G, V_E, V_ZE), hypotheses=(y_g, y_a1, y_env),
            target=z - (1 + m) * g,
            polynomialization="z = exp(rho_hat), e = exp(kappa_bar t), g = |gamma|: their "
                              "links to t forgotten (relaxation).",
            parameters=params,
            note="This is what F14 lacked: eq25 alone adapts only after |e_c| has grown, so a "
                 "late onset at eta_bar exp(kappa_bar t_on) meets a gain still at exp(rho0).",
        ),
        Claim(
            name="repaired_layer_vdot_nonpositive", equation="Theorem 1' (boundary layer)",
            statement="if exp(rho_hat) >= (1 + m)|gamma| and |e_c| >= eps_bl / m, then "
                      "d/dt e_c^2 = 2 e_c (gamma - gamma_hat) <= 0 (eq24 with the layer)",
            variables=(V_RC, V_QC, V_G, V_ZE),
            hypotheses=(Y_R, Y_GQ1, Y_GQ2, y_g, y_dom, y_layer),
            target=2 * r**2 * z - 2 * r * q * (r + bl),
            polynomialization=layer, parameters=params,
            note="So |e_c| <= eps_bl / m is forward invariant, and e_c(t0) = 0 (v_ref(t0) = "
                 "v(t0)) puts the run in it from t0: the UUB bound holds with t_settle = 0 in "
                 "continuous time.",
        ),
        Claim(
            name="repaired_layer_strong_dominance", equation="Theorem 1' (boundary layer)",
            statement="if exp(rho_hat) >= (1 + m)|gamma| and |e_c| >= eps_bl / m, then "
                      "exp(rho_hat) >= |gamma| (1 + eps_bl / |e_c|) (strong dominance with the "
                      "layer; the audit's strong_dominance_A/B)",
            variables=(V_RC, V_G, V_ZE), hypotheses=(Y_R, y_g, y_dom, y_layer),
            target=r * z - g * (r + bl),
            polynomialization="multiplied by r = |e_c| > 0; z, g free (relaxation).",
            parameters=params,
        ),
        Claim(
            name="repaired_rk4_layer_stable", equation="Theorem 1' (H6, sampled data)",
            statement="RK4 on e' = -lambda e (the layer's linear part, lambda = exp(rho_hat) / "
                      "eps_bl) does not amplify: |R(x)| <= 1 for x = h lambda in [0, rk4_bound]",
            variables=v_x, hypotheses=y_x,
            target=1 + rk4,
            polynomialization="R(x) = 1 - x + x^2/2 - x^3/6 + x^4/24 is RK4's amplification "
                              "factor on the linear test equation; 1 - R(x) >= 0 is the other "
                              "half (repaired_rk4_layer_monotone).",
            parameters=params,
            note="Linear analysis only: the law's slope z eps_bl / (|e_c| + eps_bl)^2 lies in "
                 "(0, z / eps_bl], and H6 keeps its largest value in the stable range.",
        ),
        Claim(
            name="repaired_rk4_layer_monotone", equation="Theorem 1' (H6, sampled data)",
            statement="RK4's amplification on e' = -lambda e satisfies R(x) <= 1 for x = "
                      "h lambda in [0, rk4_bound]: 1 - R(x) = x p(x) with p(x) = 1 - x/2 + "
                      "x^2/6 - x^3/24 >= 0 there",
            variables=v_x, hypotheses=y_x,
            target=1 - F(1, 2) * x + F(1, 6) * x**2 - F(1, 24) * x**3,
            polynomialization="as repaired_rk4_layer_stable; the factor x >= 0 of 1 - R(x) "
                              "divided out (exact: 1 - R(x) = x p(x)).", parameters=params,
        ),
    )


#: Heading bound theta_bar (rad) of ``repaired_backup_feasible``'s set (certified; the lane rows
#: alone stop being feasible near tan(theta_bar + s_theta) (v_min + s_v)/(v_min - s_v) =
#: phi_max, theta_bar ~ 0.59, which is not certified).
BACKUP_THETA_BAR = F(2, 5)
#: Cells of its certificate along b_lo, theta and v (verification.cells.build_cells).
CELL_GRID = (32, 16, 8)


def backup_v_lo(v_min: Fraction, s_v: Fraction, alpha: Fraction, u_max: Fraction) -> Fraction:
    """The lowest speed (m/s) of the certified set: v_min + max(0, s_v - u_max / alpha).

    The robust v_min row over R(t_k) asks u >= alpha (s_v - (v - v_min)); below this speed that
    is more than u_max, so the level-2 QP is infeasible there (with REPAIR's s_v = 1 m/s and
    alpha = 5: within 0.34 m/s of v_min). Not certified, and stated in the claim."""
    return v_min + max(F(0), s_v - u_max / alpha)


def backup_parameters(theta_bar: Fraction = BACKUP_THETA_BAR) -> dict[str, Fraction]:
    """Exact parameters of ``repaired_backup_feasible``: eq2's bounds, eq3's lane width, the
    CBF gain and the trigger's half-widths of R(t_k) in y, theta, v (the larger of A's and
    B's) of the repaired scenario (``Scenario()`` with :data:`edsr.controllers.repaired.REPAIR`).
    """
    from edsr.controllers.repaired import REPAIR

    sc = Scenario().with_overrides(REPAIR)
    cav, tr = sc.cav, sc.trigger
    half = [max(a, b) for a, b in zip(tr.s_A, tr.s_B, strict=True)]
    alpha, s_v, v_min, u_max = (_q(sc.cbf.alpha_gain), _q(half[3]), _q(cav.v_min),
                                _q(cav.u_max))
    return {"lane_width": _q(sc.road.lane_width_m), "alpha": alpha,
            "s_y": _q(half[1]), "s_theta": _q(half[2]), "s_v": s_v,
            "v_min": v_min, "v_max": _q(cav.v_max), "u_min": _q(cav.u_min),
            "u_max": u_max, "phi_min": _q(cav.phi_min), "phi_max": _q(cav.phi_max),
            "theta_bar": theta_bar, "v_lo": backup_v_lo(v_min, s_v, alpha, u_max)}


def cell_problem(claim: Claim) -> CellProblem:
    """The :class:`verification.cells.CellProblem` of a cell claim, from its parameters (what
    :func:`verification.checker.check_cell_certificate` re-checks it over)."""
    return CellProblem(**claim.params)


def backup_claim(params: Mapping[str, Fraction] | None = None) -> Claim:
    """``repaired_backup_feasible`` with ``params`` (default :func:`backup_parameters`)."""
    p = backup_parameters() if params is None else params
    return Claim(
        name="repaired_backup_feasible", equation="Theorem 1' (qp.on_infeasible = backup)",
        statement="for every state of a CAV with its eq3 lane barriers >= 0, v in [v_lo, "
                  "v_max] (v_lo = v_min + max(0, s_v - u_max/alpha): below it the robust v_min "
                  "row asks more than u_max, not certified) and "
                  "|theta| <= theta_bar, the hard rows of the backup QP's level 2 (the CAV's own "
                  "eq19 speed and lane rows over the trigger's box R(t_k)) admit an input "
                  "within eq2's bounds; its soft pair rows (slack t >= 0 unbounded) and CLF "
                  "rows (free slacks) never obstruct, and A's and B's own rows involve disjoint "
                  "inputs, so the level-2 QP is feasible",
        cells="backup_level2", parameters=tuple(sorted(p.items())),
        note="Cell by cell with exact intervals (verification.cells): the rows' c bounded "
             "below and L_g b enclosed over each cell widened by the trigger's box, and one "
             "rational input per cell. Only own rows: the pair rows (A-B, A-U, B-U and H's) "
             "have no such guarantee (F11, F12).")


def _repaired_claims() -> tuple[Claim, ...]:
    """Theorem 1' (``edsr_repaired``, docs/REPAIR.md): its proof steps, names ``repaired_*``.

    The repaired compensator feeds eq24-eq25 the error against a reference model,
    e_c = v - v_ref with v_ref' = u^s and v_ref(t0) = v(t0) (``compensator.error =
    "reference_model"``). The polynomial variables are those of Theorem 1's claims with eps
    replaced by e_c: r = |e_c|, q = sign(e_c) gamma, g = |gamma|, s = exp(-c t^2), z =
    exp(rho_hat) >= 1 (rho_hat(0) = ln eta_bar >= 0 in the repair).
    """
    params = tuple(sorted(P.items()))
    ec, xdot, fa0, mu = var("ec", "xdot", "fa0", "mu")
    vdot_c = (r + s) * 2 * r * q - 2 * r**2 * z  # (r + s) d/dt e_c^2, with e_c' = gamma - gh
    big = ("Multiplied through by r + s > 0 (s = exp(-c t^2) > 0). " + _SIGN_TRICK)
    V_EC = (Variable(name="ec", meaning="e_c = v - v_ref (m/s), the error eq24 is fed",
                     domain="real"),
            Variable(name="gh", meaning="gamma_hat, eq24 fed e_c (m/s^2)", domain="real"),
            Variable(name="gm", meaning="gamma, eq5 (m/s^2)", domain="real"))
    return (
        Claim(
            name="repaired_reference_error_dynamics", equation="Theorem 1' (reference model)",
            statement="with v' = u_s - gamma_hat + gamma (eq5, eq23) and v_ref' = u_s, "
                      "d/dt (v - v_ref) = gamma - gamma_hat: the QP's command cancels",
            variables=(Variable(name="u_s", meaning="QP input (m/s^2)", domain="real"),
                       *V_EC[1:]),
            relation="==",
            target=((u_s - gh + gm) - u_s) - (gm - gh),
            sides=((u_s - gh + gm) - u_s, gm - gh),
            polynomialization="eq5, eq23 and v_ref' = u_s substituted as definitions; exact "
                              "expansion.",
            parameters=params,
            note="This is what F1 lacks: with eps = v - v_d the error's rate contains u_s, so "
                 "eq24 opposes the QP's own braking.",
        ),
        Claim(
            name="repaired_estimator_match_t0", equation="Theorem 1' (eq13 at t0)",
            statement="with h(t0) = xdot_H(t0) - f_a(x_H(t0), 0) and f_a(x, h) = f_a(x, 0) + h "
                      "(eq14 is affine in h), e_dot(t0+) = 0, so eq18 holds at t0",
            variables=(Variable(name="xdot", meaning="xdot_H(t0), one component", domain="real"),
                       Variable(name="fa0", meaning="f_a(x_H(t0), 0), same component",
                                domain="real")),
            relation="==",
            target=xdot - (fa0 + (xdot - fa0)), sides=(xdot, fa0 + (xdot - fa0)),
            polynomialization="eq14 written as f_a(x, h) = f_a(x, 0) + h component by "
                              "component; exact expansion.",
            parameters=params,
        ),
        Claim(
            name="repaired_lyapunov_derivative", equation="Theorem 1' (V_c = e_c^2)",
            statement="V_c = e_c^2 gives dV_c/dt = 2 e_c (gamma - gamma_hat)",
            variables=V_EC, relation="==",
            target=(ec**2).diff("ec") * (gm - gh) - 2 * ec * (gm - gh),
            sides=((ec**2).diff("ec") * (gm - gh), 2 * ec * (gm - gh)),
            polynomialization="chain rule with e_c' = gamma - gamma_hat "
                              "(repaired_reference_error_dynamics); exact differentiation.",
            parameters=params,
        ),
        Claim(
            name="repaired_vdot_bound", equation="Theorem 1' (eq29 without the CLF terms)",
            statement="2 e_c gamma - 2 e_c gamma_hat <= "
                      "2 |e_c| (|e_c||gamma| + s|gamma| - |e_c| exp(rho_hat)) / (|e_c| + s)",
            variables=(V_R, V_Q, V_G, V_S, V_Z),
            hypotheses=(Y_R, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z),
            target=2 * r * (r * g + s * g - r * z) - vdot_c,
            polynomialization=big, parameters=params,
        ),
        Claim(
            name="repaired_vdot_nonpositive", equation="Theorem 1' (strong dominance)",
            statement="if exp(rho_hat) >= |gamma| (1 + exp(-c t^2)/|e_c|), then dV_c/dt <= 0",
            variables=(V_R, V_Q, V_G, V_S, V_Z),
            hypotheses=(Y_R, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z,
                        Hypothesis(name="strong dominance: r z - g (r + s) >= 0",
                                   poly=r * z - g * (r + s), source="Theorem 1' hypothesis, "
                                   "multiplied by r > 0")),
            target=-vdot_c, polynomialization=big, parameters=params,
        ),
        Claim(
            name="repaired_vdot_decrease", equation="Theorem 1' (strict decrease)",
            statement="if exp(rho_hat) >= (|gamma| + mu |e_c|)(1 + exp(-c t^2)/|e_c|) with "
                      "mu >= 0, then dV_c/dt <= -2 mu e_c^2",
            variables=(V_R, V_Q, V_G, V_S, V_Z,
                       Variable(name="mu", meaning="dominance margin (1/s)", domain="mu >= 0")),
            hypotheses=(Y_R, Y_GQ1, Y_GQ2, Y_S, Y_S1, Y_Z,
                        Hypothesis(name="mu >= 0", poly=mu, source="margin"),
                        Hypothesis(name="margin dominance: r z - (g + mu r)(r + s) >= 0",
                                   poly=r * z - (g + mu * r) * (r + s),
                                   source="Theorem 1' hypothesis, multiplied by r > 0")),
            target=-vdot_c - 2 * mu * r**2 * (r + s), polynomialization=big, parameters=params,
            note="With it V_c decreases at rate 2 mu V_c wherever the margin holds; the audit "
                 "checks the mu = 0 form (strong dominance) along runs.",
        ),
        *_envelope_claims(),
        backup_claim(),
        Claim(
            name="repaired_strong_dominance", equation="Theorem 1' (closed-loop hypothesis)",
            statement="for t >= t_settle and |e_c| > radius, exp(rho_hat) >= "
                      "|gamma| (1 + exp(-c t^2) / |e_c|)",
            trajectory=True, condition="strong_dominance", parameters=params,
            note="With the paper's eq25 a property of the adaptive law in closed loop, not "
                 "provable pointwise (t1_dominance_pointwise): checked along runs, on e_c. With "
                 "the envelope gain and the boundary layer (the repair) its layer form is "
                 "proved pointwise (repaired_layer_strong_dominance); the audit still checks it "
                 "along runs.",
        ),
        Claim(
            name="repaired_uub_conclusion", equation="Theorem 1' (conclusion)",
            statement="e_c = v - v_ref is ultimately bounded by B after t_settle "
                      "(edsr.properties.uub_bound): with the envelope gain and eq24's boundary "
                      "layer (the repair), B = eps_bl / m and t_settle = 0",
            trajectory=True, condition="uub", parameters=params,
            note="In continuous time it follows from repaired_envelope_dominance and "
                 "repaired_layer_vdot_nonpositive (the interval |e_c| <= eps_bl/m is forward "
                 "invariant and e_c(t0) = 0); the run is RK4 with step h, which tracks only "
                 "while h exp(rho_hat)/eps_bl stays in RK4's stable range (H6, "
                 "repaired_rk4_layer_stable), so the audit checks the bound along runs. Without "
                 "the envelope (the paper's eq25) it needs repaired_strong_dominance along the "
                 "run. v - v_d is not claimed (a CBF may hold B below v_d).",
        ),
    )


#: Every claim of the proof of Theorem 1, in the order of the proof, then Theorem 1'
#: (``edsr_repaired``; names ``repaired_*``).
CLAIMS: tuple[Claim, ...] = _claims() + _repaired_claims()


def claim_named(name: str) -> Claim:
    """The claim called ``name``; raises :class:`edsr.errors.UnknownName` with the choices."""
    for c in CLAIMS:
        if c.name == name:
            return c
    raise UnknownName(f"unknown claim {name!r}; claims are: {', '.join(c.name for c in CLAIMS)}")
