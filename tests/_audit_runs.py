"""Scenarios the audit tests share: a short idealised run whose UUB conclusion holds only
vacuously (``inconclusive``), and a run on which Theorem 1's every hypothesis and both
conclusions hold with UUB actually checked (``consistent``, the audit's positive control)."""

#: The idealised HDV, no attack, the clarabel backend (eq2's box is met): every hypothesis holds.
IDEAL = ("hdv.policy=constant", "hdv.disturbance_hold=zero", "estimator.heading_model=zero",
         "attack.kind=none", "qp.backend=clarabel")
#: 0.5 s, before t_settle: UUB is vacuous, the verdict ``inconclusive``.
SHORT = (*IDEAL, "sim.t_final_s=0.5")
#: Every vehicle at v_desired (30 m/s), H 50 m behind B, U 140 m ahead of B, 4 s without the
#: stop at completion: past t_settle, so UUB is checked and holds (``consistent``, for the
#: baseline and for edsr). With the paper's speeds B starts 5 m/s slow and UUB fails.
SETTLED = (*IDEAL, "sim.t_final_s=4.0", "sim.stop_on_completion=false",
           "vehicles.A=[50.0,4.0,0.0,30.0]", "vehicles.B=[20.0,0.0,0.0,30.0]",
           "vehicles.H=[-40.0,4.0,0.0,30.0]", "vehicles.U=[200.0,0.0,0.0,30.0]")
