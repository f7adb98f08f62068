/* The paper run's computed-torque loop in MuJoCo's C API: the benchmark's strongest MuJoCo anchor.
 *
 * Built by ctc/bench/mujoco_c.py at bench time (the C compiler the kernel needs, against the `mujoco`
 * wheel's include/ and libmujoco), run on the MJCF of ctc/bench/mujoco.py. The same two loops as
 * mujoco_loop() there, without Python:
 *   sampled:    qfrc_applied = mj_inverse(q_k, v_k, qacc = y_k), held by mj_step's four RK4 stages;
 *   continuous: mjcb_control sets qfrc_applied = mj_inverse(stage q, v, qacc = y) at each RK4 stage, on a
 *               second mjData (stage time t -> desired sample 2 t / dt);
 * with y = a_des + K_d (v_des - v) + K_p (q_des - q) (eqs. 2, 4).
 *
 * Usage: mujoco_loop MODEL.xml SAMPLES.bin N DT CONTINUOUS(0|1)
 *   SAMPLES.bin: float64, q_des, v_des, a_des on the half-step grid ((2N+1) x nv each, row-major), then K_p, K_d
 *   (nv x nv each). Prints one line: the loop's wall time [s], then the final qpos and qvel (%.17g).
 */
#include <mujoco/mujoco.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static int nv_;
static double dt_;
static const double *q_des_, *v_des_, *a_des_, *kp_, *kd_;
static mjData* inv_;

/* qacc = a_des[j] + kd (v_des[j] - v) + kp (q_des[j] - q) */
static void law(const mjtNum* q, const mjtNum* v, long j, mjtNum* qacc) {
  const double *qd = q_des_ + j * nv_, *vd = v_des_ + j * nv_, *ad = a_des_ + j * nv_;
  for (int i = 0; i < nv_; ++i) {
    double y = ad[i];
    for (int k = 0; k < nv_; ++k) y += kd_[i * nv_ + k] * (vd[k] - v[k]);
    for (int k = 0; k < nv_; ++k) y += kp_[i * nv_ + k] * (qd[k] - q[k]);
    qacc[i] = y;
  }
}

/* Continuous control: the torque of the stage's state, computed on the second mjData. */
static void control(const mjModel* m, mjData* d) {
  const long j = lround(2.0 * d->time / dt_);
  mju_copy(inv_->qpos, d->qpos, m->nq);
  mju_copy(inv_->qvel, d->qvel, m->nv);
  law(d->qpos, d->qvel, j, inv_->qacc);
  mj_inverse(m, inv_);
  mju_copy(d->qfrc_applied, inv_->qfrc_inverse, m->nv);
}

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char** argv) {
  if (argc != 6) {
    fprintf(stderr, "usage: %s MODEL.xml SAMPLES.bin N DT CONTINUOUS\n", argv[0]);
    return 2;
  }
  char error[1000] = "";
  mjModel* m = mj_loadXML(argv[1], NULL, error, sizeof error);
  if (!m) {
    fprintf(stderr, "mj_loadXML: %s\n", error);
    return 1;
  }
  const long n = atol(argv[3]);
  dt_ = atof(argv[4]);
  const int continuous = atoi(argv[5]);
  nv_ = m->nv;
  const long rows = 2 * n + 1, count = 3 * rows * nv_ + 2 * nv_ * nv_;
  double* samples = malloc(sizeof(double) * count);
  FILE* f = fopen(argv[2], "rb");
  if (!f || !samples || fread(samples, sizeof(double), count, f) != (size_t)count) {
    fprintf(stderr, "%s: expected %ld doubles\n", argv[2], count);
    return 1;
  }
  fclose(f);
  q_des_ = samples;
  v_des_ = q_des_ + rows * nv_;
  a_des_ = v_des_ + rows * nv_;
  kp_ = a_des_ + rows * nv_;
  kd_ = kp_ + nv_ * nv_;
  mjData* d = mj_makeData(m);
  inv_ = mj_makeData(m);
  mju_copy(d->qpos, q_des_, nv_);
  mju_copy(d->qvel, v_des_, nv_);
  const double start = now();
  if (continuous) {
    mjcb_control = control;
    for (long k = 0; k < n; ++k) mj_step(m, d);
    mjcb_control = NULL;
  } else {
    for (long k = 0; k < n; ++k) {
      law(d->qpos, d->qvel, 2 * k, d->qacc);
      mj_inverse(m, d);
      mju_copy(d->qfrc_applied, d->qfrc_inverse, m->nv);
      mj_step(m, d);
    }
  }
  const double seconds = now() - start;
  printf("%.17g", seconds);
  for (int i = 0; i < m->nq; ++i) printf(" %.17g", d->qpos[i]);
  for (int i = 0; i < m->nv; ++i) printf(" %.17g", d->qvel[i]);
  printf("\n");
  mj_deleteData(inv_);
  mj_deleteData(d);
  mj_deleteModel(m);
  free(samples);
  return 0;
}
