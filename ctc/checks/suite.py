"""``ctc check``: the Sec. 2 properties of any robot, and the paper's closed form for its arm."""

from __future__ import annotations

import numpy as np

from ctc.budget import memory_budget
from ctc.checks.closed_form import closed_form_rows
from ctc.checks.plant_bounds import plant_rows
from ctc.checks.properties import property_rows, sample_states
from ctc.checks.report import CheckReport
from ctc.exceptions import InvalidConfig
from ctc.plant.plant import Plant
from ctc.robot import Robot

#: How many (samples, nv, nv) arrays of M or C the property checks may hold at once (M, Mᵀ, C, C(σq̇), σC, a difference).
HELD_MATRICES = 6


def check_memory(samples: int, nv: int, budget: int | None = None) -> None:
    """Refuse property checks whose sampled matrices would not fit in the memory budget, before computing any.

    The checks hold :data:`HELD_MATRICES` arrays of ``samples`` nv × nv matrices (8-byte floats) at once.

    Raises:
        InvalidConfig: key ``samples``, with the estimate, the budget and the most samples that fit.
    """
    budget = memory_budget() if budget is None else budget
    per_sample = 8.0 * HELD_MATRICES * nv * nv
    if samples * per_sample <= budget:
        return
    fits = int(budget // per_sample)
    raise InvalidConfig(
        "samples",
        f"{samples} sampled states of a robot of {nv} joints need about {samples * per_sample / 2**30:.3g} GiB "
        f"for their M and C matrices, more than the budget of {budget / 2**30:.3g} GiB: use --samples {fits} or fewer",
    )


#: Default number of sampled states of the Sec. 2 property checks.
PROPERTY_SAMPLES = 500
#: Default number of sampled states of the closed-form comparison (two-link arm).
CLOSED_FORM_SAMPLES = 1000


def check_robot(
    robot: Robot,
    *,
    samples: int | None = None,
    seed: int = 0,
    paper_params: bool | None = None,
    plant: Plant | None = None,
    times: np.ndarray | None = None,
) -> CheckReport:
    """Run the cross-checks on a robot: the Sec. 2 properties, then the closed form if asked.

    Args:
        robot: the loaded robot.
        samples: number of sampled states; default 500 for the properties and 1000
            for the closed-form rows.
        seed: random seed.
        paper_params: compare with the paper's closed form and Table 1; default: only
            for the paper's arm loaded by name.
        plant: a plant of that robot: adds the rows of (2.4) friction and (2.6) disturbance.
        times: the time grid [s] of the disturbance's bound (default: 10 s at 0.5 ms).

    Raises:
        InvalidConfig: ``paper_params`` for a robot that is not a two-joint arm, or more samples than the
            memory budget holds for this robot (:func:`check_memory`).
    """
    if paper_params is None:
        paper_params = robot.is_paper_arm
    if paper_params and (robot.nq != 2 or robot.nv != 2):
        raise InvalidConfig(
            "paper_params",
            f"the closed form is the two-link arm's: expected nq = nv = 2, got nq={robot.nq}, nv={robot.nv}",
        )
    n_props = PROPERTY_SAMPLES if samples is None else samples
    n_closed = CLOSED_FORM_SAMPLES if samples is None else samples
    check_memory(n_props, robot.nv)
    report = CheckReport(
        robot=robot.name, samples=n_props, seed=seed, closed_form_samples=n_closed if paper_params else None
    )
    report.rows.extend(property_rows(robot, samples=n_props, seed=seed))
    if plant is not None:
        states = sample_states(plant.robot, n_props, seed)
        grid = np.arange(20_001) * 5e-4 if times is None else np.asarray(times, dtype=float)
        report.rows.extend(plant_rows(plant, states, grid))
    if paper_params:
        report.rows.extend(closed_form_rows(robot, samples=n_closed, seed=seed))
    return report
