"""Putinar SOS certificates: target - sum sigma_i g_i = sigma_0, Gram matrices as PSD variables.

Each sigma is ``m^T Q m`` over a monomial basis ``m``; coefficient matching gives linear
equations in the Gram entries. The SDP is solved by an installed cvxpy backend (``clarabel`` or
``scs``, see :data:`BACKENDS`), basis monomials whose Gram diagonal vanishes are pruned and the
SDP re-solved, and the answer is rounded to rationals and projected exactly onto the
coefficient equations (Peyrl-Parrilo), so the checker can test PSD exactly by LDL^T.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from edsr.warning_filters import CVXPY_INACCURATE, ignoring

from .certificates import SosBlock, SosCertificate
from .exact import project_affine, rationalize
from .poly import Monomial, Poly, mono_mul, monomials_up_to
from .spec import Claim

#: Backend name -> cvxpy solver name. Listed as strings; cvxpy is imported only when solving.
BACKENDS = {"clarabel": "CLARABEL", "scs": "SCS"}

#: cvxpy statuses mapped to found / infeasible / failed.
STATUS_MAP = {
    "optimal": "found",
    "optimal_inaccurate": "found",
    "infeasible": "infeasible",
    "infeasible_inaccurate": "infeasible",
    "unbounded": "failed",
    "unbounded_inaccurate": "failed",
    "user_limit": "failed",
    "solver_error": "failed",
}

#: Rounds of "drop basis monomials with a vanishing Gram diagonal, re-solve".
_PRUNE_ROUNDS = 3

_SOLVER_OPTS: dict[str, dict[str, object]] = {
    "clarabel": {},
    "scs": {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iters": 200_000},
}


@dataclass(frozen=True, slots=True, kw_only=True)
class SosResult:
    """Outcome of one SOS search: ``status`` is found, infeasible or failed."""

    status: str
    order: int
    backend: str
    certificate: SosCertificate | None
    solve_s: float
    message: str


def installed_backends() -> tuple[str, ...]:
    """The SOS backends whose cvxpy solver is installed, in preference order."""
    import cvxpy as cp

    have = set(cp.installed_solvers())
    return tuple(name for name, solver in BACKENDS.items() if solver in have)


def _bases(claim: Claim, order: int) -> list[tuple[int, tuple[Monomial, ...]]]:
    names = sorted(claim.target.variables().union(*(h.poly.variables()
                                                    for h in claim.hypotheses)))
    out = [(-1, monomials_up_to(names, order))]
    for i, h in enumerate(claim.hypotheses):
        d = order - math.ceil(h.poly.degree() / 2)
        if d >= 0:
            out.append((i, monomials_up_to(names, d)))
    return out


def _multiplier(claim: Claim, hyp: int) -> Poly:
    return Poly.const(1) if hyp < 0 else claim.hypotheses[hyp].poly


def _coefficient_rows(claim: Claim, blocks: list[tuple[int, tuple[Monomial, ...]]]
                      ) -> tuple[list[Monomial], list[list[tuple[int, int, int, Fraction]]]]:
    """For each monomial, the (block, a, b, coefficient) contributions of Gram entries Q[a, b]."""
    rows: dict[Monomial, list[tuple[int, int, int, Fraction]]] = {}
    for bi, (hyp, basis) in enumerate(blocks):
        mult = _multiplier(claim, hyp)
        for a, ma in enumerate(basis):
            for b, mb in enumerate(basis):
                mab = mono_mul(ma, mb)
                for mm, c in mult.terms:
                    rows.setdefault(mono_mul(mab, mm), []).append((bi, a, b, c))
    for m, _ in claim.target.terms:
        rows.setdefault(m, [])
    monos = sorted(rows)
    return monos, [rows[m] for m in monos]


def _solve_sdp(claim: Claim, blocks: list[tuple[int, tuple[Monomial, ...]]], backend: str,
               *, center: bool = False) -> tuple[str, list[np.ndarray] | None, str]:
    import cvxpy as cp
    import scipy.sparse as sp

    monos, rows = _coefficient_rows(claim, blocks)
    grams = [cp.Variable((len(basis), len(basis)), PSD=True) for _, basis in blocks]
    lhs = 0
    for bi, (_, basis) in enumerate(blocks):
        n = len(basis)
        ri, ci, vals = [], [], []
        for r_idx, contrib in enumerate(rows):
            for bj, a, b, c in contrib:
                if bj == bi:
                    ri.append(r_idx)
                    ci.append(b * n + a)  # column-major vec
                    vals.append(float(c))
        if vals:
            mat = sp.csr_matrix((vals, (ri, ci)), shape=(len(monos), n * n))
            lhs = lhs + mat @ cp.vec(grams[bi], order="F")
    rhs = np.array([float(claim.target.coefficient(m)) for m in monos])
    cons: list[Any] = [lhs == rhs]
    objective: Any = cp.Minimize(0)
    if center:
        # push the Gram matrices into the interior of the PSD cone so rounding keeps them PSD
        lam = cp.Variable()
        cons += [lam >= 0, lam <= 1]
        cons += [gm - lam * np.eye(gm.shape[0]) >> 0 for gm in grams]
        objective = cp.Maximize(lam)
    prob = cp.Problem(objective, cons)
    try:
        # cvxpy's "Solution may be inaccurate" (attributed to this module), that warning only,
        # is reported through the status; not with catch_warnings(), which threads corrupt
        with ignoring(UserWarning, module=__name__, message=CVXPY_INACCURATE):
            prob.solve(solver=BACKENDS[backend], **_SOLVER_OPTS[backend])
    except cp.error.SolverError as exc:
        return "failed", None, f"{backend}: {exc}"
    status = STATUS_MAP.get(str(prob.status), "failed")
    if status != "found":
        return status, None, f"{backend}: {prob.status}"
    return "found", [np.asarray(gm.value, dtype=float) for gm in grams], f"{backend}: {prob.status}"


def _prune(blocks: list[tuple[int, tuple[Monomial, ...]]], grams: list[np.ndarray],
           tol: float = 1e-7) -> list[tuple[int, tuple[Monomial, ...]]] | None:
    out, changed = [], False
    for (hyp, basis), gm in zip(blocks, grams, strict=True):
        diag = np.diag(gm)
        scale = max(1.0, float(np.abs(diag).max(initial=0.0)))
        keep = tuple(m for m, dv in zip(basis, diag, strict=True) if dv > tol * scale)
        changed |= len(keep) != len(basis)
        if keep:
            out.append((hyp, keep))
    return out if changed else None


def _rational_grams(claim: Claim, blocks: list[tuple[int, tuple[Monomial, ...]]],
                    grams: list[np.ndarray]) -> list[list[list[Fraction]]] | None:
    """Round to rationals and project exactly onto the coefficient equations."""
    monos, rows = _coefficient_rows(claim, blocks)
    index: list[tuple[int, int, int]] = []
    pos: dict[tuple[int, int, int], int] = {}
    for bi, (_, basis) in enumerate(blocks):
        for a in range(len(basis)):
            for b in range(a, len(basis)):
                pos[(bi, a, b)] = len(index)
                index.append((bi, a, b))
    a_mat = [[Fraction(0)] * len(index) for _ in monos]
    for r_idx, contrib in enumerate(rows):
        for bi, a, b, c in contrib:
            key = (bi, min(a, b), max(a, b))
            a_mat[r_idx][pos[key]] += c
    b_vec = [claim.target.coefficient(m) for m in monos]
    x0 = [rationalize(float(grams[bi][a, b]), 10**7) for bi, a, b in index]
    x = project_affine(a_mat, b_vec, x0)
    if x is None:
        return None
    out = [[[Fraction(0)] * len(basis) for _ in basis] for _, basis in blocks]
    for (bi, a, b), val in zip(index, x, strict=True):
        out[bi][a][b] = val
        out[bi][b][a] = val
    return out


def solve_sos(claim: Claim, *, order: int, backend: str = "clarabel") -> SosResult:
    """Search a Putinar certificate of relaxation order ``order`` with ``backend``.

    Parameters
    ----------
    claim : Claim
        An inequality claim.
    order : int
        sigma_0 has basis monomials of degree <= order; sigma_i of degree
        <= order - ceil(deg g_i / 2).
    backend : {"clarabel", "scs"}
        Which cvxpy solver to use.

    Returns
    -------
    SosResult
        ``found`` with a certificate holding the rational and the float Gram matrices, or
        ``infeasible``/``failed``.

    Raises
    ------
    ValueError
        ``backend`` is not one of :data:`BACKENDS`, or ``order`` is not an int >= 0.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown SOS backend {backend!r}; choose one of {sorted(BACKENDS)}")
    if type(order) is not int or order < 0:
        # order -1 was solved with an empty sigma_0 basis and reported "infeasible"
        raise ValueError(f"order must be an int >= 0 (the degree of sigma_0's basis), got "
                         f"order={order!r}")
    t0 = time.perf_counter()
    blocks = _bases(claim, order)
    status, grams, msg = _solve_sdp(claim, blocks, backend, center=True)
    for _ in range(_PRUNE_ROUNDS):
        if status != "found" or grams is None:
            break
        if min(float(np.linalg.eigvalsh((gm + gm.T) / 2).min()) for gm in grams) > 1e-7:
            break
        pruned = _prune(blocks, grams, tol=1e-6)
        if pruned is None:
            break
        st2, g2, msg2 = _solve_sdp(claim, pruned, backend, center=True)
        if st2 != "found" or g2 is None:
            break
        blocks, grams, msg = pruned, g2, msg2 + " (pruned basis)"
    solve_s = time.perf_counter() - t0
    if status != "found" or grams is None:
        return SosResult(status=status, order=order, backend=backend, certificate=None,
                         solve_s=solve_s, message=msg)
    rational = _rational_grams(claim, blocks, grams)
    sym = [(gm + gm.T) / 2 for gm in grams]
    min_eig = min(float(np.linalg.eigvalsh(gm).min()) for gm in sym)
    acc: dict[Monomial, float] = {}
    for (hyp, basis), gm in zip(blocks, sym, strict=True):
        mult = _multiplier(claim, hyp)
        for a, ma in enumerate(basis):
            for b, mb in enumerate(basis):
                for mm, c in mult.terms:
                    key = mono_mul(mono_mul(ma, mb), mm)
                    acc[key] = acc.get(key, 0.0) + gm[a, b] * float(c)
    keys = set(acc) | {m for m, _ in claim.target.terms}
    resid = max(abs(float(claim.target.coefficient(m)) - acc.get(m, 0.0)) for m in keys)
    cert_blocks = tuple(
        SosBlock(hypothesis=hyp, basis=basis,
                 gram=tuple(tuple(row) for row in (rational[bi] if rational is not None
                                                   else [[rationalize(float(x), 10**7)
                                                          for x in row] for row in sym[bi]])),
                 float_gram=tuple(tuple(float(x) for x in row) for row in sym[bi]))
        for bi, (hyp, basis) in enumerate(blocks))
    cert = SosCertificate(claim=claim.name, order=order, blocks=cert_blocks, residual=resid,
                          min_eig=min_eig, solve_s=solve_s, backend=backend)
    return SosResult(status="found", order=order, backend=backend, certificate=cert,
                     solve_s=solve_s, message=msg)
