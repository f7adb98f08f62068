r"""``ctc check --symbolic``: the derived model against Pinocchio, and property 2.3 as an identity.

:func:`symbolic_rows` derives the robot (:func:`~ctc.symbolic.derive.derive`), evaluates the
generated Python module (:meth:`~ctc.symbolic.derive.Derivation.module`) at the usual
sampled states (:func:`ctc.checks.properties.sample_states`) and compares, relative to the
largest magnitude of Pinocchio's value over the samples (:func:`ctc.checks.report.relative_error`,
with the floors of :func:`scale_floors`):

- M with ``crba``, C with ``computeCoriolisMatrix``, G with ``computeGeneralizedGravity``,
  τ with ``rnea``, Y with ``computeJointTorqueRegressor``, all to :data:`SYMBOLIC_TOL`;
- the base parameters: their count with the numeric rank of Pinocchio's regressor stacked
  over the samples, and Y_B(q, q̇, q̈) β with RNEA's τ;

and checks as identities, exactly (on the canonical form of :mod:`~ctc.symbolic.trigpoly`, where
an expression is the zero function only if it is written as 0):

- property 2.3: :math:`N = \dot M - 2C` with :math:`\dot M = \sum_k \partial M/\partial q_k\,\dot q_k`
  has :math:`N + N^\top \equiv 0`;
- the symmetry of the Christoffel symbols, :math:`\Gamma_{ijk} = \partial C_{ij}/\partial \dot q_k
  \equiv \Gamma_{ikj}`, i.e. :math:`C(q, \dot q)\,w = C(q, w)\,\dot q` for all w;
- for the paper's arm in Table 1's symbols, ``simplify(derived − paper) == 0`` for every
  entry of M, C and G (Sec. 4, errata 2 applied).

Continuous joints: Pinocchio's (cos, sin) pair becomes the angle atan2(sin, cos).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import sympy as sp

from ctc.checks.properties import sample_states
from ctc.checks.report import CheckRow, relative_error
from ctc.robot import Robot
from ctc.symbolic.derive import DEFAULT_TIMEOUT, Derivation, derive
from ctc.symbolic.paper import paper_equations

#: Agreement required of the derived model and Pinocchio's algorithms (relative).
SYMBOLIC_TOL = 1e-12
#: Fraction of a quantity's natural size used as the floor of its relative errors (see :func:`scale_floors`).
FLOOR_FRACTION = 1e-2
#: Singular values below this times the largest count as zero in the rank of the stacked regressor.
RANK_RTOL = 1e-10


def angles(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Pinocchio configurations (..., nq) as joint variables (..., nv): continuous joints' atan2(sin, cos)."""
    model = robot.model
    out = np.zeros((*q.shape[:-1], model.nv))
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if j.nq == 2 and j.nv == 1:
            out[..., j.idx_v] = np.arctan2(q[..., j.idx_q + 1], q[..., j.idx_q])
        else:
            out[..., j.idx_v : j.idx_v + j.nv] = q[..., j.idx_q : j.idx_q + j.nq]
    return out


