"""Every polynomial claim's polynomial form against the paper's own expressions.

A certificate proves the claim's polynomials; if they mistranslate the paper, an exact
certificate certifies the wrong statement. So for EVERY pointwise claim this file writes the
paper's expressions again, independently of verification/claims.py (eq5, eq14, eq16, eq22-eq25,
eq27, eq29, Assumption 1, Theorem 1' of docs/REPAIR.md), as functions of the ORIGINAL variables
(eps, u_s, delta, gamma, rho_hat, t, ...), and a map phi from the original variables to the
polynomial ones (r = |eps|, q = sign(eps) gamma, s = exp(-c t^2), z = exp(rho_hat), ...). At the
corners (and zeros) of a box of the original domain and at seeded random rational points,
evaluated with 50-digit decimals:

- target(phi(x)) == M(x) * paper_target(x), M(x) >= 0 the claim's stated multiplier (r + s ...);
- each polynomial hypothesis either equals M_h(x) * a paper hypothesis at phi(x), or (a fact of
  the map: r >= 0, g - q >= 0, s <= 1, z >= 1, ...) is >= 0 at every point of the box;
- identities (relation '==', target the zero polynomial): each of Claim.sides, separately,
  equals M(x) times the paper's side (a target of 0 compared with a paper difference of 0 would
  catch nothing);
- a claim's own original_target / original_hypotheses (what refutations are re-checked in)
  equal the paper expressions written here.

A point where a paper expression cannot be evaluated (|eps| = 0 under a division) is skipped
for that check only.
"""

from __future__ import annotations

import dataclasses
import decimal
import itertools
import math
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from decimal import Decimal
from fractions import Fraction

import pytest

from verification.claims import CLAIMS, P, claim_named, repaired_parameters
from verification.poly import Poly, var
from verification.precision import decimal_backend, decimal_context
from verification.spec import Claim, Hypothesis

F = Fraction
DIGITS = 50
CTX = decimal_context(DIGITS)
D = decimal_backend(DIGITS)
#: agreement tolerance, relative to 1 + the size of the values compared
TOL = Decimal(10) ** -35
RANDOM_POINTS = 150
REP = repaired_parameters()

X = Mapping[str, Decimal]
Fn = Callable[[X], Decimal]
_ONE: Fn = lambda x: Decimal(1)  # noqa: E731


def _d(q: Fraction | int) -> Decimal:
    return D.num(q)


def _peval(poly: Poly, pt: Mapping[str, Decimal]) -> Decimal:
    """Decimal value of a polynomial (not Poly.evaluate: exp values are not rationals)."""
    total = Decimal(0)
    for mono, c in poly.terms:
        term = _d(c)
        for v, e in mono:
            term *= pt[v] ** e
        total += term
    return total


# ---- the paper's expressions, written from the paper (not imported from claims.py) -----------

def _c(name: str) -> Decimal:
    return _d(REP[name])


def _sign(x: Decimal) -> Decimal:   # sign(0) = +1, as the sign trick takes it
    return Decimal(1) if x >= 0 else Decimal(-1)


def s_of(x: X) -> Decimal:          # eq24: exp(-c t^2)
    return D.exp(-_c("c") * x["t"] * x["t"])


def gamma_hat(err: Decimal, x: X) -> Decimal:   # eq24 fed the error err
    return err / (abs(err) + s_of(x)) * D.exp(x["rho_hat"])


def vdot(x: X) -> Decimal:          # eq27 3rd line = eq29 1st line
    e = x["eps"]
    return 2 * e * x["u_s"] - 2 * e * gamma_hat(e, x) + 2 * e * x["gamma"]


def eq29_line2(x: X) -> Decimal:
    a, gm, s = abs(x["eps"]), abs(x["gamma"]), s_of(x)
    return (-_c("c3") * x["eps"] ** 2 + x["delta"] - 2 * a * a / (a + s) * D.exp(x["rho_hat"])
            + 2 * a * gm)


def eq29_line3(x: X) -> Decimal:
    a, gm, s = abs(x["eps"]), abs(x["gamma"]), s_of(x)
    return 2 * a * gm - 2 * a * a / (a + s) * D.exp(x["rho_hat"])


def eq29_line4(x: X) -> Decimal:
    a, gm, s = abs(x["eps"]), abs(x["gamma"]), s_of(x)
    return 2 * (a * ((a * gm + s * gm - a * D.exp(x["rho_hat"])) / (a + s)))


