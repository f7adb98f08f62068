r"""Ordinary and weighted least squares of the base parameters, with standard errors and intervals.

The stacked model (N samples, nv joints, r base parameters, rows k·nv + i):

.. math::

    y = W \Phi_b + \rho, \qquad y \in \mathbb R^{N n_v},\ W \in \mathbb R^{N n_v \times r}

**OLS** assumes the same noise variance σ² on every row:
:math:`\hat\Phi_b = (W^\top W)^{-1} W^\top y`, :math:`\hat\sigma^2 = \lVert y - W\hat\Phi_b\rVert^2 / (N n_v - r)`,
:math:`\operatorname{cov}\hat\Phi_b = \hat\sigma^2 (W^\top W)^{-1}`.

**WLS** (Gautier's two-step weighting) allows one noise level σ_i per joint: an OLS fit gives
the residuals ρ_i of joint i and :math:`\hat\sigma_i^2 = \lVert\rho_i\rVert^2 / (N - r/n_v)`;
every row of joint i is then divided by σ̂_i and the weighted problem is solved as OLS. Its
covariance is :math:`s^2 (W^\top \Sigma^{-1} W)^{-1}` with s² the weighted residual variance (≈ 1).

Standard errors are the square roots of the covariance's diagonal; the 100·level % interval of
each parameter is :math:`\hat\Phi_{b,j} \pm t_{1-(1-\text{level})/2,\ \text{dof}}\ \mathrm{se}_j`
(Student's t with dof = N n_v − r degrees of freedom). The fit is solved by SVD, which also gives
the numeric rank and cond(W).

These formulas assume residuals uncorrelated from row to row. Low-passed rows are not (over
~f_s / (2 f_c) samples): when the derivatives were filtered, the rows handed here are decimated to
the filter's noise bandwidth first (:mod:`~ctc.identification.filtering`), which makes them so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ctc.exceptions import NotIdentifiable
from ctc.regressor import FloatArray

#: The least-squares methods.
METHODS = ("ols", "wls")
#: Singular values below this fraction of the largest count as zero (numeric rank of W).
RANK_RTOL = 1e-10


@dataclass(frozen=True, eq=False)
class LeastSquaresFit:
    """The fitted base parameters and their uncertainty.

    Attributes:
        values: Φ̂_b, shape (r,).
        covariance: cov Φ̂_b, shape (r, r).
        std_errors: standard errors, shape (r,).
        residual: y − W Φ̂_b per fitted sample and joint [N m], shape (N, nv) (unweighted; for filtered
            derivatives the low-passed, decimated rows: see :mod:`~ctc.identification.filtering`).
        noise_std: σ̂ per joint [N m], shape (nv,) (OLS: the same σ̂ on every joint).
        dof: degrees of freedom N·nv − r.
        method: "ols" or "wls".
        rank: numeric rank of W.
        cond: cond(W) of the (unweighted) stacked base regressor.
        variance_factor: s², the residual variance of the (weighted) rows: covariance = s² (WᵀΣ⁻¹W)⁻¹.
    """

    values: FloatArray
    covariance: FloatArray
    std_errors: FloatArray
    residual: FloatArray
    noise_std: FloatArray
    dof: int
    method: str
    rank: int
    cond: float
    variance_factor: float

    def intervals(self, level: float = 0.95) -> FloatArray:
        """The ``level`` confidence intervals, shape (r, 2): [lower, upper] per parameter (Student's t)."""
        from scipy.stats import t as student_t

        if not 0 < level < 1:
            raise ValueError(f"level: expected a probability in (0, 1), got {level!r}")
        half = float(student_t.ppf(0.5 + level / 2, max(self.dof, 1))) * self.std_errors
        return np.column_stack([self.values - half, self.values + half])

    def rms_residual(self) -> FloatArray:
        """RMS of the residual per joint [N m], shape (nv,)."""
        return np.sqrt(np.mean(self.residual**2, axis=0))


def _solve(w: FloatArray, y: FloatArray, names: list[str] | None) -> tuple[FloatArray, FloatArray, int, float]:
    """X = argmin ‖W x − y‖ and (WᵀW)⁻¹ by SVD; also the rank and cond(W)."""
    u, s, vt = np.linalg.svd(w, full_matrices=False)
    rank = int(np.count_nonzero(s > RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    cond = float(s[0] / s[-1]) if s.size and s[-1] > 0 else float("inf")
    if rank < w.shape[1]:
        raise NotIdentifiable(rank=rank, expected=w.shape[1], parameters=_weakest(vt, names), cond=cond)
    x = vt.T @ ((u.T @ y) / s)  # (r,)
    inv = (vt.T / s**2) @ vt  # (WᵀW)⁻¹, (r, r)
    return x, inv, rank, cond


def _weakest(vt: FloatArray, names: list[str] | None) -> list[str]:
    """The parameters that dominate the right singular vector of the smallest singular value."""
    if names is None:
        return []
    weak = np.abs(vt[-1])
    return [names[i] for i in np.argsort(weak)[::-1][:3] if weak[i] > 0.1]


def fit(w: FloatArray, y: FloatArray, nv: int, method: str = "ols", names: list[str] | None = None) -> LeastSquaresFit:
    """Fit y = W Φ_b by OLS or per-joint WLS (module docstring).

    Args:
        w: stacked base regressor, shape (N·nv, r), rows k·nv + i.
        y: stacked torques [N m], shape (N·nv,).
        nv: number of joints.
        method: "ols" or "wls".
        names: base parameter names, for the message when the data do not determine them.

    Raises:
        NotIdentifiable: W has a numeric rank below r (the motion does not excite every base
            parameter), or fewer rows than parameters; the weakest parameters are named.
        ValueError: an unknown method or shapes that do not match.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    rows, r = w.shape
    if y.shape != (rows,) or rows % nv:
        raise ValueError(f"y: expected shape ({rows},) with rows a multiple of nv = {nv}, got {y.shape}")
    n = rows // nv
    dof = rows - r
    if dof <= 0:
        raise NotIdentifiable(rank=min(rows, r), expected=r, parameters=[], cond=float("inf"))
    x, inv, rank, cond = _solve(w, y, names)
    residual = (y - w @ x).reshape(n, nv)
    if method == "ols":
        s2 = float(residual.ravel() @ residual.ravel()) / dof
        noise = np.full(nv, np.sqrt(s2))
        cov = s2 * inv
    else:
        noise = np.sqrt(np.sum(residual**2, axis=0) / (n - r / nv))  # σ̂_i, (nv,)
        noise = np.where(noise > 0, noise, np.max(noise, initial=0.0) or 1.0)  # a noise-free joint: no division by 0
        scale = np.tile(1.0 / noise, n)  # (rows,)
        x, inv_w, _, _ = _solve(w * scale[:, None], y * scale, names)
        residual = (y - w @ x).reshape(n, nv)
        weighted = residual.ravel() * scale
        s2 = float(weighted @ weighted) / dof
        cov = s2 * inv_w
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return LeastSquaresFit(
        values=x,
        covariance=cov,
        std_errors=std,
        residual=residual,
        noise_std=noise,
        dof=dof,
        method=method,
        rank=rank,
        cond=cond,
        variance_factor=s2,
    )
