"""The exported folder's ``README.md`` and ``CMakeLists.txt``: the law, units, joint order, provenance, use."""

from __future__ import annotations

import numpy as np

from ctc.export.law import ExportedLaw, model_parameters

__all__ = ["cmake_text", "readme_text"]

_LAWS = {
    "ctc": "tau = M(q) (a_des + K_d e_dot + K_p e) + C(q, v) v + G(q), computed as one RNEA pass "
    "RNEA(q, v, a_des + K_d e_dot + K_p e) (the paper's eqs. 2 and 4)",
    "feedforward": "tau = RNEA(q_des, v_des, a_des) + M_0 (K_p e + K_d e_dot), M_0 = M(q_ref)",
    "pd": "tau = M_0 K_p e + M_0 K_d e_dot, M_0 = M(q_ref)",
    "pd_gravity": "tau = M_0 K_p e + M_0 K_d e_dot + G(q), M_0 = M(q_ref)",
    "adaptive": "s = e_dot + Lambda e, v_r = v_des + Lambda e, a_r = a_des + Lambda e_dot; "
    "tau = Y(q, v, v_r, a_r) phi_hat + diag(armature) a_r + K_D s; d(phi_hat)/dt = Gamma Y^T s "
    "(Slotine & Li 1987; Y the regressor of the standard inertial parameters)",
    "task_space": "tau = RNEA(q, v, qdd*), qdd* = J_S^+ (a* - S Jdot v) + (I - J_S^+ J_S) qdd_0 (below)",
}

#: The task-space law, step by step (README section "The task").
_TASK_LAW = """With the frame's world placement (p, R), its velocity nu = (pdot, omega) = J v and its Jacobian J
(6 x nv), both LOCAL_WORLD_ALIGNED, Jdot v its classical acceleration at qdd = 0, and S the selection of
the task axes (m rows):

    e       = S [p_des - p; log3(R_des R^T)]            (log3: Pinocchio's, the rotation vector [rad])
    e_dot   = S (nu_des - nu)
    a*      = S nudot_des + K_d e_dot + K_p e
    qdd_0   = a_des + K_d0 (v_des - v) + K_p0 (q_des (-) q)       (the null-space posture)
    J_S     = S J,  J_S^+ = J_S^T (J_S J_S^T + lambda^2 I)^-1
    lambda^2 = 0 when sigma_min(J_S)^2 >= eps^2, else eps^2 - sigma_min(J_S)^2
    qdd*    = J_S^+ (a* - S Jdot v - J_S qdd_0) + qdd_0
    tau     = RNEA(q, v, qdd*)"""

_COMPENSATION = {
    "model": "plus F(v) = F_v v + F_c tanh(v / eps), the controller model's friction at the measured velocity",
    "desired": "plus F(v_des) = F_v v_des + F_c tanh(v_des / eps), the controller model's friction at the desired "
    "velocity",
    "none": "no friction compensation",
}


def _matrix(m: np.ndarray) -> str:
    rows = [", ".join(repr(float(x)) for x in row) for row in np.asarray(m)]
    return "[" + "; ".join(rows) + "]"


def _diagonal_or_matrix(m: np.ndarray) -> str:
    m = np.asarray(m)
    if np.count_nonzero(m - np.diag(np.diag(m))) == 0:
        return "diag(" + ", ".join(repr(float(x)) for x in np.diag(m)) + ")"
    return _matrix(m)


def _units(law: ExportedLaw) -> str:
    lines = ["| index | q entries | v, tau | units (q, v, a_des, tau) |", "|---|---|---|---|"]
    model = law.model
    for j in range(1, model.njoints):
        joint = model.joints[j]
        iq, iv = joint.idx_q, joint.idx_v
        qn = ", ".join(law.q_names[iq : iq + joint.nq])
        prismatic = law.prismatic[iv]
        units = "m, m/s, m/s^2, N" if prismatic else "rad, rad/s, rad/s^2, N m"
        if joint.nq == 2:
            units = "cos, sin (unitless); rad/s, rad/s^2, N m"
        qi = f"{iq}" if joint.nq == 1 else f"{iq}, {iq + 1}"
        lines.append(f"| q[{qi}], v[{iv}] | {qn} | {law.v_names[iv]} | {units} |")
    return "\n".join(lines)


def _provenance(law: ExportedLaw) -> list[str]:
    p = law.provenance
    out = [
        f"- robot: `{p.robot}`; the controller's model: `{p.source}`",
        f"- URDF SHA-256: `{p.urdf_sha256}`" if p.urdf_sha256 else "- URDF SHA-256: none (no file behind the model)",
    ]
    if p.plant_source:
        out.append(
            f"- the plant of the run was `{p.plant_source}` (the controller's model differs: identified or mismatched)"
        )
    if p.payload:
        out.append(
            f"- payload on the run's plant: {list(p.payload)} (in the law only if the controller's model holds it)"
        )
    else:
        out.append("- payload: none in the run")
    if p.perturbation:
        out.append(f"- the run's plant was perturbed: {p.perturbation} (the law keeps the controller's model)")
    if p.config:
        out.append(f"- exported from the run config `{p.config}`")
    return out