def clf_margin(x: X) -> Decimal:    # text after eq27: 2 eps u_s <= -c3 eps^2 + delta
    return -_c("c3") * x["eps"] ** 2 + x["delta"] - 2 * x["eps"] * x["u_s"]


def choice_margin(x: X) -> Decimal:   # text before eq29: |eps| >= sqrt(delta / c3)
    return abs(x["eps"]) - D.sqrt(x["delta"] / _c("c3"))


def choice_mult(x: X) -> Decimal:     # c3 r^2 - delta = c3 (r + sqrt(delta/c3)) (r - sqrt(..))
    return _c("c3") * (abs(x["eps"]) + D.sqrt(x["delta"] / _c("c3")))


def assumption1(x: X) -> Decimal:   # |gamma| = |eta| exp(k t) <= eta_bar exp(kappa_bar t)
    return _c("eta_bar") * D.exp(_c("kappa_bar") * x["t"]) - abs(x["gamma"])


def outside(x: X) -> Decimal:       # outside Upsilon = {|eps| <= kappa}
    return abs(x["eps"]) - _c("kappa")


def t1_step(x: X) -> Decimal:       # |eps||gamma| - |eps| exp(rho_hat) <= 0
    return abs(x["eps"]) * D.exp(x["rho_hat"]) - abs(x["eps"]) * abs(x["gamma"])


def strong_dominance(err: str) -> Fn:   # exp(rho_hat) >= |gamma| (1 + exp(-c t^2) / |err|)
    return lambda x: D.exp(x["rho_hat"]) - abs(x["gamma"]) * (1 + s_of(x) / abs(x[err]))


def r_plus_s(err: str) -> Fn:
    return lambda x: abs(x[err]) + s_of(x)


def abs_of(err: str) -> Fn:
    return lambda x: abs(x[err])


def attack_bound(x: X) -> Decimal:   # the bound that tends to 0: eta_bar e^{kb^2/c} e^{-c t^2/2}
    return _c("eta_bar") * D.exp(_c("kappa_bar") ** 2 / _c("c")) * D.exp(
        -_c("c") * x["t"] ** 2 / 2)


def attack_term(x: X, eta: Decimal) -> Decimal:   # exp(-c t^2) |eta| exp(k t), Assumption 1
    return s_of(x) * abs(eta) * D.exp(x["k"] * x["t"])


def dvc_dt(x: X) -> Decimal:        # Theorem 1': d/dt e_c^2 = 2 e_c (gamma - gamma_hat(e_c))
    e = x["ec"]
    return 2 * e * (x["gamma"] - gamma_hat(e, x))


def layer_gamma_hat(x: X) -> Decimal:   # eq24 with the boundary layer max(exp(-c t^2), eps_bl)
    e = x["ec"]
    return D.exp(x["rho_hat"]) * e / (abs(e) + max(s_of(x), _c("bl")))


def rk4_factor(x: X) -> Decimal:    # one classic RK4 step of y' = -lam y from y = 1, step h
    h, lam, y = _c("h"), x["lam"], Decimal(1)
    k1 = -lam * y
    k2 = -lam * (y + h / 2 * k1)
    k3 = -lam * (y + h / 2 * k2)
    k4 = -lam * (y + h * k3)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def central_diff(f: Callable[[Decimal], Decimal]) -> Decimal:   # d/dtau f at 0
    h = Decimal(10) ** -6
    return (f(h) - f(-h)) / (2 * h)


def fa(x: X, hj: Decimal) -> Decimal:   # eq14, component x["comp"], with adaptive term hj
    th, v, comp = float(x["theta"]), x["vH"], int(x["comp"])
    row = [v * Decimal(math.cos(th)), v * Decimal(math.sin(th)), v / x["Lw"], Decimal(0)]
    return row[comp] + hj


