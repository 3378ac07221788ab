"""The status and kind each claim is expected to get, pinned like the property findings.

``edsr certify`` exits 0 only when every claim gets exactly this. Change an entry only with a
reason in docs/AUDIT.md (a new certificate, a new counterexample, a corrected claim).
"""

from __future__ import annotations

from .status import Status

#: claim name -> (status, kind)
EXPECTED: dict[str, tuple[Status, str]] = {
    "eq27_chain_rule": (Status.VERIFIED, "identity"),
    "eq27_substitution": (Status.VERIFIED, "identity"),
    "eq29_expansion": (Status.VERIFIED, "identity"),
    "eq16_speed_clf": (Status.VERIFIED, "lp"),
    "eq29_compensator_and_attack": (Status.VERIFIED, "lp"),
    "eq29_drop_clf_terms": (Status.VERIFIED, "lp"),
    "eq29_common_fraction": (Status.VERIFIED, "identity"),
    "eq25_integral_solution": (Status.INCONCLUSIVE, "condition"),
    "attack_term_vanishes": (Status.VERIFIED, "sos"),
    "t1_dominance_pointwise": (Status.REFUTED, "refutation"),
    "t1_dominance_exists": (Status.REFUTED, "refutation"),
    "vdot_nonpositive_outside_upsilon": (Status.REFUTED, "refutation"),
    "vdot_nonpositive_repaired": (Status.VERIFIED, "lp"),
    "vdot_decrease_repaired": (Status.VERIFIED, "lp"),
    "uub_conclusion": (Status.INCONCLUSIVE, "condition"),
    # Theorem 1' (edsr_repaired, docs/REPAIR.md)
    "repaired_reference_error_dynamics": (Status.VERIFIED, "identity"),
    "repaired_estimator_match_t0": (Status.VERIFIED, "identity"),
    "repaired_lyapunov_derivative": (Status.VERIFIED, "identity"),
    "repaired_vdot_bound": (Status.VERIFIED, "lp"),
    "repaired_vdot_nonpositive": (Status.VERIFIED, "lp"),
    "repaired_vdot_decrease": (Status.VERIFIED, "lp"),
    "repaired_strong_dominance": (Status.INCONCLUSIVE, "condition"),
    "repaired_uub_conclusion": (Status.INCONCLUSIVE, "condition"),
    # Theorem 1' with the envelope gain and eq24's boundary layer (F13, F14)
    "repaired_envelope_dominance": (Status.VERIFIED, "lp"),
    "repaired_layer_vdot_nonpositive": (Status.VERIFIED, "lp"),
    "repaired_layer_strong_dominance": (Status.VERIFIED, "lp"),
    "repaired_rk4_layer_stable": (Status.VERIFIED, "sos"),
    "repaired_rk4_layer_monotone": (Status.VERIFIED, "lp"),
    # qp.on_infeasible = backup: level 2 (own rows) is feasible on the own-safe set
    "repaired_backup_feasible": (Status.VERIFIED, "cells"),
}
