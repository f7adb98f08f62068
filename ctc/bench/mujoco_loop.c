/* The paper run's computed-torque loop in MuJoCo's C API: the benchmark's MuJoCo anchors, as a shared library.
 *
 * Built by ctc/bench/mujoco_c.py at bench time (the C compiler the kernel needs, against the `mujoco` wheel's
 * include/ and libmujoco: the very library the Python bindings loaded, so mjcb_control is one global), called
 * through ctypes on the MjModel / MjData of the bindings (their `_address`), in the benchmark's own process.
 * Control law (eqs. 2, 4), diagonal gains read from d->userdata (kp: [0, nv), kd: [nv, 2 nv)):
 *   y = a_des[j] + kd (v_des[j] - v) + kp (q_des[j] - q),  j = round(2 t / dt)  (the half-step grid of ctc)
 *
 * tight (the anchor):  tau = mj_mulM(M, y) + qfrc_bias, from the stage's own forward pass (mjcb_control runs
 *                      after the velocity stage: M and the bias of that state are there, nothing is recomputed);
 *     continuous: at each of the four RK4 stages (ctc_mj_control, also mujoco.rollout's callback);
 *     sampled:    at the step's first stage only, then held over the other three (1 ms zero-order hold);
 * loose (the first anchor, kept for continuity): tau = mj_inverse(q, v, qacc = y),
 *     sampled:    on the stepping mjData before mj_step (which recomputes every stage from qpos, qvel);
 *     continuous: mj_inverse on a second mjData at each RK4 stage.
 * The desired samples (q_des, v_des, a_des: rows x nv each, row-major, rows = 2 N + 1) are the caller's arrays,
 * set once by ctc_mj_set_desired and read, never copied.
 */
#include <mujoco/mujoco.h>

#include <math.h>

#define CTC_MJ_MAX_NV 256

static const double *q_des_, *v_des_, *a_des_;
static long rows_;
static int nv_;
static double dt_;
static int held_;      /* sampled, tight: this step's torque was computed at its first stage */
static mjData* inv_;   /* loose, continuous: the second mjData of mj_inverse */

int ctc_mj_max_nv(void) { return CTC_MJ_MAX_NV; }

/* The desired samples on the half-step grid (not copied: they must outlive the runs). */
void ctc_mj_set_desired(const double* q, const double* v, const double* a, long rows, int nv, double dt) {
  q_des_ = q;
  v_des_ = v;
  a_des_ = a;
  rows_ = rows;
  nv_ = nv;
  dt_ = dt;
}

/* y = a_des[j] + kd (v_des[j] - v) + kp (q_des[j] - q) at the stage's time (nv <= CTC_MJ_MAX_NV). */
static void law(const mjData* d, mjtNum* y) {
  const long j = lround(2.0 * d->time / dt_);
  const double *qd = q_des_ + j * nv_, *vd = v_des_ + j * nv_, *ad = a_des_ + j * nv_;
  const mjtNum *kp = d->userdata, *kd = d->userdata + nv_;
  for (int i = 0; i < nv_; ++i) y[i] = ad[i] + kd[i] * (vd[i] - d->qvel[i]) + kp[i] * (qd[i] - d->qpos[i]);
}

/* tau = M y + bias on the stage's forward pass, written as qfrc_applied. */
static void tight_torque(const mjModel* m, mjData* d) {
  mjtNum y[CTC_MJ_MAX_NV];
  law(d, y);
  mj_mulM(m, d, d->qfrc_applied, y);
  mju_addTo(d->qfrc_applied, d->qfrc_bias, m->nv);
}

/* Continuous control, tight: the torque of every RK4 stage. mujoco.rollout's closed-loop callback too. */
void ctc_mj_control(const mjModel* m, mjData* d) { tight_torque(m, d); }

/* Sampled control, tight: the torque of the step's first stage, held over the others. */
static void sampled_control(const mjModel* m, mjData* d) {
  if (!held_) {
    tight_torque(m, d);
    held_ = 1;
  }
}

/* Continuous control, loose: mj_inverse of the stage's state on the second mjData. */
static void loose_control(const mjModel* m, mjData* d) {
  mju_copy(inv_->qpos, d->qpos, m->nq);
  mju_copy(inv_->qvel, d->qvel, m->nv);
  inv_->time = d->time;
  mju_copy(inv_->userdata, d->userdata, m->nuserdata);
  law(inv_, inv_->qacc);
  mj_inverse(m, inv_);
  mju_copy(d->qfrc_applied, inv_->qfrc_inverse, m->nv);
}

/* Run n steps from (q0, v0) at t = 0 with the gains kp, kd (nv each), tight or loose, continuous or sampled.
 * Returns 0, or -1 when the model or the desired samples do not fit (nv, userdata, rows < 2 n + 1). */
int ctc_mj_run(const mjModel* m, mjData* d, const double* q0, const double* v0, const double* kp, const double* kd,
               long n, int continuous, int tight) {
  if (m->nv != nv_ || m->nq != nv_ || nv_ > CTC_MJ_MAX_NV || m->nuserdata < 2 * nv_ || rows_ < 2 * n + 1) return -1;
  mj_resetData(m, d);
  mju_copy(d->qpos, q0, nv_);
  mju_copy(d->qvel, v0, nv_);
  mju_copy(d->userdata, kp, nv_);
  mju_copy(d->userdata + nv_, kd, nv_);
  mjfGeneric before = mjcb_control;
  if (tight && continuous) {
    mjcb_control = ctc_mj_control;
    for (long k = 0; k < n; ++k) mj_step(m, d);
  } else if (tight) {
    mjcb_control = sampled_control;
    for (long k = 0; k < n; ++k) {
      held_ = 0;
      mj_step(m, d);
    }
  } else if (continuous) {
    inv_ = mj_makeData(m);
    mjcb_control = loose_control;
    for (long k = 0; k < n; ++k) mj_step(m, d);
    mj_deleteData(inv_);
    inv_ = 0;
  } else {
    mjcb_control = 0;
    for (long k = 0; k < n; ++k) {
      law(d, d->qacc);
      mj_inverse(m, d);
      mju_copy(d->qfrc_applied, d->qfrc_inverse, m->nv);
      mj_step(m, d);
    }
  }
  mjcb_control = before;
  return 0;
}
