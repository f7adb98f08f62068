r"""Base parameters: the identifiable linear combinations of the standard parameters.

Not every standard parameter changes the joint torques. Some columns of the regressor Y are
zero for every motion (their parameter never enters the dynamics), and some are linear
combinations of others (their parameters enter only in groups). With the columns split into
r independent ones Y₁ and dependent ones Y₂ = Y₁ β (β of shape (r, p − r)),

.. math::

    Y \Phi = Y_1 \Phi_1 + Y_2 \Phi_2 = Y_1 (\Phi_1 + \beta \Phi_2) = Y_b \Phi_b,
    \qquad \Phi_b = K \Phi,\quad K = [I_r\ \ \beta] \text{ (in column order)},

and Φ_b (r values) is all that torque data can determine: the *base parameters*.

How they are found here (structural, not from the data). The regressor is sampled at random
states (positions inside the limits, normal velocities and accelerations), so the base depends
on the robot only. QR with column pivoting of the column-normalised stacked regressor gives the
numeric rank r (|R_ii| > 10⁻⁹ |R_00|). The independent set is then chosen, with the same rank,
by a QR without pivoting in the standard order (joint 1's body first; m, m·c, I within a body;
friction last): a column is dependent when its distance to the span of the previous ones is
below 10⁻⁹ of its norm. So each base parameter *leads* with a parameter of the most proximal body
possible and collects distal ones into it, the classic grouping (e.g. ``Iyy_link1 + l1²·m_link2``).
β comes from least squares on the same samples; entries below 10⁻¹⁰ are zeroed.

The paper's arm: 6 base parameters of 20. Both joints turn about parallel y axes and the links
move in the x–z plane. A body's mass enters only through its first moments m·c_x, m·c_z in the
plane (gravity and centrifugal forces act in the plane), and its inertia only through I_yy about
the axis: m·c_y, I_xx, I_xy, I_xz, I_yz and I_zz never enter (12 zero columns). Link 1's mass m1
does not enter either: link 1 turns about a fixed axis through the base, so only its first
moments and I_yy1 matter. Link 2's mass enters only as a point mass at joint 2, at distance
l1 = 0.26 m along link 1's −z: it groups into link 1's parameters, mz_link1 − l1·m_link2 and
Iyy_link1 + l1²·m_link2. What is left: {mx_link1, mz_link1 − l1 m_link2, Iyy_link1 + l1² m_link2,
mx_link2, mz_link2, Iyy_link2}: 6 = the numeric rank. (The paper's closed form shows the same
six: m1 lc1 + m2 l1, m2 lc2, m1 lc1² + I1 + m2 l1², m2 lc2² + I2 and the two zero c_x moments.)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ctc.regressor import FloatArray, Regressor, random_states

#: Relative tolerance of the rank and dependence decisions (column-normalised regressor).
RANK_RTOL = 1e-9
#: Entries of β below this are rounding noise and are set to zero.
BETA_ATOL = 1e-10
#: Random states sampled to find the base (per parameter, at least 100).
SAMPLES_PER_PARAMETER = 4


@dataclass(frozen=True, eq=False)
class BaseParameters:
    r"""The map from the p standard parameters to the r base parameters, Φ_b = K Φ.

    Attributes:
        standard_names: the p standard parameter names (see :mod:`ctc.regressor`).
        independent: indices of the r independent columns, shape (r,), increasing.
        dependent: indices of the p − r dependent columns, shape (p − r,).
        beta: Y[:, dependent] = Y[:, independent] @ beta, shape (r, p − r).
        combination: K, shape (r, p): Φ_b = K Φ.
        rank: the numeric rank of the sampled regressor (= r).
        cond: condition number of the sampled, column-normalised base regressor.
    """

    standard_names: tuple[str, ...]
    independent: np.ndarray
    dependent: np.ndarray
    beta: np.ndarray
    combination: np.ndarray
    rank: int
    cond: float

    @property
    def size(self) -> int:
        """Number of base parameters r."""
        return len(self.independent)

    @property
    def names(self) -> list[str]:
        """One name per base parameter: its lead standard parameter, ``R`` appended when it is a group."""
        return [
            self.standard_names[i] + ("R" if np.count_nonzero(self.combination[b]) > 1 else "")
            for b, i in enumerate(self.independent)
        ]

    @property
    def expressions(self) -> list[str]:
        """Each base parameter as its combination of standard ones, e.g. ``Iyy_link1 + 0.0676*m_link2``."""
        return [combination_text(row, self.standard_names) for row in self.combination]

    @property
    def unidentifiable(self) -> list[str]:
        """Standard parameters that enter no base parameter (zero columns: they never change τ)."""
        used = np.any(self.combination != 0, axis=0)
        return [n for n, u in zip(self.standard_names, used, strict=True) if not u]

    def of(self, standard: FloatArray) -> FloatArray:
        """The base parameters Φ_b = K Φ of standard parameters Φ (p,) → (r,)."""
        return self.combination @ np.asarray(standard, dtype=float)

    def reduce(self, regressor: FloatArray) -> FloatArray:
        """The base regressor Y_b = Y[:, independent], shape (rows, p) → (rows, r)."""
        return regressor[:, self.independent]

    def to_dict(self) -> dict:
        """Names, expressions and the coefficients (by standard name) for JSON."""
        return {
            "rank": self.rank,
            "parameters": [
                {
                    "name": name,
                    "expression": expr,
                    "coefficients": {
                        self.standard_names[j]: float(c) for j, c in enumerate(self.combination[b]) if c != 0
                    },
                }
                for b, (name, expr) in enumerate(zip(self.names, self.expressions, strict=True))
            ],
            "unidentifiable": self.unidentifiable,
        }


def combination_text(row: FloatArray, names: Sequence[str]) -> str:
    """A linear combination as text, lead term first: ``Iyy_link1 + 0.0676*m_link2 - 0.26*mz_link3``."""
    terms = []
    for c, name in zip(row, names, strict=True):
        if c == 0:
            continue
        size = abs(float(c))
        coef = "" if np.isclose(size, 1.0, rtol=1e-12, atol=0) else f"{size:.6g}*"
        sign = "-" if c < 0 else "+"
        terms.append((sign, coef + name))
    if not terms:
        return "0"
    first_sign, first = terms[0]
    text = ("-" if first_sign == "-" else "") + first
    return text + "".join(f" {s} {t}" for s, t in terms[1:])


def numeric_rank(matrix: FloatArray, rtol: float = RANK_RTOL) -> int:
    """Rank of a matrix by QR with column pivoting of its column-normalised copy: |R_ii| > rtol·|R_00|.

    Columns whose norm is below rtol times the largest are zero columns.
    """
    from scipy.linalg import qr

    norms = np.linalg.norm(matrix, axis=0)
    keep = norms > rtol * float(np.max(norms, initial=0.0))  # a column of rounding noise is a zero column
    if not np.any(keep):
        return 0
    r = qr(matrix[:, keep] / norms[keep], mode="r", pivoting=True)[0]
    diag = np.abs(np.diag(r))
    return int(np.count_nonzero(diag > rtol * diag[0]))


def condition_number(matrix: FloatArray, normalise: bool = False) -> float:
    """cond(W) = σ_max / σ_min (2-norm); columns scaled to unit norm first when ``normalise``."""
    if normalise:
        norms = np.linalg.norm(matrix, axis=0)
        matrix = matrix / np.where(norms > 0, norms, 1.0)
    s = np.linalg.svd(matrix, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def independent_columns(matrix: FloatArray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Indices of the columns that are not in the span of the previous ones (QR without pivoting, in order)."""
    from scipy.linalg import qr

    norms = np.linalg.norm(matrix, axis=0)
    scale = float(np.max(norms)) if norms.size else 0.0
    nonzero = np.flatnonzero(norms > rtol * scale)
    if nonzero.size == 0:
        return nonzero
    r = qr(matrix[:, nonzero] / norms[nonzero], mode="r")[0]
    diag = np.abs(np.diag(r))[: nonzero.size]
    diag = np.concatenate([diag, np.zeros(nonzero.size - diag.size)])
    return nonzero[diag > rtol]