#: the claims' original hypotheses (verification.claims H_*), by name, from the paper
PAPER_HYPS: dict[str, Fn] = {
    "eq16: 2 eps u_s <= -c3 eps^2 + delta": clf_margin,
    "delta >= 0": lambda x: x["delta"],
    "choice |eps| >= sqrt(delta / c3)": choice_margin,
    "rho_hat >= 0 (eq25, rho_hat(0) = 0)": lambda x: x["rho_hat"],
    "t >= 0": lambda x: x["t"],
    "Assumption 1: eta_bar - |eta| >= 0": lambda x: _c("eta_bar") - abs(x["eta"]),
    "Assumption 1: kappa_bar - |k| >= 0": lambda x: _c("kappa_bar") - abs(x["k"]),
    "outside Upsilon: |eps| > kappa": outside,
    "Assumption 1: |gamma| <= eta_bar exp(kappa_bar t)": assumption1,
    "t1 step: |eps||gamma| - |eps| exp(rho_hat) <= 0": t1_step,
}


# ---- maps from the original variables to the polynomial ones ---------------------------------

def phi_sign(err: str) -> Callable[[X], dict[str, Decimal]]:
    """The sign trick of claims._SIGN_TRICK on the error ``err`` (eps, or e_c)."""
    def phi(x: X) -> dict[str, Decimal]:
        e = x[err]
        sg = _sign(e)
        out = {"r": abs(e), "q": sg * x["gamma"], "g": abs(x["gamma"]), "s": s_of(x),
               "z": D.exp(x["rho_hat"])}
        if "u_s" in x:
            out["w"] = sg * x["u_s"]
        for k in ("delta", "mu"):
            if k in x:
                out[k] = x[k]
        return out
    return phi


def phi_identity(x: X) -> dict[str, Decimal]:
    return dict(x)


def phi_compensated(err: str) -> Callable[[X], dict[str, Decimal]]:
    """eps (or e_c), u_s, gh = eq24's gamma_hat, gm = gamma."""
    def phi(x: X) -> dict[str, Decimal]:
        out = {err: x[err], "gh": gamma_hat(x[err], x), "gm": x["gamma"]}
        if "u_s" in x:
            out["u_s"] = x["u_s"]
        return out
    return phi


@dataclass(frozen=True)
class Translation:
    """How one claim's polynomials read in the paper's expressions.

    box: the original variables' ranges; phi: original point -> polynomial point; target:
    (paper margin, multiplier M >= 0) with target(phi(x)) == M(x) * margin(x); sides: (paper
    lhs, paper rhs, M) for identities; hyps: polynomial hypothesis name -> (paper margin, M), or
    None for a fact of the map that holds on the whole box.
    """

    box: dict[str, tuple[Fraction, Fraction]]
    phi: Callable[[X], dict[str, Decimal]]
    target: tuple[Fn, Fn] | None = None
    sides: tuple[Fn, Fn, Fn] | None = None
    hyps: dict[str, tuple[Fn, Fn] | None] = field(default_factory=dict)
    #: paper form of the claim's original_target when it is not ``target``'s margin
    original_target: Fn | None = None


B_EPS = {"eps": (F(-10), F(10)), "u_s": (F(-10), F(10)), "delta": (F(0), F(20)),
         "gamma": (F(-20), F(20)), "rho_hat": (F(0), F(3)), "t": (F(0), F(4))}
B_EC = {"ec": (F(-10), F(10)), "gamma": (F(-20), F(20)), "rho_hat": (F(0), F(3)),
        "t": (F(0), F(4))}
MAP_FACTS = ("r >= 0", "g - q >= 0", "g + q >= 0", "s > 0", "1 - s >= 0", "z - 1 >= 0")
FACTS: dict[str, tuple[Fn, Fn] | None] = dict.fromkeys(MAP_FACTS)
CLF = {"eq16 speed CLF": (clf_margin, _ONE)}
CHOICE = {"delta >= 0": ((lambda x: x["delta"]), _ONE),
          "choice |eps| >= sqrt(delta/c3)": (choice_margin, choice_mult)}
OUT = {"outside Upsilon: r > kappa": (outside, _ONE)}
STRONG = {"strong dominance: r z - g (r + s) >= 0": (strong_dominance("eps"), abs_of("eps"))}


def _box(*keys: str) -> dict[str, tuple[Fraction, Fraction]]:
    return {k: B_EPS[k] for k in keys}


def _lyap_dt(x: X) -> Decimal:       # dV/dt along v(tau) = v + vdot tau, V = (v - v_d)^2
    return central_diff(lambda h: (x["v"] + x["vdot"] * h - x["vd"]) ** 2)