def _task_section(law: ExportedLaw) -> str:
    """The README's section on the task (frame, axes, gains, x_des layout), empty for a joint-space law."""
    task = law.task
    if task is None:
        return ""
    axes = ", ".join(task.axis_names)
    return f"""
## The task

{_TASK_LAW}

- frame: `{task.frame}` of the controller's model (its placement on its joint is a constant of `ctc_law.c`)
- task: {task.task}; the axes (CTC_LAW_TASK_AXES = {task.m}): {axes} (x, y, z of p [m]; rx, ry, rz of the
  rotation vector [rad]), in the world frame
- K_p [1/s^2] = {_diagonal_or_matrix(task.kp)} (the task axes)
- K_d [1/s] = {_diagonal_or_matrix(task.kd)}
- K_p0 [1/s^2] = {_diagonal_or_matrix(law.kp)} (the posture, every joint)
- K_d0 [1/s] = {_diagonal_or_matrix(law.kd)}
- eps = {task.threshold!r} (sigma_min(J_S), computed by Jacobi rotations on J_S J_S^T, below which the
  pseudo-inverse is damped)

The frame's target `x_des` is 24 doubles, in the world frame:

| x_des | what | units |
|---|---|---|
| [0..2] | p_des, the frame's position | m |
| [3..11] | R_des, its orientation, row-major (R_des[i][j] = x_des[3 + 3 i + j]) | - |
| [12..17] | nu_des = (pdot_des, omega_des) | m/s, rad/s |
| [18..23] | nudot_des = (pddot_des, omegadot_des) | m/s^2, rad/s^2 |

q_des, v_des, a_des are the null-space posture q_0 (ctc's runs: the initial configuration, at rest).
`ctc_law_torque` and `ctc_law_step` return `CTC_LAW_ERROR_NEEDS_TARGET` (-3) for this law: call
`ctc_law_task_torque` and `ctc_law_task_step`, which take x_des too.
"""


