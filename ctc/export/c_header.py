"""``ctc_law.h``: the ABI of an exported law (the issue's contract), with the law's sizes and constants."""

from __future__ import annotations

from ctc.export.c_text import literal
from ctc.export.law import ExportedLaw

__all__ = [
    "ERROR_NEEDS_TARGET",
    "ERROR_NON_FINITE_INPUT",
    "ERROR_NON_FINITE_TORQUE",
    "header_text",
    "state_doubles",
]

#: ``ctc_law_step`` / ``ctc_law_torque``: a non-finite input (nothing computed, the state unchanged).
ERROR_NON_FINITE_INPUT = -1
#: ... the torque computed is not finite (written; the state moved on).
ERROR_NON_FINITE_TORQUE = -2
#: ``ctc_law_step`` / ``ctc_law_torque`` of a task-space law: it needs the frame's target (nothing computed).
ERROR_NEEDS_TARGET = -3


def state_doubles(law: ExportedLaw) -> int:
    """Doubles a caller's buffer needs for one state: the arrays, and two more for the counter and padding."""
    n = 0
    if law.velocity == "difference":
        n += law.nq + law.nv
    n += (law.delay + 1) * law.nv if law.delay else 0
    n += law.n_parameters
    return n + 2


def _task_abi(law: ExportedLaw) -> str:
    """The task-space law's declarations: its axes, the layout of x_des, the two functions that take it."""
    task = law.task
    if task is None:
        return "#define CTC_LAW_TASK_AXES 0   /* 0: a joint-space law (no frame target) */\n"
    axes = ", ".join(task.axis_names)
    return f"""#define CTC_LAW_TASK_AXES {task.m}   /* task axes m: {axes} of frame '{task.frame}' */
#define CTC_LAW_TASK_TARGET_SIZE 24   /* doubles of x_des */
#define CTC_LAW_ERROR_NEEDS_TARGET ({ERROR_NEEDS_TARGET})   /* ctc_law_torque/step of a task law: use ctc_law_task_* */

/* The frame's target x_des, 24 doubles, world frame (LOCAL_WORLD_ALIGNED):
 *   x_des[0..2]   p_des [m]             the frame's position
 *   x_des[3..11]  R_des, row-major      its orientation (R_des[i][j] = x_des[3 + 3 i + j])
 *   x_des[12..17] nu_des  = (pdot_des [m/s], omega_des [rad/s])
 *   x_des[18..23] nudot_des = (pddot_des [m/s^2], omegadot_des [rad/s^2])
 * q_des, v_des, a_des are the null-space posture q_0 (and its velocity, acceleration: at rest, zeros). */

/* The pure task-space law (no state): tau = RNEA(q, v, qdd*) [+ friction comp.], qdd* = J_S^+ (a* - S Jdot v)
 * + (I - J_S^+ J_S) qdd_0 (README.md). Returns 0, or a negative code (non-finite input or torque). */
int    ctc_law_task_torque(const double *q, const double *v, const double *q_des, const double *v_des,
                           const double *a_des, const double *x_des, double *tau);
/* One control period of the task-space law: as ctc_law_step (the velocity estimate from q, the delay line),
 * with the frame's target x_des of this period. */
int    ctc_law_task_step(ctc_law_state *s, double t, const double *q, const double *v, const double *q_des,
                         const double *v_des, const double *a_des, const double *x_des, double *tau);
"""


def header_text(law: ExportedLaw) -> str:
    """The text of ``ctc_law.h``: the ABI of the issue, with the law's sizes and constants."""
    names = ", ".join(law.v_names)
    qnames = ", ".join(law.q_names)
    task = law.task is not None
    step_note = "\n * This task-space law: CTC_LAW_ERROR_NEEDS_TARGET, call ctc_law_task_step." if task else ""
    pure = (
        "This task-space law: returns CTC_LAW_ERROR_NEEDS_TARGET, call ctc_law_task_torque."
        if task
        else "The pure law (no state): tau = M(q) (a_des + Kd e_dot + Kp e) + C(q, v) v + G(q) [+ friction comp.]"
    )
    needs = (
        "\n * A task-space law: ctc_law_step and ctc_law_torque return CTC_LAW_ERROR_NEEDS_TARGET; call\n"
        " * ctc_law_task_step and ctc_law_task_torque with the frame's target x_des (below)."
        if law.task is not None
        else ""
    )
    return f"""/* ctc_law.h: the control law exported by ctc (ctc export); do not edit, export again.
 *
 * Law {law.kind!r}. Joint order of v, v_des, a_des, tau (nv = {law.nv}): {names}.
 * Configuration order of q, q_des (nq = {law.nq}): {qnames}.
 * Units: SI per joint (rad, rad/s, rad/s^2, N m; prismatic: m, m/s, m/s^2, N). See README.md.
 * C99, libm only, no allocation, no global mutable state: every function is reentrant and thread-safe
 * (one ctc_law_state per control loop).{needs} */
#ifndef CTC_LAW_H
#define CTC_LAW_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {{
#endif

#define CTC_LAW_NQ {law.nq}   /* configuration size */
#define CTC_LAW_NV {law.nv}   /* velocity size = number of torques */
#define CTC_LAW_NP {law.n_parameters}   /* adaptive estimates (0: not an adaptive law) */
#define CTC_LAW_PERIOD {literal(law.period)}   /* control period T of ctc_law_step [s] */
#define CTC_LAW_FILTER_GAIN {literal(law.filter_gain)}   /* alpha of the velocity estimate's low-pass */
#define CTC_LAW_DELAY_PERIODS {law.delay}   /* command delay inside ctc_law_step [periods] */
#define CTC_LAW_DIFFERENCE_VELOCITY {1 if law.velocity == "difference" else 0}   /* 1: v estimated from q */
#define CTC_LAW_STATE_DOUBLES {state_doubles(law)}   /* a double buffer this long holds a ctc_law_state */
#define CTC_LAW_ERROR_NON_FINITE_INPUT ({ERROR_NON_FINITE_INPUT})   /* nothing computed, state unchanged */
#define CTC_LAW_ERROR_NON_FINITE_TORQUE ({ERROR_NON_FINITE_TORQUE})   /* tau written but not finite */

typedef struct ctc_law_state ctc_law_state;      /* delay buffer, filters, adaptive estimates */

/* Bytes of one state: allocate it once (or use a double buffer of CTC_LAW_STATE_DOUBLES). */
size_t ctc_law_state_size(void);
/* Start a state: no period done, estimates at their initial values, the filter and delay line empty. */
void   ctc_law_init(ctc_law_state *s);
/* One control period: measured q, v; desired q, v, a; returns 0, or a negative code (non-finite input).{step_note} */
int    ctc_law_step(ctc_law_state *s, double t, const double *q, const double *v,
                    const double *q_des, const double *v_des, const double *a_des, double *tau);
/* {pure} */
int    ctc_law_torque(const double *q, const double *v, const double *q_des, const double *v_des,
                      const double *a_des, double *tau);
/* The adaptive law's estimates (CTC_LAW_NP values, the README's order), NULL for the other laws. */
const double *ctc_law_estimates(const ctc_law_state *s);

{_task_abi(law)}
#ifdef __cplusplus
}}
#endif

#endif /* CTC_LAW_H */
"""