def _eq16_row(x: X) -> Decimal:
    """eq16's longitudinal row with V = (v - v_d)^2 and eq1: delta - (L_f V + L_g V u_s + c3 V);
    dV/dv by a central difference, f's speed row 0, g's speed row [1, 0]."""
    dvdv = central_diff(lambda h: (x["v"] + h - x["vd"]) ** 2)
    lie_f, lie_g = dvdv * 0, dvdv * 1
    return x["delta"] - (lie_f + lie_g * x["u_s"] + _c("c3") * (x["v"] - x["vd"]) ** 2)


def _ec_dt(x: X) -> Decimal:         # d/dtau e_c^2 along e_c' = gamma - gamma_hat(e_c)
    rate = x["gamma"] - gamma_hat(x["ec"], x)
    return central_diff(lambda h: (x["ec"] + rate * h) ** 2)


def _fa_h(x: X) -> Decimal:          # f_a(x_H(t0), h(t0)), h(t0) = xdot_H(t0) - f_a(x_H(t0), 0)
    return fa(x, x["xdot"] - fa(x, Decimal(0)))


V_BOX = {"v": (F(15), F(35)), "vd": (F(15), F(35))}
ENV_PHI = lambda x: {  # noqa: E731
    "g": abs(x["gamma"]), "e": D.exp(_c("kappa_bar") * x["t"]),
    # eq25 with rho_drift = kappa_bar from exp(rho_hat(0)) = (1 + m) eta_bar, I = int |e_c|
    "z": D.exp(D.log((1 + _c("margin")) * _c("eta_bar")) + _c("kappa_bar") * x["t"]
               + _c("alpha") * x["I"])}
LAYER = {"dominance: z - (1 + m) g >= 0":
         ((lambda x: D.exp(x["rho_hat"]) - (1 + _c("margin")) * abs(x["gamma"])), _ONE),
         "outside the layer: m r - eps_bl >= 0":
         ((lambda x: abs(x["ec"]) - _c("bl") / _c("margin")), (lambda x: _c("margin")))}
RK4_BOX = {"lam": (F(0), REP["rk4_bound"] / REP["h"])}
RK4_HYPS: dict[str, tuple[Fn, Fn] | None] = {
    "x >= 0": None,
    "rk4_bound - x >= 0": ((lambda x: _c("rk4_bound") - _c("h") * x["lam"]), _ONE)}