def base_from_regressor(matrix: FloatArray, names: Sequence[str]) -> BaseParameters:
    """The base parameters of a stacked regressor W (rows, p) whose rows span the motion enough.

    Raises:
        ValueError: the in-order and pivoted QR disagree on the rank (a badly scaled regressor).
    """
    rank = numeric_rank(matrix)
    independent = independent_columns(matrix)
    if independent.size != rank:
        raise ValueError(
            f"base parameters: QR in order found {independent.size} independent columns, pivoted QR rank {rank}"
        )
    p = matrix.shape[1]
    dependent = np.setdiff1d(np.arange(p), independent)
    w1 = matrix[:, independent]  # (rows, r)
    beta = np.linalg.lstsq(w1, matrix[:, dependent], rcond=None)[0] if dependent.size else np.zeros((rank, 0))
    scale = np.maximum(1.0, np.max(np.abs(beta), initial=0.0))
    beta[np.abs(beta) < BETA_ATOL * scale] = 0.0
    combination = np.zeros((rank, p))
    combination[np.arange(rank), independent] = 1.0
    combination[:, dependent] = beta
    return BaseParameters(
        standard_names=tuple(names),
        independent=independent,
        dependent=dependent,
        beta=beta,
        combination=combination,
        rank=rank,
        cond=condition_number(w1, normalise=True),
    )


def base_parameters(regressor: Regressor, seed: int = 0, samples: int | None = None) -> BaseParameters:
    """The structural base parameters of a robot's regressor, from seeded random states (module docstring).

    Args:
        regressor: the robot's regressor (with its friction columns).
        seed: seed of the random states.
        samples: number of random states; default max(100, 4·p).
    """
    n = samples if samples is not None else max(100, SAMPLES_PER_PARAMETER * regressor.size)
    q, v, a = random_states(regressor.robot, n, np.random.default_rng(seed))
    return base_from_regressor(regressor.stacked(q, v, a), regressor.names)
