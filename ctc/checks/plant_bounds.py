r"""The paper's bounds (2.4) and (2.6) for a plant: friction and disturbance, estimated on samples.

.. math::

    \|F(\dot q)\| \le f_B \|\dot q\| + k_B \quad (2.4) \qquad\qquad \|\tau_d(t)\| \le d_B \quad (2.6)

For F(q̇) = F_v q̇ + F_c tanh(q̇/ε), f_B = max F_v is the least slope that holds for large |q̇|; k_B is
then estimated as max over sampled velocities of ‖F(q̇)‖ − f_B ‖q̇‖ and checked against its analytic
bound ‖F_c‖ (|tanh| ≤ 1). d_B is the largest ‖τ_d‖ over the disturbance's time grid.
"""

from __future__ import annotations

import numpy as np

from ctc.checks.report import CheckRow, StateSamples
from ctc.plant.plant import Plant


def friction_rows(plant: Plant, s: StateSamples) -> list[CheckRow]:
    """Property 2.4 on the sampled velocities: f_B, the estimated k_B, and the bound holding on every sample."""
    f = plant.friction
    force = f.force(s.v)  # (N, nv)
    speed = np.linalg.norm(s.v, axis=1)
    f_b, k_analytic = f.bounds()
    k_b = float(np.max(np.linalg.norm(force, axis=1) - f_b * speed, initial=0.0))
    holds = bool(np.all(np.linalg.norm(force, axis=1) <= f_b * speed + k_b + 1e-12 * (1 + f_b * speed)))
    note = f"F = F_v q̇ + F_c tanh(q̇/ε), ε = {f.smoothing:g}; {len(s.v)} sampled velocities"
    return [
        CheckRow(
            "friction: f_B = max F_v", f_b, None, None, bool(np.isfinite(f_b)), "N m s/rad", note, "2.4", "estimate"
        ),
        CheckRow(
            "friction: k_B = max(‖F‖ − f_B ‖q̇‖)",
            k_b,
            None,
            k_analytic,
            holds and k_b <= k_analytic + 1e-12,
            "N m",
            f"≤ ‖F_c‖ = {k_analytic:.6g}; ‖F‖ ≤ f_B ‖q̇‖ + k_B on every sample",
            "2.4",
        ),
    ]


def disturbance_rows(plant: Plant, t: np.ndarray) -> list[CheckRow]:
    """Property 2.6 on the time grid ``t`` [s]: d_B = max ‖τ_d(t)‖ (0 without a disturbance)."""
    d = plant.disturbance_on(t)
    d_b = 0.0 if d is None else float(np.max(np.linalg.norm(d, axis=1)))
    kinds = ", ".join(term.kind for term in plant.disturbances) or "none"
    return [
        CheckRow(
            "disturbance: d_B = max ‖τ_d(t)‖",
            d_b,
            None,
            None,
            bool(np.isfinite(d_b)),
            "N m",
            f"{kinds}; over {len(t)} times in [{t[0]:g}, {t[-1]:g}] s",
            "2.6",
            "estimate",
        ),
    ]


def plant_rows(plant: Plant, s: StateSamples, t: np.ndarray) -> list[CheckRow]:
    """The rows of (2.4) and (2.6) for the plant, on sampled states ``s`` and the time grid ``t``."""
    return [*friction_rows(plant, s), *disturbance_rows(plant, t)]