TRANSLATIONS: dict[str, Translation] = {
    "eq27_chain_rule": Translation(
        box=V_BOX | {"vdot": (F(-10), F(10))}, phi=phi_identity,
        sides=(_lyap_dt, lambda x: 2 * (x["v"] - x["vd"]) * x["vdot"], _ONE)),
    "eq27_substitution": Translation(
        box=_box("eps", "u_s", "gamma", "rho_hat", "t"), phi=phi_compensated("eps"),
        # 2 eps dv/dt with eq5 dv/dt = u + gamma and eq23 u = u_s - gamma_hat
        sides=(lambda x: 2 * x["eps"] * ((x["u_s"] - gamma_hat(x["eps"], x)) + x["gamma"]),
               lambda x: 2 * x["eps"] * (x["u_s"] - gamma_hat(x["eps"], x) + x["gamma"]),
               _ONE)),
    "eq29_expansion": Translation(
        box=_box("eps", "u_s", "gamma", "rho_hat", "t"), phi=phi_compensated("eps"),
        sides=(lambda x: 2 * x["eps"] * (x["u_s"] - gamma_hat(x["eps"], x) + x["gamma"]),
               vdot, _ONE)),
    "eq16_speed_clf": Translation(
        box=V_BOX | {"u_s": (F(-10), F(10)), "delta": (F(-5), F(20))}, phi=phi_identity,
        hyps={"eq16 longitudinal row": (_eq16_row, _ONE)},
        target=((lambda x: clf_margin({**x, "eps": x["v"] - x["vd"]})), _ONE)),
    "eq29_compensator_and_attack": Translation(
        box=B_EPS, phi=phi_sign("eps"), hyps=FACTS | CLF,
        target=((lambda x: eq29_line2(x) - vdot(x)), r_plus_s("eps"))),
    "eq29_drop_clf_terms": Translation(
        box=_box("eps", "delta", "gamma", "rho_hat", "t"), phi=phi_sign("eps"),
        hyps={k: None for k in ("r >= 0", "s > 0", "1 - s >= 0", "z - 1 >= 0")} | CHOICE,
        target=((lambda x: eq29_line3(x) - eq29_line2(x)), r_plus_s("eps"))),
    "eq29_common_fraction": Translation(
        box=_box("eps", "gamma", "rho_hat", "t"), phi=phi_sign("eps"),
        sides=(eq29_line3, eq29_line4, r_plus_s("eps"))),
    "attack_term_vanishes": Translation(
        box={"t": (F(0), F(4)), "k": (-REP["kappa_bar"], REP["kappa_bar"]),
             "eta": (-REP["eta_bar"], REP["eta_bar"])},
        phi=lambda x: {"t": x["t"], "k": x["k"]},
        hyps={"t >= 0": ((lambda x: x["t"]), _ONE),
              "kappa_bar - k >= 0": ((lambda x: _c("kappa_bar") - x["k"]), _ONE),
              "kappa_bar + k >= 0": ((lambda x: _c("kappa_bar") + x["k"]), _ONE)},
        # log space at the worst |eta| = eta_bar: log(bound) - log(exp(-c t^2) eta_bar e^{kt})
        target=((lambda x: D.log(attack_bound(x)) - D.log(attack_term(x, _c("eta_bar")))),
                _ONE),
        original_target=lambda x: attack_bound(x) - attack_term(x, x["eta"])),
    "t1_dominance_pointwise": Translation(
        box=_box("eps", "gamma", "rho_hat", "t"),
        phi=lambda x: {"r": abs(x["eps"]), "g": abs(x["gamma"]), "z": D.exp(x["rho_hat"]),
                       "e": D.exp(_c("kappa_bar") * x["t"])},
        hyps=OUT | {"z - 1 >= 0": None, "g >= 0": None, "e - 1 >= 0": None,
                    "Assumption 1: eta_bar e - g >= 0": (assumption1, _ONE)},
        target=(t1_step, _ONE)),
    "vdot_nonpositive_outside_upsilon": Translation(
        box=B_EPS, phi=phi_sign("eps"),
        hyps=FACTS | OUT | CLF | CHOICE | {"t1 step: r z - r g >= 0": (t1_step, _ONE)},
        target=((lambda x: -vdot(x)), r_plus_s("eps"))),
    "vdot_nonpositive_repaired": Translation(
        box=B_EPS, phi=phi_sign("eps"), hyps=FACTS | OUT | CLF | CHOICE | STRONG,
        target=((lambda x: -vdot(x)), r_plus_s("eps"))),
    "vdot_decrease_repaired": Translation(
        box=B_EPS, phi=phi_sign("eps"),
        hyps=FACTS | CLF | STRONG | {"slack bound delta_bar - delta >= 0": (
            (lambda x: _c("c3") / (4 * _c("p")) - x["delta"]), _ONE)},   # delta_bar = c3/(4p)
        # Vdot <= -(c3 eps^2 - delta_bar)
        target=((lambda x: -(_c("c3") * x["eps"] ** 2 - _c("c3") / (4 * _c("p"))) - vdot(x)),
                r_plus_s("eps"))),
    "repaired_reference_error_dynamics": Translation(
        box=B_EC | {"u_s": (F(-10), F(10))}, phi=phi_compensated("ec"),
        # d/dt (v - v_ref) with v' = u_s - gamma_hat + gamma (eq5, eq23), v_ref' = u_s
        sides=(lambda x: (x["u_s"] - gamma_hat(x["ec"], x) + x["gamma"]) - x["u_s"],
               lambda x: x["gamma"] - gamma_hat(x["ec"], x), _ONE)),
    "repaired_estimator_match_t0": Translation(
        box={"comp": (F(0), F(3)), "theta": (F(-1), F(1)), "vH": (F(0), F(35)),
             "Lw": (F(2), F(4)), "xdot": (F(-40), F(40))},
        phi=lambda x: {"xdot": x["xdot"], "fa0": fa(x, Decimal(0))},
        # e_dot(t0+) = xdot_H(t0) - f_a(x_H(t0), h(t0)): the sides are xdot_H and f_a(x, h)
        sides=((lambda x: x["xdot"]), _fa_h, _ONE)),
    "repaired_lyapunov_derivative": Translation(
        box=B_EC, phi=phi_compensated("ec"),
        sides=(_ec_dt, dvc_dt, _ONE)),
    "repaired_vdot_bound": Translation(
        box=B_EC, phi=phi_sign("ec"), hyps=dict(FACTS),
        target=((lambda x: 2 * abs(x["ec"]) * (abs(x["ec"]) * abs(x["gamma"]) + s_of(x)
                 * abs(x["gamma"]) - abs(x["ec"]) * D.exp(x["rho_hat"])) / (abs(x["ec"]) + s_of(x))
                 - (2 * x["ec"] * x["gamma"] - 2 * x["ec"] * gamma_hat(x["ec"], x))),
                r_plus_s("ec"))),
    "repaired_vdot_nonpositive": Translation(
        box=B_EC, phi=phi_sign("ec"),
        hyps=FACTS | {"strong dominance: r z - g (r + s) >= 0": (strong_dominance("ec"),
                                                                 abs_of("ec"))},
        target=((lambda x: -dvc_dt(x)), r_plus_s("ec"))),
    "repaired_vdot_decrease": Translation(
        box=B_EC | {"mu": (F(0), F(3))}, phi=phi_sign("ec"),
        hyps=FACTS | {"mu >= 0": ((lambda x: x["mu"]), _ONE),
                      "margin dominance: r z - (g + mu r)(r + s) >= 0": (
                          (lambda x: D.exp(x["rho_hat"]) - (abs(x["gamma"]) + x["mu"]
                           * abs(x["ec"])) * (1 + s_of(x) / abs(x["ec"]))), abs_of("ec"))},
        # dV_c/dt <= -2 mu e_c^2
        target=((lambda x: -2 * x["mu"] * x["ec"] ** 2 - dvc_dt(x)), r_plus_s("ec"))),
    "repaired_envelope_dominance": Translation(
        box={"t": (F(0), F(4)), "I": (F(0), F(5)), "gamma": (F(-40), F(40))}, phi=ENV_PHI,
        hyps={"g >= 0": None, "Assumption 1: eta_bar e - g >= 0": (assumption1, _ONE),
              "envelope gain: z - (1 + m) eta_bar e >= 0": None},
        target=((lambda x: ENV_PHI(x)["z"] - (1 + _c("margin")) * abs(x["gamma"])), _ONE)),
    "repaired_layer_vdot_nonpositive": Translation(
        box=B_EC, phi=phi_sign("ec"),
        hyps={"r >= 0": None, "g - q >= 0": None, "g + q >= 0": None, "g >= 0": None} | LAYER,
        # -(d/dt e_c^2) with gamma_hat of the layer, times |e_c| + max(exp(-c t^2), eps_bl)
        target=((lambda x: -2 * x["ec"] * (x["gamma"] - layer_gamma_hat(x))),
                (lambda x: abs(x["ec"]) + max(s_of(x), _c("bl"))))),
    "repaired_layer_strong_dominance": Translation(
        box=B_EC, phi=phi_sign("ec"), hyps={"r >= 0": None, "g >= 0": None} | LAYER,
        target=((lambda x: D.exp(x["rho_hat"]) - abs(x["gamma"]) * (1 + _c("bl")
                 / abs(x["ec"]))), abs_of("ec"))),
    "repaired_rk4_layer_stable": Translation(
        box=RK4_BOX, phi=lambda x: {"x": _c("h") * x["lam"]}, hyps=RK4_HYPS,
        target=((lambda x: 1 + rk4_factor(x)), _ONE)),                 # R >= -1
    "repaired_rk4_layer_monotone": Translation(
        box=RK4_BOX, phi=lambda x: {"x": _c("h") * x["lam"]}, hyps=RK4_HYPS,
        target=((lambda x: 1 - rk4_factor(x)), (lambda x: 1 / (_c("h") * x["lam"])))),  # R <= 1
}


