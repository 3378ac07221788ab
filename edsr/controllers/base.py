"""The controller interface and registry: what the simulator asks a controller at each sample.

A controller has two parts, matching the paper's structure: ``on_sample`` runs at every
sampling instant t_k = k Ts and returns the input held until the next sample (EDSR: trigger,
HDV estimator and QP); ``compensation`` runs inside the plant integration and returns
gamma_hat and rho_hat' (EDSR: eq24, eq25; a controller without compensation returns zeros).

To plug in your own, write a class with these methods (no need to inherit) and register it:
``CONTROLLERS["mine"] = "mypackage.mymodule:MyController"`` or pass an instance to
:func:`edsr.simulator.simulate`. Such a controller runs on the readable reference kernel
(~300x slower than the compiled one; :func:`edsr.simulator.kernel_for` warns once); a
subclass of ``EdsrController`` or ``BaselineController`` that redefines none of the methods
the fast kernel compiles (:data:`edsr.simulator.COMPILED_MEMBERS`) runs on the fast kernel.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..errors import UnknownName
from ..plugins import load_object
from ..scenario import Scenario


@dataclass(frozen=True, slots=True, kw_only=True)
class Observation:
    """What the CAVs measure at t_k (all true values: the paper assumes perfect sensing)."""

    t: float
    k: int
    x: np.ndarray          # (4, 4) states of A, B, H, U
    xdot_h: np.ndarray     # (4,) HDV state derivative at t_k
    xbar_h: np.ndarray     # (4,) HDV estimate just before t_k (integrated by eq14)
    rho_hat: np.ndarray    # (2,) adaptive gains


@dataclass(frozen=True, slots=True, kw_only=True)
class Command:
    """Input held over one sample, and the HDV model to integrate over it."""

    u_s: np.ndarray        # (2,) nominal accelerations u_A^s, u_B^s (m/s^2)
    phi: np.ndarray        # (2,) steering angles (rad)
    xbar_h: np.ndarray     # (4,) HDV estimate at t_k+ (reset at an event)
    h: np.ndarray          # (4,) adaptive terms of eq14
    v_ref: np.ndarray | None = None  # (2,) reference-model speeds at t_k (compensator.error)


@dataclass(frozen=True, slots=True, kw_only=True)
class SampleRecord:
    """What happened at one sample: the trigger, the QP and its outcome."""

    triggered: bool
    reasons: tuple[str, ...] = ()
    status: str = "held"
    solve_s: float = 0.0
    delta: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    e: np.ndarray = field(default_factory=lambda: np.zeros(4))
    e_dot: np.ndarray = field(default_factory=lambda: np.zeros(4))
    min_margin: float = np.nan   # min over CBF rows of eq19's left side at the applied input
    stop: bool = False           # the controller asks to end the run (e.g. infeasible QP)
    backup: str = ""             # trajectory.BACKUP_LABELS: the backup level used, if any


class Controller(Protocol):
    """Anything the simulator can drive."""

    name: str

    def start(self, scenario: Scenario, x0: np.ndarray) -> Any:
        """Memory before t0."""
        ...

    def on_sample(self, obs: Observation, memory: Any) -> tuple[Command, Any, SampleRecord]:
        ...

    def compensation(self, t: float, eps_a: float, eps_b: float, rho_a: float,
                     rho_b: float) -> tuple[float, float, float, float]:
        """(gamma_hat_A, gamma_hat_B, rho_hat_A', rho_hat_B') at time t."""
        ...


#: Registered controllers: name -> "module:Class", loaded lazily.
CONTROLLERS: dict[str, str] = {
    "edsr": "edsr.controllers.event_qp:EdsrController",
    "baseline": "edsr.controllers.event_qp:BaselineController",
    "edsr_repaired": "edsr.controllers.repaired:EdsrRepairedController",
}


def declared_theorem(name: str) -> str | None:
    """The theorem the registered controller ``name`` declares (its class's ``theorem``
    attribute, e.g. ``"theorem1_prime"``), or None when it is not registered or declares none.
    Run files record it (``edsr.run`` key ``theorem``), so ``edsr audit`` checks a plug-in's
    run against the theorem of the process that made it."""
    if name not in CONTROLLERS:
        return None
    theorem = getattr(load_object(CONTROLLERS[name]), "theorem", None)
    return theorem if isinstance(theorem, str) else None


def make_controller(name: str, scenario: Scenario) -> Controller:
    """Instantiate the registered controller ``name`` for a scenario."""
    if name not in CONTROLLERS:
        raise UnknownName(
            f"unknown controller {name!r}; use one of {', '.join(CONTROLLERS)} "
            "(or register yours in edsr.controllers.CONTROLLERS)", field="--controller"
        )
    controller: Controller = load_object(CONTROLLERS[name])(scenario)
    return controller


def scenario_for(name: str, scenario: Scenario) -> Scenario:
    """The scenario the built-in controller ``name`` runs on: its ``adapt_scenario`` of
    ``scenario`` (``edsr_repaired``'s options, refusing a field it would override with
    InvalidScenario), else ``scenario``. Checks a campaign's or a gate case's scenarios before
    any run; a plug-in controller (or an unknown name) is left to the simulation."""
    path = CONTROLLERS.get(name, "")
    if not path.startswith("edsr."):
        return scenario
    adapt = getattr(load_object(path), "adapt_scenario", None)
    return scenario if adapt is None else adapt(scenario)


def without_forced(controller: object, assignments: Iterable[str]) -> tuple[str, ...]:
    """``assignments`` less those of a field ``controller`` forces (a built-in name, or a
    controller class or factory; ``edsr_repaired``'s ``forced_fields``), which it would
    refuse: for code that applies one list of overrides to every controller (the property
    tests' ``qp.on_infeasible=hold``)."""
    if isinstance(controller, str):
        path = CONTROLLERS.get(controller, "")
        controller = load_object(path) if path.startswith("edsr.") else object
    forced = getattr(controller, "forced_fields", ())
    return tuple(a for a in assignments if a.split("=", 1)[0].strip() not in forced)