def readme_text(law: ExportedLaw) -> str:
    """The README of an exported law: what it computes, in which units and order, from which model, how to call it."""
    f = law.friction
    params = model_parameters(law)
    table = "\n".join(f"| {name} | {float(value)!r} |" for name, value in params)
    velocity = (
        "the filtered backward difference of the measured q: est += alpha ((q (-) q_prev) / T - est), alpha = "
        f"{law.filter_gain!r}, started on the v given at the first call (later v are not used)"
        if law.velocity == "difference"
        else "the v given (measured)"
    )
    step = [
        f"1. velocity: {velocity};",
        "2. the law below at (q, velocity, q_des, v_des, a_des"
        + (", x_des)" if law.task else ")")
        + (" and the estimates phi_hat;" if law.adaptation else ";"),
    ]
    if law.adaptation is not None:
        step.append("3. phi_hat += T Gamma Y^T s (forward Euler over the period);")
    step.append(
        f"{len(step) + 1}. the command comes out {law.delay} period(s) later (the line starts full of the first "
        "command)."
        if law.delay
        else f"{len(step) + 1}. tau = the command (no delay)."
    )
    adaptive = []
    if law.adaptation is not None:
        a = law.adaptation
        adaptive = [
            f"- Lambda [1/s] = {_diagonal_or_matrix(a.lambda_)}",
            f"- K_D [N m s/rad] = {_diagonal_or_matrix(a.damping)}",
            f"- Gamma = {_diagonal_or_matrix(a.gamma)}",
            "- phi_hat(0): the model's parameters (table below); `ctc_law_estimates(s)` reads phi_hat "
            f"({law.n_parameters} values)",
        ]
    friction = (
        f" (F_v = {f.viscous.tolist()}, F_c = {f.coulomb.tolist()}, eps = {f.smoothing!r})"
        if law.compensation != "none"
        else ""
    )
    timing = (
        f"T = {law.period!r} s, the run's control period"
        if law.sampled
        else f"T = {law.period!r} s, the simulator's step (the run was under continuous control)"
    )
    task = law.task is not None
    errors = (
        "The frame's error linearised (the task below; q_des, v_des, a_des: the null-space posture):"
        if task
        else "With e = q_des (-) q (the difference on the configuration manifold: a continuous joint's angle\n"
        "difference) and e_dot = v_des - v:"
    )
    gains = (
        "" if task else f"- K_p [1/s^2] = {_diagonal_or_matrix(law.kp)}\n- K_d [1/s] = {_diagonal_or_matrix(law.kd)}\n"
    )
    x_arg, prefix = ("x_des, ", "ctc_law_task_") if task else ("", "ctc_law_")
    at_phi0 = " (the adaptive law at phi_hat(0))" if law.adaptation is not None else ""
    return f"""# ctc_law: the `{law.kind}` control law of `{law.provenance.robot}`, exported by ctc

Written by `ctc export`; do not edit, export again. C99, libm only, no allocation, no global mutable
state: every function is reentrant and thread-safe (one `ctc_law_state` per loop). Builds with
`-std=c99 -Wall -Wextra -Werror -pedantic` (`CMakeLists.txt`: the static library `ctc_law`).

## The law

{errors}

    {_LAWS[law.kind]}

{_COMPENSATION[law.compensation]}{friction}.

{gains}{"- M_0 [kg m^2] = " + _matrix(law.m0) if law.kind in ("feedforward", "pd", "pd_gravity") else ""}
{chr(10).join(adaptive)}
{_task_section(law)}
M(q), C(q, v), G(q) and RNEA are those of the controller's model (Pinocchio's conventions, the
model's armature in M; its numbers are constants of `ctc_law.c`).

`{prefix}torque(q, v, q_des, v_des, a_des, {x_arg}tau)` is this law alone{at_phi0}.
`{prefix}step(s, t, q, v, q_des, v_des, a_des, {x_arg}tau)` is one control period, {timing}:

{chr(10).join(step)}

Both return 0, `CTC_LAW_ERROR_NON_FINITE_INPUT` (-1: an input is NaN or infinite; nothing is computed,
the state is unchanged) or `CTC_LAW_ERROR_NON_FINITE_TORQUE` (-2: the torque is not finite). `t` [s]
is checked but the law does not depend on it. The torque limit and an actuator's lag belong to the
drive, not to this law: clamp tau there.

## Units and joint order

q has CTC_LAW_NQ = {law.nq} entries, v, v_des, a_des and tau CTC_LAW_NV = {law.nv}; SI units per joint:

{_units(law)}

## Provenance

{chr(10).join(_provenance(law))}
- the controller model's standard inertial parameters (about each joint frame, Pinocchio's order):

| parameter | value (kg, kg m, kg m^2) |
|---|---|
{table}

## Use in a fixed-rate loop

```c
#include "ctc_law.h"
static double buffer[CTC_LAW_STATE_DOUBLES];          /* or malloc(ctc_law_state_size()) */
ctc_law_state *s = (ctc_law_state *)buffer;
ctc_law_init(s);
for (;;) {{                                           /* every CTC_LAW_PERIOD seconds */
  read_joints(q, v);                                  /* measured, in the order above */
  desired(t, q_des, v_des, a_des);
  if (ctc_law_step(s, t, q, v, q_des, v_des, a_des, tau) != 0) stop_drives();
  else write_torques(tau);
  wait_next_period();
}}
```

## Use in a ros2_control controller

- `on_configure`: allocate the state once (`malloc(ctc_law_state_size())`, or a member
  `double buffer[CTC_LAW_STATE_DOUBLES]`), claim the `effort` command interfaces and the `position`
  and `velocity` state interfaces of the joints, in the order above.
- `on_activate`: `ctc_law_init(s)` (a fresh filter, delay line and estimates at each activation).
- `update(time, period)`: read q, v from the state interfaces, the desired q, v, a from the
  trajectory, call `ctc_law_step(s, time.seconds(), q, v, q_des, v_des, a_des, tau)`, write tau to the
  effort interfaces; return `controller_interface::return_type::ERROR` on a negative code. Run the
  controller manager at 1 / CTC_LAW_PERIOD Hz: the velocity filter, the delay and the adaptation
  assume that period.
- `ctc_law_torque` needs no state: use it where a stateless law is wanted (a feed-forward check,
  a Simulink S-function's output).

Check the export against a ctc run with `ctc export --check RUN_FOLDER`.
"""


def cmake_text(law: ExportedLaw) -> str:
    """The CMakeLists.txt: a static library ``ctc_law`` (C99, strict warnings, libm)."""
    return f"""# Written by ctc export (law {law.kind!r}): the static library ctc_law, C99, libm only.
cmake_minimum_required(VERSION 3.10)
project(ctc_law C)
add_library(ctc_law STATIC ctc_law.c)
set_target_properties(ctc_law PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(ctc_law PUBLIC ${{CMAKE_CURRENT_SOURCE_DIR}})
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(ctc_law PRIVATE -Wall -Wextra -Werror -pedantic -ffp-contract=off)
endif()
find_library(CTC_LAW_LIBM m)
if(CTC_LAW_LIBM)
  target_link_libraries(ctc_law PUBLIC ${{CTC_LAW_LIBM}})
endif()
"""