def _points(box: Mapping[str, tuple[Fraction, Fraction]], seed: int) -> list[dict[str, Decimal]]:
    """Every corner of the box (with 0 as a third value where the box straddles it), then
    seeded random rational points."""
    names = sorted(box)
    levels = []
    for n in names:
        lo, hi = box[n]
        levels.append([lo, hi] + ([F(0)] if lo < 0 < hi else []))
    pts = [dict(zip(names, c, strict=True)) for c in itertools.product(*levels)]
    rng = random.Random(seed)
    for _ in range(RANDOM_POINTS):
        pts.append({n: box[n][0] + (box[n][1] - box[n][0]) * F(rng.randrange(10**6 + 1), 10**6)
                    for n in names})
    for p in pts:
        if "comp" in p:
            p["comp"] = F(math.floor(p["comp"] + F(1, 2)))
    return [{k: _d(v) for k, v in p.items()} for p in pts]


_UNDEFINED = (decimal.InvalidOperation, decimal.DivisionByZero, ZeroDivisionError)


def _agree(a: Decimal, b: Decimal) -> bool:
    return abs(a - b) <= TOL * (1 + abs(a) + abs(b))


def mismatches(claim: Claim, tr: Translation, seed: int = 0) -> tuple[list[str], int]:
    """Where ``claim``'s polynomials disagree with ``tr`` (first few messages) and how many
    (point, check) pairs were compared."""
    bad: list[str] = []
    compared = 0
    hyp_names = {h.name for h in claim.hypotheses}
    if hyp_names != set(tr.hyps):
        bad.append(f"hypotheses not translated: {sorted(hyp_names ^ set(tr.hyps))}")
    if claim.relation == "==":
        if tr.sides is None or claim.sides is None:
            bad.append("identity without sides (Claim.sides and Translation.sides)")
        elif not (claim.sides[0] - claim.sides[1] - claim.target).is_zero():
            bad.append(f"target is not sides[0] - sides[1]: {claim.target}")
    elif tr.target is None:
        bad.append("inequality without a target translation")

    def same(label: str, poly: Poly, y: Mapping[str, Decimal], fn: Fn, mult: Fn,
             x: X) -> None:
        nonlocal compared
        try:
            m, want = mult(x), fn(x)
        except _UNDEFINED:
            return
        if m < 0:
            bad.append(f"{label}: multiplier {m} < 0 at {dict(x)}")
        got, want = _peval(poly, y), m * want
        compared += 1
        if not _agree(got, want):
            bad.append(f"{label}: polynomial {got:.12e} != paper {want:.12e} at "
                       f"{ {k: float(v) for k, v in x.items()} }")

    with decimal.localcontext(CTX):
        for x in _points(tr.box, seed):
            if len(bad) > 5:
                break
            y = tr.phi(x)
            if tr.sides is not None and claim.sides is not None:
                lhs, rhs, mult = tr.sides
                same("lhs", claim.sides[0], y, lhs, mult, x)
                same("rhs", claim.sides[1], y, rhs, mult, x)
            if tr.target is not None:
                same("target", claim.target, y, tr.target[0], tr.target[1], x)
            for h in claim.hypotheses:
                spec = tr.hyps.get(h.name, "missing")
                if spec is None:     # a fact of the map: holds on the whole box
                    compared += 1
                    if _peval(h.poly, y) < -TOL:
                        bad.append(f"hypothesis {h.name!r} < 0 at {dict(x)}, where the map "
                                   "makes it hold")
                elif spec != "missing":
                    assert not isinstance(spec, str)
                    same(f"hypothesis {h.name!r}", h.poly, y, spec[0], spec[1], x)
            # what refutations are re-checked in: the claim's own original expressions
            if claim.original_target is not None:
                paper = tr.original_target or (tr.target[0] if tr.target else None)
                for label, margin, fn in (
                        [("original_target", claim.original_target.margin, paper)]
                        + [(f"original hypothesis {h.name!r}", h.margin, PAPER_HYPS.get(h.name))
                           for h in claim.original_hypotheses]):
                    if fn is None:
                        bad.append(f"{label}: no paper expression to compare with")
                        continue
                    try:
                        a, b = margin(x, D), fn(x)
                    except _UNDEFINED:
                        continue
                    compared += 1
                    if not _agree(a, b):
                        bad.append(f"{label}: claims.py {a:.12e} != paper {b:.12e} at {dict(x)}")
    return bad, compared