def pinocchio_reference(robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> dict[str, np.ndarray]:
    """Pinocchio's M, C, G, τ and Y at the states (q in Pinocchio's configuration space).

    Returns:
        "M", "C": (N, nv, nv); "G", "tau": (N, nv); "Y": (N, nv, 10 (njoints − 1)).
    """
    model = robot.model
    data = model.createData()
    out: dict[str, list[np.ndarray]] = {"M": [], "C": [], "G": [], "tau": [], "Y": []}
    for qi, vi, ai in zip(q, v, a, strict=True):
        m = pin.crba(model, data, qi).copy()
        out["M"].append(np.triu(m) + np.triu(m, 1).T)  # CRBA fills the upper triangle
        out["C"].append(pin.computeCoriolisMatrix(model, data, qi, vi).copy())
        out["G"].append(pin.computeGeneralizedGravity(model, data, qi).copy())
        out["tau"].append(pin.rnea(model, data, qi, vi, ai).copy())
        out["Y"].append(np.reshape(pin.computeJointTorqueRegressor(model, data, qi, vi, ai), (model.nv, -1)).copy())
    return {k: np.array(x) for k, x in out.items()}


def paper_residual(d: Derivation) -> int:
    """Number of entries of M, C, G whose difference with the paper's Sec. 4 does not simplify to 0."""
    m, c, g = paper_equations(d.q, d.v)
    pairs = [*zip(d.M, m, strict=True), *zip(d.C, c, strict=True), *zip(d.G, g, strict=True)]
    return sum(1 for got, ref in pairs if sp.simplify(got - ref) != 0)


def scale_floors(robot: Robot, ref: dict[str, np.ndarray], v: np.ndarray) -> dict[str, float]:
    """Floors of the relative errors, so that Pinocchio's rounding of a zero (G about a vertical axis) is no error.

    :data:`FLOOR_FRACTION` of the natural size of each quantity: max |M| · max |q̇| for C [kg m²/s]
    (Pinocchio rounds C's zeros at 1e-16 of that), total mass · |g| · 1 m for G and τ [N m].
    """
    model = robot.model
    mass = sum(abs(model.inertias[i].mass) for i in range(1, model.njoints))
    gravity = FLOOR_FRACTION * mass * float(np.linalg.norm(model.gravity.linear))
    coriolis = FLOOR_FRACTION * float(np.max(np.abs(ref["M"]))) * float(np.max(np.abs(v), initial=0.0))
    return {"M": 0.0, "C": coriolis, "G": gravity, "tau": gravity, "Y": 0.0}


def _row(
    name: str, got: np.ndarray, ref: np.ndarray, note: str, floor: float = 0.0, section: str = "symbolic"
) -> CheckRow:
    rel = relative_error(got, ref, floor)
    passed = bool(np.isfinite(rel) and rel <= SYMBOLIC_TOL)
    return CheckRow(name, rel, rel, SYMBOLIC_TOL, passed, unit="max rel", note=note, section=section)


def _identity(name: str, residual: int, note: str, section: str) -> CheckRow:
    return CheckRow(name, float(residual), None, 0.0, residual == 0, unit="entries ≠ 0", note=note, section=section)


def symbolic_rows(
    robot: Robot, samples: int = 500, seed: int = 0, *, timeout: float | None = DEFAULT_TIMEOUT
) -> list[CheckRow]:
    """The rows of ``ctc check --symbolic`` (module docstring).

    Args:
        robot: the robot (derived from its URDF with :func:`~ctc.symbolic.derive.derive`).
        samples: number of sampled states N.
        seed: random seed of the states.
        timeout: time limit of the derivation [s].

    Raises:
        DerivationTimeout: the derivation took longer than ``timeout``.
    """
    d = derive(robot, timeout=timeout)
    s = sample_states(robot, samples, seed)
    ref = pinocchio_reference(robot, s.q, s.v, s.a)
    mod = d.module()
    q = angles(robot, s.q)
    tau = mod.tau(q, s.v, s.a)
    floor = scale_floors(robot, ref, s.v)
    rows = [
        _row("M derived vs crba", mod.M(q), ref["M"], "generated Python vs Pinocchio", floor["M"]),
        _row("C derived vs computeCoriolisMatrix", mod.C(q, s.v), ref["C"], "Christoffel symbols of M", floor["C"]),
        _row("G derived vs computeGeneralizedGravity", mod.G(q), ref["G"], "G = ∂U/∂q", floor["G"]),
        _row("tau derived vs rnea", tau, ref["tau"], "M a + C v + G", floor["tau"]),
        _row("Y derived vs computeJointTorqueRegressor", mod.Y(q, s.v, s.a), ref["Y"], "column for column"),
    ]
    stacked = ref["Y"].reshape(-1, ref["Y"].shape[-1])  # (N nv, 10 n)
    sv = np.linalg.svd(stacked, compute_uv=False)
    rank = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    rows.append(
        CheckRow(
            f"base parameters: {d.base.count} = rank of stacked Y",
            float(abs(d.base.count - rank)),
            None,
            0.0,
            d.base.count == rank,
            unit="|count − rank|",
            note=f"rank {rank} of Pinocchio's regressor over {samples} states",
            section="symbolic",
        )
    )
    beta = d.base_matrix() @ np.asarray(d.standard_values)  # (nb,)
    y_b = mod.Y_base(q, s.v, s.a) @ beta  # (N, nv)
    rows.append(_row("Y_B beta vs rnea", y_b, ref["tau"], "base regressor, base parameters", floor["tau"]))
    rows.append(_identity("Mdot - 2C skew, symbolic identity", d.skew_defect(), "N + Nᵀ ≡ 0, N = Ṁ − 2C", "2.3"))
    rows.append(_identity("C(q,v) w = C(q,w) v, symbolic identity", d.christoffel_defect(), "Γ_ijk ≡ Γ_ikj", "2.3"))
    if d.symbol_set == "paper":
        rows.append(
            _identity("M, C, G = paper Sec. 4 in Table 1 symbols", paper_residual(d), "errata 2", "closed form")
        )
    return rows
