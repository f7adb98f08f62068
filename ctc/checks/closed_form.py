"""Pinocchio's M, C, G and RNEA against the paper's closed form of the two-link arm (Sec. 4)."""

from __future__ import annotations

import numpy as np

from ctc.checks.dynamics import pinocchio_dynamics
from ctc.checks.report import DEFAULT_TOL, CheckRow, StateSamples, compare
from ctc.robot import Robot
from ctc.two_link import closed_form
from ctc.two_link.params import TABLE1, TwoLinkParams


def sample_two_link_states(samples: int, seed: int) -> StateSamples:
    """Uniform states of the two-link: q in [−π, π], q̇ in [−6, 6] rad/s, q̈ in [−20, 20] rad/s².

    Args:
        samples: number of states N.
        seed: seed of the random generator.
    """
    rng = np.random.default_rng(seed)
    return StateSamples(
        q=rng.uniform(-np.pi, np.pi, (samples, 2)),
        v=rng.uniform(-6.0, 6.0, (samples, 2)),
        a=rng.uniform(-20.0, 20.0, (samples, 2)),
    )


def pinocchio_terms(robot: Robot, s: StateSamples) -> dict[str, np.ndarray]:
    """Pinocchio's M (CRBA), C (Coriolis matrix), G and RNEA τ at each sampled state.

    Returns:
        dict with "M": (N, nv, nv), "C": (N, nv, nv), "G": (N, nv), "tau": (N, nv).
    """
    dyn = pinocchio_dynamics(robot.model)
    return {
        "M": np.array([dyn.mass(q) for q in s.q]),
        "C": np.array([dyn.coriolis(q, v) for q, v in zip(s.q, s.v, strict=True)]),
        "G": np.array([dyn.gravity(q) for q in s.q]),
        "tau": np.array([dyn.inverse(q, v, a) for q, v, a in zip(s.q, s.v, s.a, strict=True)]),
    }


def closed_form_rows(
    robot: Robot,
    params: TwoLinkParams = TABLE1,
    samples: int = 1000,
    seed: int = 0,
    tol: float = DEFAULT_TOL,
) -> list[CheckRow]:
    """Compare Pinocchio's M, C, G and RNEA with the paper's closed form (Sec. 4).

    The closed form uses ``params`` and the robot's own gravity magnitude.

    Args:
        robot: a two-link robot (nq = nv = 2).
        params: the parameters the URDF is meant to have (default Table 1).
        samples: number of random states.
        seed: random seed.
        tol: required max absolute agreement.
    """
    if robot.nq != 2 or robot.nv != 2:
        raise ValueError(f"closed-form check needs a two-joint arm, got nq={robot.nq}, nv={robot.nv}")
    s = sample_two_link_states(samples, seed)
    pin_terms = pinocchio_terms(robot, s)
    g = robot.gravity_magnitude
    return [
        compare("M (CRBA) vs closed form", pin_terms["M"], closed_form.mass_matrix(s.q, params)),
        compare(
            "C (computeCoriolisMatrix) vs closed form", pin_terms["C"], closed_form.coriolis_matrix(s.q, s.v, params)
        ),
        compare(
            "G (computeGeneralizedGravity) vs closed form", pin_terms["G"], closed_form.gravity_vector(s.q, params, g)
        ),
        compare(
            "RNEA tau vs closed-form M a + C v + G",
            pin_terms["tau"],
            closed_form.inverse_dynamics(s.q, s.v, s.a, params, g),
        ),
    ]