POLYNOMIAL = [c.name for c in CLAIMS if c.is_polynomial]


def test_every_pointwise_claim_has_a_translation():
    assert set(TRANSLATIONS) == set(POLYNOMIAL)
    # the others have no polynomial form: trajectory conditions (the audit) and cells
    assert all(c.trajectory or c.cells for c in CLAIMS if not c.is_polynomial)
    assert all(c.sides is not None for c in CLAIMS if c.relation == "==" and c.is_polynomial)


@pytest.mark.parametrize("name", POLYNOMIAL)
def test_polynomial_form_is_the_papers(name: str) -> None:
    bad, compared = mismatches(claim_named(name), TRANSLATIONS[name])
    assert not bad, "\n".join(bad)
    assert compared >= 200


# ---- negative controls: planted mistranslations are caught ------------------------------------

r, q, g, s, z, w, delta, k, t = var("r", "q", "g", "s", "z", "w", "delta", "k", "t")


def _replace_hyp(claim: Claim, name: str, poly: Poly) -> Claim:
    hyps = tuple(Hypothesis(name=h.name, poly=poly, source=h.source, strict=h.strict)
                 if h.name == name else h for h in claim.hypotheses)
    return dataclasses.replace(claim, hypotheses=hyps)


def _plants() -> list[tuple[str, Claim]]:
    c3, kb, c_ = P["c3"], P["kappa_bar"], P["c"]
    v, vd, u_s = var("v", "vd", "u_s")
    line3 = (r + s) * (2 * r * g) - 2 * r**2 * z
    line4 = 2 * r * (r * g + s * g - r * z)
    common = claim_named("eq29_common_fraction")
    return [
        # eq16: c3 doubled in the target
        ("eq16_c3", dataclasses.replace(
            claim_named("eq16_speed_clf"),
            target=-2 * c3 * (v - vd) ** 2 + delta - 2 * (v - vd) * u_s)),
        # the CLF hypothesis with + 2 r w for - 2 r w (a sign)
        ("clf_sign", _replace_hyp(claim_named("eq29_compensator_and_attack"), "eq16 speed CLF",
                                  delta - c3 * r**2 + 2 * r * w)),
        # the t1 step missing its factor r on one term
        ("t1_factor", _replace_hyp(claim_named("vdot_nonpositive_outside_upsilon"),
                                   "t1 step: r z - r g >= 0", r * z - g)),
        # both sides of eq29's common fraction shifted alike: still an identity (certified),
        # but not the paper's; only the sides can tell
        ("common_sides", dataclasses.replace(common, sides=(line3 + r * s, line4 + r * s),
                                             target=line3 - line4)),
        # RK4's x^2/6 as x^2/5
        ("rk4_coeff", dataclasses.replace(
            claim_named("repaired_rk4_layer_monotone"),
            target=1 - F(1, 2) * var("x")[0] + F(1, 5) * var("x")[0] ** 2
            - F(1, 24) * var("x")[0] ** 3)),
        # the log-space bound with kappa_bar^2/(2c) (also true, but not the stated bound)
        ("attack_bound", dataclasses.replace(
            claim_named("attack_term_vanishes"),
            target=(kb**2 / (2 * c_) - c_ / 2 * t**2) - (-c_ * t**2 + k * t))),
        # strong dominance with s for r + s
        ("dominance", _replace_hyp(claim_named("repaired_vdot_nonpositive"),
                                   "strong dominance: r z - g (r + s) >= 0", r * z - g * s)),
    ]


@pytest.mark.parametrize(("label", "planted"), _plants(), ids=[p[0] for p in _plants()])
def test_a_planted_mistranslation_is_caught(label: str, planted: Claim) -> None:
    bad, _ = mismatches(planted, TRANSLATIONS[planted.name])
    assert bad, f"{label}: a mistranslated polynomial passed"


def test_a_target_that_is_not_the_difference_of_the_sides_is_caught() -> None:
    claim = claim_named("eq29_expansion")
    bad, _ = mismatches(dataclasses.replace(claim, target=Poly()), TRANSLATIONS[claim.name])
    assert not bad      # the target expands to 0 = lhs - rhs: consistent
    bad, _ = mismatches(dataclasses.replace(claim, target=claim.target + Poly.var("eps")),
                        TRANSLATIONS[claim.name])
    assert any("not sides[0] - sides[1]" in b for b in bad)


def test_an_untranslated_hypothesis_is_caught() -> None:
    claim = claim_named("repaired_vdot_bound")
    extra = Hypothesis(name="extra", poly=r - 1, source="planted")
    bad, _ = mismatches(dataclasses.replace(claim, hypotheses=(*claim.hypotheses, extra)),
                        TRANSLATIONS[claim.name])
    assert any("not translated" in b for b in bad)
