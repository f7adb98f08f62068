// ctc.engines._kernel: the closed loop of the built-in controllers with the RK4 plant, compiled.
//
// The reference semantics are those of ctc/engines/python_loop.py, written in the same shape (Loop::run,
// rk4_step, stage_torque); ctc/engines/kernel.py validates the inputs once and calls `run_batch` here. The
// models are the very pin.Model objects the Python side built
// (received by reference through Pinocchio's boost.python converters, no copy); each case gets its
// own pin::Data, so cases run on several threads with the GIL released. The desired arrays are read and
// the record arrays (allocated by ctc/engines/kernel.py) written in place, through the buffer protocol: cases
// that share a desired grid share its memory, and each record row is written once.
//
// Loop (dt the step, N steps, grid arrays on the half-step grid t_j = j dt / 2, j = 0..2N; see python_loop.py for the
// full statement):
//   measured q_m = Q(q + noise[j]) (encoder steps), v_m = v or the low-passed difference of q_m (sampled control)
//   e = difference(Mc, q_m, q_des[j]), e_dot = v_des[j] - v_m
//   ctc:         tau = rnea(Mc, q_m, v_m, a_des[j] + kd e_dot + kp e)             (paper eqs. 2, 4)
//   feedforward: tau = rnea(Mc, q_des[j], v_des[j], a_des[j]) + m0 (kp e + kd e_dot)
//   pd:          tau = m0 (kp e + kd e_dot);  pd_gravity: + g_Mc(q_m)
//   adaptive:    s = e_dot + L e, v_r = v_des[j] + L e, a_r = a_des[j] + L e_dot (Slotine & Li 1987),
//                tau = Y(q_m, v_m, v_r, a_r) phi + armature a_r + K_D s, phi_dot = Gamma Y^T s; phi a state:
//                RK4 with (q, v) under continuous control, forward Euler over the period under sampled control
//   task_space:  e = S (p_des - p, log3(R_des R^T)), e_dot = S (nu_des - nu), a* = S dnu_des + kd_x e_dot + kp_x e
//                (the frame's pose, LOCAL_WORLD_ALIGNED velocity nu = J v, classical acceleration J v_dot + Jdot v),
//                qdd0 = a_des[j] + kd (v_des[j] - v_m) + kp (q_des[j] - q_m) (the posture, in the null space),
//                tau = rnea(Mc, q_m, v_m, J+ (a* - S Jdot v - J qdd0) + qdd0), J+ = J^T (J J^T + lambda^2 I)^-1 with
//                lambda^2 = eps^2 - sigma_min^2 below the threshold eps, else 0 (ctc/controller/task_space.py)
//   + F_c(v_m) or F_c(v_des[j]) (friction compensation "model" / "desired"; "none": nothing)
//   sampled control: the command of period p applied from period p + delay; clamped to the torque limit
//   plant (eq. 1): qdot = v, vdot = aba(P, q, v, tau_a - F(v) - tau_d), tau_a the (lagged) applied torque
//   continuous control: stage torques at (q_k, v_k, 2k), (q2, v2, 2k+1), (q3, v3, 2k+1), (q4, v4, 2k+2);
//   sampled control (hold m): tau(q_k, v_k, 2k) when k % m == 0, held over every stage of the step;
//   a step is cut into sub-steps where stiff terms need them (dry friction near a velocity reversal); or, with the
//   implicit friction step (ctc/plant/friction_step.py), such a step takes F(v) out of its stages: a0 = the rest's
//   acceleration at (q_k, v_k), v <- SDIRK2 of v' = a0 - M(q)^-1 F(v) over dt/2, RK4 of the rest minus a0, the same
//   half-step at q_{k+1} (balanced Strang splitting; FrictionSolver).
//   The desired arrays may hold the whole-step grid t_k = k dt only (N+1 rows; sampled control reads no other), and
//   the record every r-th row only (rows k = 0, r, 2r, ...); the run's statistics (max |v|, |tau|, |e|, rms e,
//   q's range) cover every step.

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/spatial/explog.hpp>

#include <Eigen/Eigenvalues>

#include <eigenpy/eigenpy.hpp>

#include <boost/python.hpp>

#include <Python.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <exception>
#include <iterator>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace ctc_kernel {

namespace bp = boost::python;
using Model = pinocchio::Model;
using Data = pinocchio::Data;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMap = Eigen::Map<const RowMat>;  // a numpy array read in place
using RowMapOut = Eigen::Map<RowMat>;     // a numpy array written in place

// The tables of names, exported to Python next to each other; ctc/engines/kernel.py checks at import that they
// equal the tables of ctc/engines/contract.py (CONTROLLER_KINDS, FRICTION_COMPENSATIONS, VELOCITY_ESTIMATES,
// KERNEL_STATUSES).
enum Controller { CTC = 0, FEEDFORWARD = 1, PD = 2, PD_GRAVITY = 3, ADAPTIVE = 4, TASK_SPACE = 5 };
const char* const CONTROLLER_KINDS[] = {"ctc", "feedforward", "pd", "pd_gravity", "adaptive", "task_space"};
enum Compensation { COMP_MODEL = 0, COMP_DESIRED = 1, COMP_NONE = 2 };
const char* const FRICTION_COMPENSATIONS[] = {"model", "desired", "none"};
enum Velocity { VEL_EXACT = 0, VEL_DIFFERENCE = 1 };
const char* const VELOCITY_ESTIMATES[] = {"exact", "difference"};
enum FrictionStepKind { STEP_SUBSTEP = 0, STEP_IMPLICIT = 1 };  // how the plant's friction is integrated
const char* const FRICTION_STEPS[] = {"substep", "implicit"};
enum ForwardDynamics { FD_ABA = 0, FD_CRBA = 1 };  // crba: M = crba, M a = u - nle by a dense Cholesky
const char* const FORWARD_DYNAMICS[] = {"aba", "crba"};
enum Status { COMPLETED = 0, NON_FINITE = 1, TAU_BOUND = 2, V_BOUND = 3, ERROR = 4, INTERRUPTED = 5 };
const char* const STATUS_NAMES[] = {"completed", "non_finite", "tau_bound", "v_bound", "error", "interrupted"};

// A step of a joint with dry friction counts as "near a velocity reversal" (and is sub-stepped) when
// |v_i| <= dt |a_i| + STICK_BAND eps: its velocity may cross the band where tanh(v / eps) is steep.
const double STICK_BAND = 4.0;

using VecRef = Eigen::Ref<const Vec>;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;

// A frame's desired motion at one stage (task_space): position [m], rotation, velocity and acceleration (world-aligned).
struct TaskTarget {
  Vec3 p;
  Mat3 rot;
  Vec6 nu, dnu;
};

// A model's generated dynamics (ctc/engines/dynamics_writer.py): ctc_rnea(q, v, a, tau) and ctc_forward(q, v, u, acc), arrays
// of nv doubles; null: Pinocchio's algorithms.
using DynFn = void (*)(const double*, const double*, const double*, double*);
// The same on the cos and sin of the revolute joints' angles, given (ctc_rnea_trig(q, trig, v, a, tau),
// ctc_forward_trig(q, trig, v, u, acc)): cos q[k] at trig[2k], sin q[k] at trig[2k + 1].
using TrigFn = void (*)(const double*, const double*, const double*, const double*, double*);

// The cos and sin of the revolute joints' angles of the last configuration asked for, for the generated *_trig
// functions: a configuration asked for again (the law's RNEA and the plant's forward dynamics at one RK4 stage
// share it) reuses them. They are libm's sincos, the values the generated plain functions compute (gcc makes each
// cos/sin pair of theirs one sincos call), so a *_trig call gives the plain call's result bit for bit.
class TrigCache {
 public:
  TrigCache(std::vector<long> coordinates, long nq)
      : coordinates_(std::move(coordinates)), q_(static_cast<size_t>(nq)), trig_(2 * static_cast<size_t>(nq) + 1) {}

  const double* of(const double* q) {
    const size_t bytes = sizeof(double) * q_.size();
    if (!valid_ || std::memcmp(q, q_.data(), bytes) != 0) {  // bit for bit the same q: the same values
      for (long k : coordinates_) ::sincos(q[k], &trig_[2 * k + 1], &trig_[2 * k]);
      std::memcpy(q_.data(), q, bytes);
      valid_ = true;
    }
    return trig_.data();
  }

 private:
  std::vector<long> coordinates_;  // the entries k of q whose cos and sin are read
  std::vector<double> q_, trig_;
  bool valid_ = false;
};

// Joint friction F(v) = viscous v + coulomb tanh(v / eps), per joint (eq. 1, property 2.4).
struct Friction {
  Vec viscous, coulomb;  // (nv,) [N m s/rad | N s/m], [N m | N]
  double eps = 1.0;      // smoothing [rad/s | m/s]
  bool active = false;   // any coefficient non-zero

  // out_i = out_i + sign F_i(v), F_i = viscous_i v_i + coulomb_i tanh(v_i / eps) (the order of the Python loop)
  void add_to(const VecRef& v, double sign, Vec& out) const {
    for (long i = 0; i < v.size(); ++i) out[i] += sign * (viscous[i] * v[i] + coulomb[i] * std::tanh(v[i] / eps));
  }
};

// A control law: the kind, its gains, and the friction compensation of its model.
struct LawSpec {
  int kind;
  Mat kp, kd, m0;  // (nv, nv) [1/s^2], [1/s], [kg m^2]
  int compensation;
  Friction friction;  // the controller model's F (compensated at the measured or the desired velocity)
  // The adaptation (kind ADAPTIVE; empty otherwise): Lambda [1/s], K_D [N m s/rad] (nv, nv), Gamma (p, p), phi(0) (p,).
  Mat lambda, damping, gamma;
  Vec phi0;
  bool project = false;  // project each body's pseudo-inertia onto the PSD cone at every control instant
  // The task (kind TASK_SPACE; kp, kd are then the posture's): frame id, task axes among (x, y, z, rx, ry, rz),
  // K_p, K_d of the task (m, m) and the singular-value threshold of the damping.
  long frame = 0;
  std::vector<long> rows;
  Mat task_kp, task_kd;
  double threshold = 0.0;
};

// Each body's pseudo-inertia J = [[tr(I)/2 1 - I, h], [h^T, m]] of phi (10 per body: m, h, Ixx, Ixy, Iyy, Ixz,
// Iyz, Izz) projected onto the PSD cone (negative eigenvalues set to 0); bodies with J >= 0 are left untouched.
// The arithmetic of ctc/controller/adaptive.py's project_consistent.
inline void project_consistent(Vec& phi) {
  for (long b = 0; b + 10 <= phi.size(); b += 10) {
    Eigen::Matrix3d inertia;
    inertia << phi[b + 4], phi[b + 5], phi[b + 7], phi[b + 5], phi[b + 6], phi[b + 8], phi[b + 7], phi[b + 8], phi[b + 9];
    Eigen::Matrix4d j;
    j.topLeftCorner<3, 3>() = 0.5 * inertia.trace() * Eigen::Matrix3d::Identity() - inertia;
    j.topRightCorner<3, 1>() = phi.segment<3>(b + 1);
    j.bottomLeftCorner<1, 3>() = phi.segment<3>(b + 1).transpose();
    j(3, 3) = phi[b];
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(j);
    if (!(eig.eigenvalues()[0] < 0.0)) continue;
    const Eigen::Matrix4d vec = eig.eigenvectors();
    j = (vec * eig.eigenvalues().cwiseMax(0.0).asDiagonal()) * vec.transpose();
    const Eigen::Matrix3d sigma = j.topLeftCorner<3, 3>();
    inertia = sigma.trace() * Eigen::Matrix3d::Identity() - sigma;
    phi[b] = j(3, 3);
    phi.segment<3>(b + 1) = j.topRightCorner<3, 1>();
    phi[b + 4] = inertia(0, 0);
    phi[b + 5] = inertia(0, 1);
    phi[b + 6] = inertia(1, 1);
    phi[b + 7] = inertia(0, 2);
    phi[b + 8] = inertia(1, 2);
    phi[b + 9] = inertia(2, 2);
  }
}

// The friction sub-problem v' = a0 - M^-1 F(v) (q frozen) by the two-stage SDIRK of ctc/plant/friction_step.py, in the
// order of its friction_flow and solve_stage: gamma = 1 + 1/sqrt(2) (L-stable, R(z) > 0 for z < 0), each stage
// M (x - b) + c F(x) = 0 (c = h gamma) by Newton on M + c diag(F'(x)), a long step (max |dx| > eps) halved until
// r(x + s dx).dx <= eta |r(x).dx|, stopped after a whole step with max |dx| <= tol (eps + max |x|).
class FrictionSolver {
 public:
  static constexpr double GAMMA = 1.0 + 0.70710678118654752440;  // 1 + 1/sqrt(2), as friction_step.py's GAMMA
  static constexpr double NEWTON_TOL = 1e-13;
  static constexpr long MAX_NEWTON = 60;
  static constexpr long MAX_HALVINGS = 40;
  static constexpr double LINE_SEARCH_SLOPE = 1e-3;

  explicit FrictionSolver(long nv)
      : x1_(nv), b_(nv), shift_(nv), r_(nv), r_new_(nv), th_(nv), th_new_(nv), delta_(nv), x_new_(nv), d_(nv),
        jac_(nv, nv), llt_(nv) {}

  // out = v+ after h [s] from v (nv,), M (nv, nv) the inertia, a0 (nv,) the balance [rad/s^2].
  void flow(const Mat& m, const Vec& v, double h, const Friction& f, const Vec& a0, Vec& out) {
    const double c = h * GAMMA;
    shift_ = c * a0;
    b_ = v + shift_;
    x1_ = v;
    solve_stage(m, c, f, x1_);
    b_ = v + ((1.0 - GAMMA) / GAMMA) * (x1_ - v);
    b_ += shift_;
    out = x1_;
    solve_stage(m, c, f, out);
  }

 private:
  // r = M (x - b) + c F(x), th = tanh(x / eps)
  void residual(const Mat& m, double c, const Friction& f, const Vec& x, Vec& r, Vec& th) {
    for (long i = 0; i < x.size(); ++i) th[i] = std::tanh(x[i] / f.eps);
    d_ = x - b_;
    r.noalias() = m * d_;
    r += c * (f.viscous.cwiseProduct(x) + f.coulomb.cwiseProduct(th));
  }

  // x: the first guess, then the root of M (x - b_) + c F(x) = 0.
  void solve_stage(const Mat& m, double c, const Friction& f, Vec& x) {
    const double eps = f.eps;
    residual(m, c, f, x, r_, th_);
    for (long it = 0; it < MAX_NEWTON; ++it) {
      jac_ = m;
      for (long i = 0; i < x.size(); ++i)
        jac_(i, i) += c * (f.viscous[i] + f.coulomb[i] * (1.0 - th_[i] * th_[i]) / eps);  // M + c diag(F'(x))
      llt_.compute(jac_);
      delta_ = llt_.solve(r_);
      delta_ = -delta_;
      const double longest = delta_.size() ? delta_.cwiseAbs().maxCoeff() : 0.0;
      x_new_ = x + delta_;
      residual(m, c, f, x_new_, r_new_, th_new_);
      bool whole = true;
      if (longest > eps) {
        const double slope0 = std::abs(r_.dot(delta_));
        double s = 1.0;
        long halvings = 0;
        while (r_new_.dot(delta_) > LINE_SEARCH_SLOPE * slope0 && halvings < MAX_HALVINGS) {
          s *= 0.5;
          ++halvings;
          x_new_ = x + s * delta_;
          residual(m, c, f, x_new_, r_new_, th_new_);
        }
        whole = halvings == 0;
      }
      x = x_new_;
      r_.swap(r_new_);
      th_.swap(th_new_);
      if (whole && longest <= NEWTON_TOL * (eps + (x.size() ? x.cwiseAbs().maxCoeff() : 0.0))) break;
    }
  }

  Vec x1_, b_, shift_, r_, r_new_, th_, th_new_, delta_, x_new_, d_;
  Mat jac_;
  Eigen::LLT<Mat> llt_;
};

// One closed-loop run; the Python wrapper has checked every shape and value.
struct Case {
  LawSpec law;
  double dt;                   // [s]
  long n_steps;                // N
  long hold;                   // 0: continuous control; m >= 1: sampled, control period m dt
  long delay;                  // sampled: the command of period p is applied from period p + delay
  Vec q0, v0;                  // (nq,), (nv,)
  RowMap q_des, v_des, a_des;  // (2N+1, nq), (2N+1, nv), (2N+1, nv): the numpy arrays, read in place
  double tau_bound, v_bound;
  // The plant (eq. 1): friction, disturbance on the half-step grid, torque limit, actuator lag, sub-steps.
  Friction friction;
  RowMap disturbance;  // (2N+1, nv), or no rows: none
  Vec torque_limit;    // (nv,), or size 0: none
  double lag;          // first-order actuator time constant [s]; 0: none
  long substeps, stiff_substeps;
  int friction_step;  // STEP_SUBSTEP or STEP_IMPLICIT
  // The sensor: position noise on the half-step grid, encoder steps per dof, velocity estimate.
  RowMap noise;    // (2N+1, nv), or no rows: none
  Vec resolution;  // (nv,), or size 0: none
  int velocity;
  double alpha;         // gain of the velocity estimate's low-pass
  long* control;        // progress (written) and stop (read) flags, or null
  int forward_dynamics;  // FD_ABA, or FD_CRBA: M = crba, then M a = u - nle by Cholesky (faster for small nv)
  long every;            // record rows k = 0, every, 2 every, ...
  bool half;             // the desired arrays are on the half-step grid (2N+1 rows), else on the whole steps (N+1)
  DynFn plant_forward;   // the plant's generated forward dynamics, or null
  DynFn law_rnea;        // the controller model's generated RNEA, or null
  DynFn plant_forward_lanes;  // plant_forward of LANES cases per call (arrays lane-interleaved), or null
  TrigFn plant_forward_trig;  // plant_forward on the trig of q given (TrigCache), or null
  TrigFn law_rnea_trig;       // law_rnea likewise, or null (then each computes its own)
  std::vector<long> trig_coordinates;  // the entries of q whose cos and sin the two read
  // task_space: the frame's desired position (rows, 3), rotation (rows, 9, row-major), velocity and acceleration
  // (rows, 6) on the rows of q_des; no rows for the other laws.
  RowMap x_p, x_rot, x_v, x_a;

  long des_row(long k) const { return half ? 2 * k : k; }  // the desired sample of step k
};

// The record: N+1 rows in numpy arrays written in place; rows k = 0..n_valid-1 are valid (fewer on divergence,
// and then row n_valid holds the unhealthy state). The optional arrays have no rows when not asked for.
struct Record {
  RowMapOut q, v, tau, e, e_dot;          // (N+1, nq), (N+1, nv) x 4
  RowMapOut a, tau_cmd, q_meas, v_meas;   // (N+1, nv), (N+1, nv), (N+1, nq), (N+1, nv), optional
  RowMapOut phi;                          // (N+1, p): the estimates the newest command used, optional
  long n_valid = 0;      // rows written (and healthy)
  long steps = 0;        // healthy steps k = 0..steps-1 (the statistics cover them)
  int status = COMPLETED;
  std::string message;  // the C++ exception's, for status ERROR
  std::vector<long> saturated;  // per joint: steps whose applied command exceeded the torque limit
  // Over every healthy step: max |v|, max |tau| (applied), max |e|, sum of (e / max |e|)^2 (nv); min and max of q (nq).
  Vec v_max, tau_max, e_max, e_ssq, q_min, q_max;
  double seconds = 0.0;  // the loop's own wall time
};

// Relaxed atomic access to the progress/stop flags shared with Python (numpy int64 array of 2).
inline void publish_progress(long* control, long k) {
  if (control) __atomic_store_n(&control[0], k, __ATOMIC_RELAXED);
}
inline bool stop_requested(const long* control) { return control && __atomic_load_n(&control[1], __ATOMIC_RELAXED); }

// A position on the half-step grid: row i plus a fraction w in [0, 1) of the way to row i + 1.
struct GridPos {
  long i;
  double w;
};

// Stage c (0, 1 or 2 half sub-steps) of sub-step s of m in step k: 2k + (2s + c) / m half-steps.
inline GridPos grid_pos(long k, long s, long m, long c) {
  if (m == 1) return {2 * k + c, 0.0};
  const double f = double(2 * s + c) / double(m);
  const double fl = std::floor(f);
  return {2 * k + static_cast<long>(fl), f - fl};
}

// Row p of a grid array, linearly interpolated between rows at a fractional position.
inline void sample(const RowMap& a, GridPos p, Vec& out) {
  if (p.w == 0.0)
    out = a.row(p.i).transpose();
  else
    out = (a.row(p.i) + p.w * (a.row(p.i + 1) - a.row(p.i))).transpose();
}

// True when every joint's configuration is a vector space of its velocity (revolute and prismatic joints, about or
// along any axis): Pinocchio's integrate is q + v and its difference q1 - q0 there, computed so below (the same
// bits, without the visitor over each joint's variant).
inline bool flat_configuration(const Model& m) {
  static const char* const FLAT[] = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                                     "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"};
  for (long j = 1; j < m.njoints; ++j) {
    const std::string name = m.joints[j].shortname();
    if (std::none_of(std::begin(FLAT), std::end(FLAT), [&](const char* f) { return name == f; })) return false;
  }
  return true;
}

// q (+) v: pinocchio::integrate, or q + v on a flat configuration.
template <typename Q, typename V, typename Out>
inline void config_integrate(const Model& m, bool flat, const Q& q, const V& v, Out& out) {
  if (flat)
    out = q + v;
  else
    pinocchio::integrate(m, q, v, out);
}

// q1 (-) q0: pinocchio::difference, or q1 - q0 on a flat configuration.
template <typename Q0, typename Q1, typename Out>
inline void config_difference(const Model& m, bool flat, const Q0& q0, const Q1& q1, Out& out) {
  if (flat)
    out = q1 - q0;
  else
    pinocchio::difference(m, q0, q1, out);
}

// The control law of the built-in controllers: torque from the measured state (q, v) and the desired (q_des, v_des,
// a_des). Used by the loop below and by Python's one-call step (StepLaw, exposed as _kernel.ControlLaw).
class Law {
 public:
  Law(const Model& model, const LawSpec& spec)
      : model_(model), flat_(flat_configuration(model)), data_(model), spec_(spec), e_(model.nv), e_dot_(model.nv), y_(model.nv), s_(model.nv),
        vr_(model.nv), ar_(model.nv), vpm_(model.nv), zero_(Vec::Zero(model.nv)), armature_(model.armature),
        ys_(spec.phi0.size()), rate_(spec.phi0.size()), jac6_(6, model.nv) {
    const long m = static_cast<long>(spec.rows.size());
    jac_.resize(m, model.nv);
    jjt_.resize(m, m);
    for (Vec* x : {&te_, &ted_, &astar_, &rhs_, &sol_}) x->resize(m);
  }

  bool adaptive() const { return spec_.kind == ADAPTIVE; }
  bool task_space() const { return spec_.kind == TASK_SPACE; }
  const LawSpec& spec() const { return spec_; }
  // The controller model's generated RNEA in place of Pinocchio's (kinds ctc, feedforward, pd_gravity, task_space);
  // rnea_trig (or null): the same on the trig of q from the loop's cache, at q (not feedforward's q_des).
  void use_generated(DynFn rnea, TrigFn rnea_trig = nullptr, TrigCache* trig = nullptr) {
    rnea_fn_ = rnea;
    rnea_trig_ = trig ? rnea_trig : nullptr;
    trig_ = trig;
  }

  // tau = RNEA(q, v, a) of the controller model: generated (on the shared trig of q when it can) or Pinocchio's.
  void rnea_at(const VecRef& q, const VecRef& v, const Vec& a, Vec& tau) {
    if (rnea_trig_)
      rnea_trig_(q.data(), trig_->of(q.data()), v.data(), a.data(), tau.data());
    else if (rnea_fn_)
      rnea_fn_(q.data(), v.data(), a.data(), tau.data());
    else
      tau = pinocchio::rnea(model_, data_, q, v, a);
  }

  // The torque of a law without a state; an adaptive law's at its initial estimates phi(0) (the one-call step).
  void torque(const VecRef& q, const VecRef& v, const VecRef& q_des, const VecRef& v_des, const VecRef& a_des,
              Vec& tau) {
    if (spec_.kind == ADAPTIVE) {
      adaptive(q, v, q_des, v_des, a_des, spec_.phi0, tau, rate_);
      return;
    }
    if (spec_.kind == TASK_SPACE)
      throw std::invalid_argument("a task_space law takes the frame's desired motion: the loop calls it (task)");
    config_difference(model_, flat_, q, q_des, e_);  // (nv,) q_des - q
    e_dot_ = v_des - v;                            // (nv,)
    // Products accumulate in place (noalias: no temporaries in the loop), in the order written in the comments.
    switch (spec_.kind) {
      case CTC:
        y_ = a_des;  // y = (a_des + kd e_dot) + kp e, eq. (4)
        y_.noalias() += spec_.kd * e_dot_;
        y_.noalias() += spec_.kp * e_;
        rnea_at(q, v, y_, tau);  // eq. (2): M y + C v + G
        break;
      case FEEDFORWARD:
        if (rnea_fn_)
          rnea_fn_(q_des.data(), v_des.data(), a_des.data(), tau.data());
        else
          tau = pinocchio::rnea(model_, data_, q_des, v_des, a_des);  // M(q_des) a_des + C v_des + G(q_des)
        y_.noalias() = spec_.kp * e_;                               // + m0 (kp e + kd e_dot)
        y_.noalias() += spec_.kd * e_dot_;
        tau.noalias() += spec_.m0 * y_;
        break;
      default:
        y_.noalias() = spec_.kp * e_;  // tau = m0 (kp e + kd e_dot) [+ g(q)]
        y_.noalias() += spec_.kd * e_dot_;
        tau.noalias() = spec_.m0 * y_;
        if (spec_.kind == PD_GRAVITY && rnea_fn_) {
          rnea_at(q, zero_, zero_, vpm_);  // g(q) = RNEA(q, 0, 0)
          tau += vpm_;
        } else if (spec_.kind == PD_GRAVITY) {
          tau += pinocchio::computeGeneralizedGravity(model_, data_, q);
        }
    }
    compensate(v, v_des, tau);
  }

  // The Slotine-Li law at the estimates phi (p,): tau (nv,) and the estimates' rate phi_dot (p,), in the order of
  // ctc/controller/adaptive.py's adaptive_torque. Y by polarisation of Pinocchio's regressor (Christoffel-symmetric C):
  // Y(q, v, v_r, a_r) = Y(q, 0, a_r) + (Y(q, v + v_r, 0) - Y(q, v - v_r, 0)) / 4  (the gravity cancels in the
  // difference), as ctc/regressor.py's mixed_regressor.
  void adaptive(const VecRef& q, const VecRef& v, const VecRef& q_des, const VecRef& v_des, const VecRef& a_des,
                const Vec& phi, Vec& tau, Vec& phi_dot) {
    config_difference(model_, flat_, q, q_des, e_);  // (nv,) q_des - q
    e_dot_ = v_des - v;
    y_.noalias() = spec_.lambda * e_;  // L e
    s_ = e_dot_ + y_;                  // s = e_dot + L e
    vr_ = v_des + y_;                  // v_r = v_des + L e
    ar_ = a_des;                       // a_r = a_des + L e_dot
    ar_.noalias() += spec_.lambda * e_dot_;
    y_acc_ = pinocchio::computeJointTorqueRegressor(model_, data_, q, zero_, ar_);  // (nv, p) M a_r + G
    vpm_ = v + vr_;
    y_plus_ = pinocchio::computeJointTorqueRegressor(model_, data_, q, vpm_, zero_);  // h(v + v_r) + G
    vpm_ = v - vr_;
    const Mat& y_minus = pinocchio::computeJointTorqueRegressor(model_, data_, q, vpm_, zero_);  // h(v - v_r) + G
    y_reg_ = y_acc_ + 0.25 * (y_plus_ - y_minus);
    tau.noalias() = y_reg_ * phi;  // Y phi + armature a_r + K_D s
    tau += armature_.cwiseProduct(ar_);
    tau.noalias() += spec_.damping * s_;
    compensate(v, v_des, tau);
    ys_.noalias() = y_reg_.transpose() * s_;  // (p,)
    phi_dot.noalias() = spec_.gamma * ys_;   // Gamma Y^T s
  }

  // The task-space law at the measured state, the posture (q_des, v_des, a_des) and the frame's target x, in the order
  // of ctc/controller/task_space.py's task_torque.
  void task(const VecRef& q, const VecRef& v, const VecRef& q_des, const VecRef& v_des, const VecRef& a_des,
            const TaskTarget& x, Vec& tau) {
    const auto fid = static_cast<pinocchio::FrameIndex>(spec_.frame);
    const auto lwa = pinocchio::LOCAL_WORLD_ALIGNED;
    pinocchio::computeJointJacobians(model_, data_, q);
    pinocchio::forwardKinematics(model_, data_, q, v, zero_);
    const pinocchio::SE3& oMf = pinocchio::updateFramePlacement(model_, data_, fid);
    jac6_.setZero();
    pinocchio::getFrameJacobian(model_, data_, fid, lwa, jac6_);  // (6, nv)
    const Vec6 nu = pinocchio::getFrameVelocity(model_, data_, fid, lwa).toVector();
    const Vec6 bias = pinocchio::getFrameClassicalAcceleration(model_, data_, fid, lwa).toVector();  // Jdot v
    Vec6 err;
    err.head<3>() = x.p - oMf.translation();
    const Mat3 rel = x.rot * oMf.rotation().transpose();
    err.tail<3>() = pinocchio::log3(rel);
    const Vec6 nu_err = x.nu - nu;
    const long m = static_cast<long>(spec_.rows.size());
    for (long i = 0; i < m; ++i) {
      const long r = spec_.rows[i];
      jac_.row(i) = jac6_.row(r);
      te_[i] = err[r];
      ted_[i] = nu_err[r];
      astar_[i] = x.dnu[r];
    }
    astar_.noalias() += spec_.task_kd * ted_;  // a* = (dnu_des + kd e_dot) + kp e
    astar_.noalias() += spec_.task_kp * te_;
    config_difference(model_, flat_, q, q_des, e_);  // the posture's q_des - q
    e_dot_ = v_des - v;
    y_ = a_des;  // qdd0 = (a_des + kd e_dot) + kp e
    y_.noalias() += spec_.kd * e_dot_;
    y_.noalias() += spec_.kp * e_;
    jjt_.noalias() = jac_ * jac_.transpose();  // (m, m)
    const double sigma2 = std::max(Eigen::SelfAdjointEigenSolver<Mat>(jjt_, Eigen::EigenvaluesOnly).eigenvalues()[0], 0.0);
    const double eps2 = spec_.threshold * spec_.threshold;
    const double lam = sigma2 < eps2 ? eps2 - sigma2 : 0.0;
    for (long i = 0; i < m; ++i) rhs_[i] = astar_[i] - bias[spec_.rows[i]];
    rhs_.noalias() -= jac_ * y_;
    jjt_.diagonal().array() += lam;
    sol_ = jjt_.partialPivLu().solve(rhs_);
    ar_.noalias() = jac_.transpose() * sol_;  // J+ (a* - Jdot v - J qdd0) + qdd0
    ar_ += y_;
    rnea_at(q, v, ar_, tau);
    compensate(v, v_des, tau);
  }

  const Model& model() const { return model_; }

 private:
  void compensate(const VecRef& v, const VecRef& v_des, Vec& tau) const {
    if (spec_.compensation == COMP_MODEL)
      spec_.friction.add_to(v, 1.0, tau);  // + F_c(v): the model's friction at the measured velocity
    else if (spec_.compensation == COMP_DESIRED)
      spec_.friction.add_to(v_des, 1.0, tau);  // + F_c(v_des)
  }

  const Model& model_;
  const bool flat_;  // flat_configuration(model_)
  Data data_;
  const LawSpec spec_;
  Vec e_, e_dot_, y_, s_, vr_, ar_, vpm_;
  const Vec zero_, armature_;
  Vec ys_, rate_;
  Mat y_acc_, y_plus_, y_reg_;
  Mat jac6_, jac_, jjt_;  // task_space: the frame's Jacobian (6, nv), its task rows (m, nv), J J^T (m, m)
  Vec te_, ted_, astar_, rhs_, sol_;  // (m,)
  DynFn rnea_fn_ = nullptr;
  TrigFn rnea_trig_ = nullptr;
  TrigCache* trig_ = nullptr;
};

// Encoder quantisation of a configuration: (idx_q, nq, step) per joint with a resolution.
struct Encoder {
  long idx_q;
  long nq;  // 1, or 2 for a continuous joint's (cos, sin)
  double step;
};

class Loop {
 public:
  Loop(const Model& plant, const Model& controller, const Case& c)
      : c_(c), model_(plant), flat_(flat_configuration(plant)), data_(plant), law_(controller, c.law), nv_(plant.nv),
        lag_(c.lag > 0),
        adaptive_(law_.adaptive()), integrate_phi_(adaptive_ && c.hold == 0), project_(adaptive_ && c.law.project),
        task_(law_.task_space()), implicit_(c.friction.active && c.friction_step == STEP_IMPLICIT), solver_(plant.nv),
        trig_(c.trig_coordinates, plant.nq) {
    const long np = c.law.phi0.size();
    for (Vec* x : {&phi_, &phi2_, &phi3_, &phi4_, &phi_cmd_, &dphi1_, &dphi2_, &dphi3_, &dphi4_}) x->setZero(np);
    const long nq = plant.nq;
    for (Vec* x : {&q2_, &q3_, &q4_, &qm_, &q_prev_, &qd_}) x->resize(nq);
    for (Vec* x : {&v2_, &v3_, &v4_, &a1_, &a2_, &a3_, &a4_, &ta_, &ta2_, &ta3_, &ta4_, &dta1_, &dta2_, &dta3_,
                   &dta4_, &tin_, &tin2_, &tin3_, &tin4_, &cmd_, &applied_cmd_, &dq_, &u_, &d_, &n_, &vm_, &est_,
                   &vd_, &ad_, &raw_, &tin_stage_, &dqd_, &a0_, &dta0_, &vf_})
      x->resize(nv_);
    inertia_.resize(nv_, nv_);
    dta1_.setZero();
    dta2_.setZero();
    dta3_.setZero();
    dta4_.setZero();
    if (c.resolution.size())
      for (long jid = 1; jid < plant.njoints; ++jid) {
        const auto& j = plant.joints[jid];
        if (j.nv() == 1 && c.resolution[j.idx_v()] > 0) encoders_.push_back({j.idx_q(), j.nq(), c.resolution[j.idx_v()]});
      }
    if (c.delay > 0) ring_.resize(c.delay + 1, nv_);
    law_.use_generated(c.law_rnea, c.law_rnea_trig, &trig_);
    phi2p_ = integrate_phi_ ? &phi2_ : &phi_;
    phi3p_ = integrate_phi_ ? &phi3_ : &phi_;
    phi4p_ = integrate_phi_ ? &phi4_ : &phi_;
  }
  // Pointers into itself (law_ to trig_, phi2p_.. to its estimates): a loop is built where it runs, never copied.
  Loop(const Loop&) = delete;
  Loop& operator=(const Loop&) = delete;

  // One run to its end, the plant's forward dynamics evaluated here (the scalar path).
  void run(Record& r) {
    start(r);
    while (advance()) forward(*fq_, *fv_, *fu_, *facc_);
    finish();
  }

  // The run as a resumable state machine (run() above; run_lanes below: several runs in lockstep). start(r) sets
  // it up; each advance() runs the loop until the plant's forward dynamics are needed, states the request
  // (acc = forward(q, v, u) with the pointers request()) and returns true; the caller evaluates it and calls
  // advance() again; false: the run has ended, finish() then. The loop is loop + rk4_step of earlier versions, line
  // for line, with every forward call a resume point (a "case" of the switch on resume_: the protothread idiom).
  void start(Record& r) {
    start_time_ = std::chrono::steady_clock::now();
    r_ = &r;
    resume_ = 0;
  }

  void finish() {
    r_->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time_).count();
  }

  struct Request {
    const Vec *q, *v, *u;
    Vec* acc;
  };
  Request request() const { return {fq_, fv_, fu_, facc_}; }

#define CTC_AWAIT_FORWARD(n) \
  do {                       \
    resume_ = n;             \
    return true;             \
    case n:;                 \
  } while (0)

  bool advance() {
    Record& r = *r_;
    switch (resume_) {
      case 0:
        q_ = c_.q0;
        v_ = c_.v0;
        e_.resize(nv_);
        e_dot_.resize(nv_);
        applied_.resize(nv_);
        phi_ = c_.law.phi0;  // the estimates, a state of the loop (empty without adaptation)
        r.saturated.assign(nv_, 0);
        r.v_max.setZero(nv_);
        r.tau_max.setZero(nv_);
        r.e_max.setZero(nv_);
        r.e_ssq.setZero(nv_);
        r.q_min.setConstant(q_.size(), std::numeric_limits<double>::infinity());
        r.q_max.setConstant(q_.size(), -std::numeric_limits<double>::infinity());
        for (k_ = 0; k_ <= c_.n_steps; ++k_) {
          if ((k_ & 1023) == 0) {
            publish_progress(c_.control, k_);
            if (stop_requested(c_.control)) {
              r.status = INTERRUPTED;
              break;
            }
          }
          if (!begin_step(r)) break;  // the row stays in the record, past the valid rows
          derivative(q_, v_, ta_, {2 * k_, 0.0}, tin_, a1_, dta1_);
          CTC_AWAIT_FORWARD(1);
          if (recorded_ && r.a.rows()) r.a.row(row_) = a1_.transpose();
          if (k_ == c_.n_steps) continue;
          // Classical RK4 over step k in m sub-steps, on the configuration manifold, in place on (q, v, ta_, phi_);
          // the first stage (a1_, dta1_, dphi1_ with input tin_) is known. Under sampled control phi_ is held.
          implicit_now_ = implicit_ && near_stick(v_);  // the implicit friction step near a reversal only
          if (!implicit_now_) inertia_valid_ = false;    // q moves on: the cached M(q) is no longer of it
          m_ = substeps_of(v_);
          h_ = c_.dt / m_;
          h2_ = 0.5 * h_;
          h6_ = h_ / 6.0;
          friction_now_ = !implicit_now_;  // the implicit step: F(v) out of the stages, in a half-step before, after
          if (implicit_now_) {
            derivative(q_, v_, ta_, {2 * k_, 0.0}, tin_, a0_, dta0_, false);
            CTC_AWAIT_FORWARD(2);
            friction_half_step(q_, v_, true);
          }
          for (s_ = 0; s_ < m_; ++s_) {
            p0_ = grid_pos(k_, s_, m_, 0);
            p1_ = grid_pos(k_, s_, m_, 1);
            p2_ = grid_pos(k_, s_, m_, 2);
            if (s_ > 0 || implicit_now_) {
              derivative(q_, v_, ta_, p0_, stage_torque(q_, v_, phi_, p0_, tin_stage_, dphi1_), a1_, dta1_,
                         friction_now_);
              CTC_AWAIT_FORWARD(3);
              if (implicit_now_) a1_ -= a0_;
            }
            stage_state(h2_, v_, a1_, dta1_, dphi1_, q2_, v2_, ta2_, phi2_);
            derivative(q2_, v2_, ta2_, p1_, stage_torque(q2_, v2_, *phi2p_, p1_, tin2_, dphi2_), a2_, dta2_,
                       friction_now_);
            CTC_AWAIT_FORWARD(4);
            if (implicit_now_) a2_ -= a0_;
            stage_state(h2_, v2_, a2_, dta2_, dphi2_, q3_, v3_, ta3_, phi3_);
            derivative(q3_, v3_, ta3_, p1_, stage_torque(q3_, v3_, *phi3p_, p1_, tin3_, dphi3_), a3_, dta3_,
                       friction_now_);
            CTC_AWAIT_FORWARD(5);
            if (implicit_now_) a3_ -= a0_;
            stage_state(h_, v3_, a3_, dta3_, dphi3_, q4_, v4_, ta4_, phi4_);
            derivative(q4_, v4_, ta4_, p2_, stage_torque(q4_, v4_, *phi4p_, p2_, tin4_, dphi4_), a4_, dta4_,
                       friction_now_);
            CTC_AWAIT_FORWARD(6);
            if (implicit_now_) a4_ -= a0_;
            dq_ = h6_ * (v_ + 2.0 * v2_ + 2.0 * v3_ + v4_);
            config_integrate(model_, flat_, q_, dq_, q2_);
            q_ = q2_;
            v_ = v_ + h6_ * (a1_ + 2.0 * a2_ + 2.0 * a3_ + a4_);
            if (lag_) ta_ = ta_ + h6_ * (dta1_ + 2.0 * dta2_ + 2.0 * dta3_ + dta4_);
            if (integrate_phi_) phi_ = phi_ + h6_ * (dphi1_ + 2.0 * dphi2_ + 2.0 * dphi3_ + dphi4_);
          }
          if (implicit_now_) friction_half_step(q_, v_, false);
        }
    }
    resume_ = -1;
    return false;
  }
#undef CTC_AWAIT_FORWARD

 private:
  // The state of an RK4 stage h [s] after the step's start along the previous stage's rates: q (+) h v_from,
  // v + h a, and the actuator's and the estimates' (where they are integrated) ta + h dta, phi + h dphi.
  void stage_state(double h, const Vec& v_from, const Vec& a, const Vec& dta, const Vec& dphi, Vec& qs, Vec& vs,
                   Vec& tas, Vec& phis) {
    dq_ = h * v_from;
    config_integrate(model_, flat_, q_, dq_, qs);
    vs = v_ + h * a;
    if (lag_) tas = ta_ + h * dta;
    if (integrate_phi_) phis = phi_ + h * dphi;
  }

  // Step k up to its first forward dynamics: control (when due), the error, the checks, the row, the statistics.
  // False when the state is unhealthy (its row written past the valid rows: the run ends).
  bool begin_step(Record& r) {
    const long k = k_, jd = c_.des_row(k);
    const Vec &q = q_, &v = v_;
    // tin_: the actuator's input (the saturated command) during step k; cmd_: the newest command.
    if (c_.hold == 0 || k % c_.hold == 0) control(k, q, v);
    if (k == 0 && lag_) ta_ = tin_;  // the actuator starts settled on the first command
    applied_ = lag_ ? ta_ : tin_;
    config_difference(model_, flat_, q, VecRef(c_.q_des.row(jd).transpose()), e_);
    e_dot_ = c_.v_des.row(jd).transpose() - v;
    if (c_.torque_limit.size())
      for (long i = 0; i < nv_; ++i) r.saturated[i] += std::abs(applied_cmd_[i]) > c_.torque_limit[i];
    r.status = check(q, v, applied_);
    row_ = r.n_valid;  // the row of step k, when it is recorded
    recorded_ = k % c_.every == 0 || r.status != COMPLETED;
    if (recorded_) {
      const long row = row_;
      r.q.row(row) = q.transpose();
      r.v.row(row) = v.transpose();
      r.tau.row(row) = applied_.transpose();
      r.e.row(row) = e_.transpose();
      r.e_dot.row(row) = e_dot_.transpose();
      if (r.tau_cmd.rows()) r.tau_cmd.row(row) = cmd_.transpose();
      if (r.q_meas.rows()) {
        measure_q(q, {2 * k, 0.0}, qm_);
        r.q_meas.row(row) = qm_.transpose();
      }
      if (r.v_meas.rows()) r.v_meas.row(row) = (c_.hold && c_.velocity == VEL_DIFFERENCE ? vm_ : v).transpose();
      if (r.phi.rows()) r.phi.row(row) = phi_cmd_.transpose();
    }
    if (r.status != COMPLETED) return false;
    if (recorded_) r.n_valid = row_ + 1;
    r.steps = k + 1;
    for (long i = 0; i < nv_; ++i) {  // the run's statistics, the arithmetic of python_loop.py
      r.v_max[i] = std::max(r.v_max[i], std::abs(v[i]));
      r.tau_max[i] = std::max(r.tau_max[i], std::abs(applied_[i]));
      const double a = std::abs(e_[i]);  // sum of squares scaled by the running max (LAPACK's nrm2 update)
      if (a > r.e_max[i]) {
        const double ratio = r.e_max[i] / a;
        r.e_ssq[i] = r.e_ssq[i] * (ratio * ratio) + 1.0;
        r.e_max[i] = a;
      } else if (a > 0.0) {
        const double ratio = a / r.e_max[i];
        r.e_ssq[i] += ratio * ratio;
      }
    }
    for (long i = 0; i < q.size(); ++i) {
      r.q_min[i] = std::min(r.q_min[i], q[i]);
      r.q_max[i] = std::max(r.q_max[i], q[i]);
    }
    return true;
  }

  // The control instant of row k: measure, (project the estimates,) run the law, (update the estimates,) delay,
  // saturate. dphi1_: the estimates' rate at the instant (the first RK4 stage's under continuous control).
  void control(long k, const Vec& q, const Vec& v) {
    const long j = 2 * k, jd = c_.des_row(k);
    measure_q(q, {j, 0.0}, qm_);
    if (project_) project_consistent(phi_);
    phi_cmd_ = phi_;
    if (c_.hold == 0) {
      law(qm_, v, c_.q_des.row(jd).transpose(), c_.v_des.row(jd).transpose(), c_.a_des.row(jd).transpose(), phi_, cmd_,
          dphi1_, {jd, 0.0});
      applied_cmd_ = cmd_;
    } else {
      const long period = k / c_.hold;
      estimate_velocity(period, v);
      law(qm_, vm_, c_.q_des.row(jd).transpose(), c_.v_des.row(jd).transpose(), c_.a_des.row(jd).transpose(), phi_,
          cmd_, dphi1_, {jd, 0.0});
      if (adaptive_) phi_ += (c_.hold * c_.dt) * dphi1_;  // forward Euler over the period
      delayed(period);
    }
    saturate(applied_cmd_, tin_);
  }

  // The law at a measured state and desired sample: tau, and an adaptive law's estimates' rate at phi; a task-space
  // law's frame target at grid position p.
  void law(const VecRef& q, const VecRef& v, const VecRef& q_des, const VecRef& v_des, const VecRef& a_des,
           const Vec& phi, Vec& tau, Vec& dphi, GridPos p) {
    if (adaptive_) {
      law_.adaptive(q, v, q_des, v_des, a_des, phi, tau, dphi);
    } else if (task_) {
      task_at(p, target_);
      law_.task(q, v, q_des, v_des, a_des, target_, tau);
    } else {
      law_.torque(q, v, q_des, v_des, a_des, tau);
    }
  }

  // The frame's target at grid position p: row i, or between rows by cubic Hermite interpolation (as python_loop.py's
  // task_at): p from p and pdot, R = exp3(h10 hs w_i + h01 log3(R_i+1 R_i^T) + h11 hs w_i+1) R_i, nu from nu and
  // dnu; dnu linear.
  void task_at(GridPos p, TaskTarget& x) const {
    const long i = p.i;
    const Vec6 v0 = c_.x_v.row(i).transpose(), a0 = c_.x_a.row(i).transpose();
    const Mat3 r0 = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c_.x_rot.row(i).data());
    const Vec3 p0 = c_.x_p.row(i).transpose();
    if (p.w == 0.0) {
      x.p = p0;
      x.rot = r0;
      x.nu = v0;
      x.dnu = a0;
      return;
    }
    const double w = p.w, w2 = w * w, w3 = w * w * w, hs = 0.5 * c_.dt;
    const double h00 = 2.0 * w3 - 3.0 * w2 + 1.0, h10 = w3 - 2.0 * w2 + w, h01 = -2.0 * w3 + 3.0 * w2, h11 = w3 - w2;
    const Vec6 v1 = c_.x_v.row(i + 1).transpose(), a1 = c_.x_a.row(i + 1).transpose();
    const Mat3 r1 = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c_.x_rot.row(i + 1).data());
    const Vec3 p1 = c_.x_p.row(i + 1).transpose();
    x.p = p0 + (((h10 * hs) * v0.head<3>() + h01 * (p1 - p0)) + (h11 * hs) * v1.head<3>());
    const Mat3 rel = r1 * r0.transpose();
    const Vec3 turn = ((h10 * hs) * v0.tail<3>() + h01 * pinocchio::log3(rel)) + (h11 * hs) * v1.tail<3>();
    x.rot = pinocchio::exp3(turn) * r0;
    x.nu = ((h00 * v0 + (h10 * hs) * a0) + h01 * v1) + (h11 * hs) * a1;
    x.dnu = a0 + w * (a1 - a0);
  }

  // The measured configuration at grid position p: q + noise(p), quantised to the encoder steps.
  void measure_q(const Vec& q, GridPos p, Vec& out) {
    if (c_.noise.rows()) {
      sample(c_.noise, p, n_);
      config_integrate(model_, flat_, q, n_, out);
    } else {
      out = q;
    }
    for (const Encoder& enc : encoders_) {
      if (enc.nq == 2) {
        const double angle = std::nearbyint(std::atan2(out[enc.idx_q + 1], out[enc.idx_q]) / enc.step) * enc.step;
        out[enc.idx_q] = std::cos(angle);
        out[enc.idx_q + 1] = std::sin(angle);
      } else {
        out[enc.idx_q] = std::nearbyint(out[enc.idx_q] / enc.step) * enc.step;
      }
    }
  }

  // vm_: the true velocity, or the low-passed backward difference of the measured positions (qm_ just measured).
  void estimate_velocity(long period, const Vec& v) {
    if (c_.velocity == VEL_EXACT) {
      vm_ = v;
      return;
    }
    if (period == 0) {
      est_ = v;  // the estimator starts on the true initial velocity
    } else {
      config_difference(model_, flat_, q_prev_, qm_, raw_);
      raw_ /= c_.hold * c_.dt;
      est_ += c_.alpha * (raw_ - est_);
    }
    q_prev_ = qm_;
    vm_ = est_;
  }

  // applied_cmd_: the command of period (period - delay); the line starts full of the first command.
  void delayed(long period) {
    if (c_.delay == 0) {
      applied_cmd_ = cmd_;
      return;
    }
    const long size = c_.delay + 1;
    if (period == 0)
      for (long r = 0; r < size; ++r) ring_.row(r) = cmd_.transpose();
    ring_.row(period % size) = cmd_.transpose();
    applied_cmd_ = ring_.row((period + 1) % size).transpose();
  }

  void saturate(const Vec& cmd, Vec& out) const {
    if (c_.torque_limit.size())
      out = cmd.cwiseMax(-c_.torque_limit).cwiseMin(c_.torque_limit);
    else
      out = cmd;
  }

  // The actuator's input at a stage: the continuous law at the stage state, estimates and position (dphi: the
  // estimates' rate), or the held input.
  const Vec& stage_torque(const Vec& q, const Vec& v, const Vec& phi, GridPos p, Vec& out, Vec& dphi) {
    if (c_.hold != 0) return tin_;
    measure_q(q, p, qm_);
    if (p.w == 0.0) {
      law(qm_, v, c_.q_des.row(p.i).transpose(), c_.v_des.row(p.i).transpose(), c_.a_des.row(p.i).transpose(), phi,
          raw_, dphi, p);
    } else {
      // Cubic Hermite between the grid rows: q_des from q_des, v_des (on the manifold), v_des from v_des, a_des.
      const double w = p.w, w2 = w * w, w3 = w * w * w, hs = 0.5 * c_.dt;
      const double h00 = 2.0 * w3 - 3.0 * w2 + 1.0, h10 = w3 - 2.0 * w2 + w, h01 = -2.0 * w3 + 3.0 * w2, h11 = w3 - w2;
      const VecRef q0 = c_.q_des.row(p.i).transpose(), q1 = c_.q_des.row(p.i + 1).transpose();
      const VecRef v0 = c_.v_des.row(p.i).transpose(), v1 = c_.v_des.row(p.i + 1).transpose();
      const VecRef a0 = c_.a_des.row(p.i).transpose(), a1 = c_.a_des.row(p.i + 1).transpose();
      config_difference(model_, flat_, q0, q1, vd_);
      dqd_ = (h10 * hs) * v0 + h01 * vd_ + (h11 * hs) * v1;
      config_integrate(model_, flat_, q0, dqd_, qd_);
      vd_ = h00 * v0 + (h10 * hs) * a0 + h01 * v1 + (h11 * hs) * a1;
      sample(c_.a_des, p, ad_);
      law(qm_, v, qd_, vd_, ad_, phi, raw_, dphi, p);
    }
    saturate(raw_, out);
    return out;
  }

  // The plant of eq. (1) as a request for the forward dynamics: acc = M^-1 (applied - F(v) - tau_d(p) - C v - G)
  // (evaluated by the caller of advance()), and the actuator lag's rate. Without friction: the rest of eq. (1), the
  // RK4 part of the implicit friction step.
  void derivative(const Vec& q, const Vec& v, const Vec& ta, GridPos p, const Vec& tin, Vec& acc, Vec& dta,
                  bool friction = true) {
    const Vec& applied = lag_ ? ta : tin;
    if (lag_) dta = (tin - ta) / c_.lag;
    fq_ = &q;
    fv_ = &v;
    facc_ = &acc;
    if (!c_.friction.active && !c_.disturbance.rows()) {
      fu_ = &applied;
      return;
    }
    u_ = applied;
    if (c_.friction.active && friction) c_.friction.add_to(v, -1.0, u_);
    if (c_.disturbance.rows()) {
      sample(c_.disturbance, p, d_);
      u_ -= d_;
    }
    fu_ = &u_;
  }

  // Forward dynamics a = M(q)^-1 (u - nle(q, v)): ABA, or CRBA + a dense Cholesky solve (the same to ~1e-14; the
  // one that works on models with mimic joints, which Pinocchio's aba and cholesky refuse).
  void forward(const Vec& q, const Vec& v, const Vec& u, Vec& acc) {
    if (c_.plant_forward_trig) {
      c_.plant_forward_trig(q.data(), trig_.of(q.data()), v.data(), u.data(), acc.data());
      return;
    }
    if (c_.plant_forward) {
      c_.plant_forward(q.data(), v.data(), u.data(), acc.data());
      return;
    }
    if (c_.forward_dynamics == FD_ABA) {
      acc = pinocchio::aba(model_, data_, q, v, u);
      return;
    }
    pinocchio::crba(model_, data_, q);  // fills the upper triangle of data.M
    acc = u - pinocchio::nonLinearEffects(model_, data_, q, v);
    llt_.compute(data_.M.selfadjointView<Eigen::Upper>());
    llt_.solveInPlace(acc);
  }

  // True when step k is near a velocity reversal of a joint with dry friction (a1_ known).
  bool near_stick(const Vec& v) const {
    for (long i = 0; i < nv_; ++i)
      if (c_.friction.coulomb[i] > 0 && std::abs(v[i]) <= c_.dt * std::abs(a1_[i]) + STICK_BAND * c_.friction.eps)
        return true;
    return false;
  }

  // Sub-steps of step k: more near a velocity reversal of a joint with dry friction (a1_ known).
  long substeps_of(const Vec& v) const {
    if (c_.stiff_substeps > c_.substeps && near_stick(v)) return c_.stiff_substeps;
    return c_.substeps;
  }

  // v after the friction sub-problem v' = a0_ - M(q)^-1 F(v) over dt/2 (python_loop.py's friction_half_step); M(q)
  // taken at the start of a step when the end of the one before has not left it, else afresh.
  void friction_half_step(const Vec& q, Vec& v, bool start) {
    if (!start || !inertia_valid_) {
      pinocchio::crba(model_, data_, q);  // the upper triangle of data.M
      inertia_ = data_.M.selfadjointView<Eigen::Upper>();
      inertia_valid_ = true;
    }
    vf_ = v;
    solver_.flow(inertia_, vf_, 0.5 * c_.dt, c_.friction, a0_, v);
  }

  int check(const Vec& q, const Vec& v, const Vec& tau) const {
    if (!q.allFinite() || !v.allFinite() || !tau.allFinite()) return NON_FINITE;
    if (nv_ > 0 && tau.cwiseAbs().maxCoeff() > c_.tau_bound) return TAU_BOUND;
    if (nv_ > 0 && v.cwiseAbs().maxCoeff() > c_.v_bound) return V_BOUND;
    return COMPLETED;
  }

  const Case& c_;
  const Model& model_;
  const bool flat_;  // flat_configuration(model_)
  Data data_;
  Law law_;
  const long nv_;
  const bool lag_;
  const bool adaptive_, integrate_phi_, project_;  // the law has estimates; RK4 on them; project them
  const bool task_;                                  // a task-space law (its target read from the task arrays)
  const bool implicit_;                              // the implicit friction step (FrictionSolver)
  FrictionSolver solver_;
  TrigCache trig_;  // the trig of the last q asked for, shared by the law's and the plant's generated functions
  Mat inertia_;                                      // M(q) of the current q (implicit friction step)
  bool inertia_valid_ = false;
  TaskTarget target_;
  std::vector<Encoder> encoders_;
  Eigen::LLT<Mat> llt_;
  RowMat ring_;
  Vec q2_, q3_, q4_, qm_, q_prev_, qd_;
  Vec v2_, v3_, v4_, a1_, a2_, a3_, a4_, ta_, ta2_, ta3_, ta4_, dta1_, dta2_, dta3_, dta4_;
  Vec dqd_, tin_, tin2_, tin3_, tin4_, tin_stage_, cmd_, applied_cmd_, dq_, u_, d_, n_, vm_, est_, vd_, ad_, raw_;
  Vec phi_, phi2_, phi3_, phi4_, phi_cmd_, dphi1_, dphi2_, dphi3_, dphi4_;  // (p,) estimates and their rates
  Vec a0_, dta0_, vf_;  // the implicit friction step's balance a0 [rad/s^2], (unused) lag rate, velocity before a half
  const Vec *phi2p_, *phi3p_, *phi4p_;  // the estimates of RK4's stages 2-4: phi2_.. (integrated), else phi_ (held)
  // The state of advance() between its resume points: the run's state, step k and its row, the step's RK4 figures.
  Record* r_ = nullptr;
  std::chrono::steady_clock::time_point start_time_;
  int resume_ = 0;
  Vec q_, v_, e_, e_dot_, applied_;
  long k_ = 0, row_ = 0, m_ = 1, s_ = 0;
  bool recorded_ = false, implicit_now_ = false, friction_now_ = true;
  double h_ = 0.0, h2_ = 0.0, h6_ = 0.0;
  GridPos p0_{0, 0.0}, p1_{0, 0.0}, p2_{0, 0.0};
  const Vec *fq_ = nullptr, *fv_ = nullptr, *fu_ = nullptr;  // the pending forward dynamics request
  Vec* facc_ = nullptr;
};

void run_case(const Model& plant, const Model& controller, const Case& c, Record& r) {
  try {
    Loop(plant, controller, c).run(r);
  } catch (const std::exception& err) {
    r.n_valid = 0;
    r.status = ERROR;
    r.message = err.what();
  }
}

// Cases evaluated by the generated plant_forward_lanes: the cases per call (ctc/engines/dynamics_writer/lanes.py).
constexpr long LANES = 4;

// Runs cases next, next + 1, ... (taken from `next` as lanes free up) LANES at a time in lockstep: each lane's loop
// advances to its next forward-dynamics request, then one call of `lanes` evaluates every lane's (an idle lane's
// slot holds a copy of a busy one's, its result unread). Each lane's acc is bit for bit plant_forward's, so a case's
// record is the one run_case writes; its seconds are the wall time from its start to its end (the lanes' shared).
void run_lanes(const Model& plant, const Model& controller, const std::vector<Case>& inputs,
               std::vector<Record>& outputs, std::atomic<long>& next, DynFn lanes) {
  const long n = static_cast<long>(inputs.size()), nq = plant.nq, nv = plant.nv;
  std::vector<std::unique_ptr<Loop>> loops(LANES);
  std::vector<long> index(LANES, -1);
  std::vector<double> q(nq * LANES), v(nv * LANES), u(nv * LANES), acc(nv * LANES);
  auto fail = [&](long l, const std::exception& err) {
    Record& r = outputs[index[l]];
    r.n_valid = 0;
    r.status = ERROR;
    r.message = err.what();
  };
  // Lane l's loop advanced to its first request, its case the next one with a request; index[l] = -1: none left.
  auto refill = [&](long l) {
    loops[l].reset();
    for (index[l] = next++; index[l] < n; index[l] = next++) {
      try {
        loops[l] = std::make_unique<Loop>(plant, controller, inputs[index[l]]);
        loops[l]->start(outputs[index[l]]);
        if (loops[l]->advance()) return;
        loops[l]->finish();
      } catch (const std::exception& err) {
        fail(l, err);
      }
      loops[l].reset();
    }
    index[l] = -1;
  };
  for (long l = 0; l < LANES; ++l) refill(l);
  for (;;) {
    long busy = -1;
    for (long l = 0; l < LANES && busy < 0; ++l)
      if (index[l] >= 0) busy = l;
    if (busy < 0) return;
    for (long l = 0; l < LANES; ++l) {
      const Loop::Request req = loops[index[l] >= 0 ? l : busy]->request();
      for (long i = 0; i < nq; ++i) q[i * LANES + l] = (*req.q)[i];
      for (long i = 0; i < nv; ++i) {
        v[i * LANES + l] = (*req.v)[i];
        u[i * LANES + l] = (*req.u)[i];
      }
    }
    lanes(q.data(), v.data(), u.data(), acc.data());
    for (long l = 0; l < LANES; ++l) {
      if (index[l] < 0) continue;
      Vec& out = *loops[l]->request().acc;
      for (long i = 0; i < nv; ++i) out[i] = acc[i * LANES + l];
      try {
        if (loops[l]->advance()) continue;
        loops[l]->finish();
      } catch (const std::exception& err) {
        fail(l, err);
      }
      refill(l);
    }
  }
}

class Views {
 public:
  Views() = default;
  Views(const Views&) = delete;
  Views& operator=(const Views&) = delete;
  ~Views() {
    for (Py_buffer& b : views_) PyBuffer_Release(&b);
  }

  RowMap read(const bp::object& array, long rows, long cols, const char* name) {
    return RowMap(static_cast<const double*>(take(array, rows, cols, name, false)), rows, cols);
  }

  RowMapOut write(const bp::object& array, long rows, long cols, const char* name) {
    return RowMapOut(static_cast<double*>(take(array, rows, cols, name, true)), rows, cols);
  }

  // A writable C-contiguous int64 array of 2 (progress, stop) shared with Python while the loop runs.
  long* flags(const bp::object& array) {
    Py_buffer& b = views_.emplace_back();
    if (PyObject_GetBuffer(array.ptr(), &b, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) != 0) {
      views_.pop_back();
      bp::throw_error_already_set();
    }
    const bool is_int64 = b.itemsize == 8 && b.format && (std::strcmp(b.format, "l") == 0 || std::strcmp(b.format, "q") == 0);
    if (!is_int64 || b.ndim != 1 || b.shape[0] != 2)
      throw std::invalid_argument("control: expected a C-contiguous int64 array of shape (2,)");
    return static_cast<long*>(b.buf);
  }

 private:
  void* take(const bp::object& array, long rows, long cols, const char* name, bool writable) {
    const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    Py_buffer& b = views_.emplace_back();  // a deque: the views already taken stay where they are
    if (PyObject_GetBuffer(array.ptr(), &b, flags) != 0) {
      views_.pop_back();
      bp::throw_error_already_set();
    }
    const bool is_double = b.itemsize == sizeof(double) && b.format && std::strcmp(b.format, "d") == 0;
    if (!is_double || b.ndim != 2 || b.shape[0] != rows || b.shape[1] != cols)
      throw std::invalid_argument(std::string(name) + ": expected a C-contiguous float64 array of shape (" +
                                  std::to_string(rows) + ", " + std::to_string(cols) + ")");
    return b.buf;
  }

  std::deque<Py_buffer> views_;
};

// An optional grid array: the array itself, or an empty map for None.
RowMap optional_read(Views& views, const bp::object& array, long rows, long cols, const char* name) {
  if (array.is_none()) return RowMap(nullptr, 0, cols);
  return views.read(array, rows, cols, name);
}

Friction friction_from(const bp::dict& d, const char* prefix) {
  const std::string p(prefix);
  Friction f{bp::extract<Vec>(d[p + "viscous"]), bp::extract<Vec>(d[p + "coulomb"]),
             bp::extract<double>(d[p + "smoothing"])};
  f.active = (f.viscous.array() != 0.0).any() || (f.coulomb.array() != 0.0).any();
  return f;
}

LawSpec law_from_dict(const bp::dict& d) {
  LawSpec spec{bp::extract<int>(d["controller"]), bp::extract<Mat>(d["kp"]),   bp::extract<Mat>(d["kd"]),
               bp::extract<Mat>(d["m0"]),         bp::extract<int>(d["compensation"]), friction_from(d, "law_")};
  if (spec.kind == ADAPTIVE) {  // the adaptation, checked by ctc/engines/kernel.py (sizes nv and p of the model)
    spec.lambda = bp::extract<Mat>(d["lambda"]);
    spec.damping = bp::extract<Mat>(d["damping"]);
    spec.gamma = bp::extract<Mat>(d["gamma"]);
    spec.phi0 = bp::extract<Vec>(d["phi0"]);
    spec.project = bp::extract<bool>(d["project"]);
  }
  if (spec.kind == TASK_SPACE) {  // the task, checked by ctc/engines/contract.py's KernelLaw
    spec.frame = bp::extract<long>(d["frame"]);
    const bp::object rows = d["rows"];
    for (long i = 0; i < bp::len(rows); ++i) spec.rows.push_back(bp::extract<long>(rows[i]));
    spec.task_kp = bp::extract<Mat>(d["task_kp"]);
    spec.task_kd = bp::extract<Mat>(d["task_kd"]);
    spec.threshold = bp::extract<double>(d["threshold"]);
  }
  return spec;
}

// A function address handed over from Python (ctypes), 0 for none.
template <typename Fn = DynFn>
Fn function_at(const bp::object& address) {
  const unsigned long long value = bp::extract<unsigned long long>(address);
  return reinterpret_cast<Fn>(static_cast<std::uintptr_t>(value));
}

// The entries of q whose cos and sin the *_trig functions read (a list of ints, each in [0, nq)).
std::vector<long> coordinates_from(const bp::object& list, long nq) {
  std::vector<long> out;
  for (long i = 0, n = bp::len(list); i < n; ++i) {
    const long k = bp::extract<long>(list[i]);
    if (k < 0 || k >= nq) throw std::invalid_argument("trig_coordinates: an entry outside [0, nq)");
    out.push_back(k);
  }
  return out;
}

Case case_from_dict(const bp::dict& d, long nq, long nv, Views& views) {
  const long n_steps = bp::extract<long>(d["n_steps"]);
  const long rows = 2 * n_steps + 1;  // the half-step grid of the plant's and the sensor's arrays
  const bool half = bp::extract<bool>(d["half_steps"]);
  const long des_rows = half ? rows : n_steps + 1;
  const bp::object limit = d["torque_limit"], resolution = d["resolution"], control = d["control"];
  return Case{law_from_dict(d),
              bp::extract<double>(d["dt"]),
              bp::extract<long>(d["n_steps"]),
              bp::extract<long>(d["hold"]),
              bp::extract<long>(d["delay"]),
              bp::extract<Vec>(d["q0"]),
              bp::extract<Vec>(d["v0"]),
              views.read(d["q_des"], des_rows, nq, "q_des"),
              views.read(d["v_des"], des_rows, nv, "v_des"),
              views.read(d["a_des"], des_rows, nv, "a_des"),
              bp::extract<double>(d["tau_bound"]),
              bp::extract<double>(d["v_bound"]),
              friction_from(d, "plant_"),
              optional_read(views, d["disturbance"], rows, nv, "disturbance"),
              limit.is_none() ? Vec() : Vec(bp::extract<Vec>(limit)()),
              bp::extract<double>(d["lag"]),
              bp::extract<long>(d["substeps"]),
              bp::extract<long>(d["stiff_substeps"]),
              bp::extract<int>(d["friction_step"]),
              optional_read(views, d["noise"], rows, nv, "noise"),
              resolution.is_none() ? Vec() : Vec(bp::extract<Vec>(resolution)()),
              bp::extract<int>(d["velocity"]),
              bp::extract<double>(d["alpha"]),
              control.is_none() ? nullptr : views.flags(control),
              bp::extract<int>(d["forward_dynamics"]),
              bp::extract<long>(d["record_every"]),
              half,
              function_at(d["plant_forward"]),
              function_at(d["law_rnea"]),
              function_at(d["plant_forward_lanes"]),
              function_at<TrigFn>(d["plant_forward_trig"]),
              function_at<TrigFn>(d["law_rnea_trig"]),
              coordinates_from(d["trig_coordinates"], nq),
              optional_read(views, d["x_p"], des_rows, 3, "x_p"),
              optional_read(views, d["x_rot"], des_rows, 9, "x_rot"),
              optional_read(views, d["x_v"], des_rows, 6, "x_v"),
              optional_read(views, d["x_a"], des_rows, 6, "x_a")};
}

RowMapOut optional_write(Views& views, const bp::dict& d, const char* key, long rows, long cols) {
  if (!d.has_key(key)) return RowMapOut(nullptr, 0, cols);
  return views.write(d[key], rows, cols, key);
}

Record record_from_dict(const bp::dict& d, long rows, long nq, long nv, long np, Views& views) {
  return Record{views.write(d["q"], rows, nq, "q"),          views.write(d["v"], rows, nv, "v"),
                views.write(d["tau"], rows, nv, "tau"),      views.write(d["e"], rows, nv, "e"),
                views.write(d["e_dot"], rows, nv, "e_dot"),  optional_write(views, d, "a", rows, nv),
                optional_write(views, d, "tau_cmd", rows, nv), optional_write(views, d, "q_meas", rows, nq),
                optional_write(views, d, "v_meas", rows, nv), optional_write(views, d, "phi", rows, np)};
}

// Releases the GIL for its lifetime (no Python object may be touched meanwhile).
class GilRelease {
 public:
  GilRelease() : state_(PyEval_SaveThread()) {}
  ~GilRelease() { PyEval_RestoreThread(state_); }
  GilRelease(const GilRelease&) = delete;
  GilRelease& operator=(const GilRelease&) = delete;

 private:
  PyThreadState* state_;
};

// Runs every case (a list of dicts, see case_from_dict) on `threads` threads, writing its record into the arrays of
// the matching dict of `records` (see record_from_dict, N / every + 2 rows); returns one (n_valid, status, message,
// saturated, steps, statistics, seconds) tuple per case (saturated: per joint, the steps whose applied command exceeded
// the torque limit; statistics: a dict of v_max, tau_max, e_max, e_ssq, q_min, q_max over the healthy steps).
bp::list run_batch(const Model& plant, const Model& controller, const bp::list& cases, const bp::list& records,
                   int threads, bool lanes) {
  const long n = bp::len(cases);
  if (bp::len(records) != n) throw std::invalid_argument("records: expected one dict per case");
  Views views;  // declared first: released last, after the threads are done, with the GIL
  std::vector<Case> inputs;
  std::vector<Record> outputs;
  inputs.reserve(n);
  outputs.reserve(n);
  for (long i = 0; i < n; ++i) {
    inputs.push_back(case_from_dict(bp::extract<bp::dict>(cases[i]), plant.nq, plant.nv, views));
    // rows k = 0, r, 2r, ... <= N, and the row of a step that fails
    const long capacity = inputs[i].n_steps / inputs[i].every + 2;
    outputs.push_back(record_from_dict(bp::extract<bp::dict>(records[i]), capacity, plant.nq, plant.nv,
                                       inputs[i].law.phi0.size(), views));
  }
  {
    GilRelease no_gil;
    std::atomic<long> next{0};
    // LANES cases per forward call where every case has the same lanes function (one plant: its generated code).
    DynFn together = lanes && n > 1 ? inputs[0].plant_forward_lanes : nullptr;
    for (const Case& c : inputs)
      if (c.plant_forward_lanes != together) together = nullptr;
    auto worker = [&]() {
      if (together) return run_lanes(plant, controller, inputs, outputs, next, together);
      for (long i = next++; i < n; i = next++) run_case(plant, controller, inputs[i], outputs[i]);
    };
    const long n_threads = std::max(1L, std::min<long>(threads, n));
    std::vector<std::thread> pool;
    for (long t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
  }
  bp::list out;
  for (const Record& r : outputs) {
    bp::list saturated;
    for (long count : r.saturated) saturated.append(count);
    bp::dict stats;
    stats["v_max"] = r.v_max;
    stats["tau_max"] = r.tau_max;
    stats["e_max"] = r.e_max;
    stats["e_ssq"] = r.e_ssq;
    stats["q_min"] = r.q_min;
    stats["q_max"] = r.q_max;
    out.append(bp::make_tuple(r.n_valid, r.status, r.message, saturated, r.steps, stats, r.seconds));
  }
  return out;
}

// One controller step from Python: keeps the pin.Model object alive and owns its pin::Data.
class StepLaw {
 public:
  StepLaw(bp::object model, const bp::dict& spec)
      : owner_(model), law_(bp::extract<const Model&>(model)(), law_from_dict(spec)), tau_(law_.model().nv) {}

  // Arguments must be float64 arrays (else boost.python raises ArgumentError, a TypeError); sizes are checked.
  Vec torque(const VecRef& q, const VecRef& v, const VecRef& q_des, const VecRef& v_des, const VecRef& a_des) {
    const Model& m = law_.model();
    check_size("q", q, m.nq);
    check_size("v", v, m.nv);
    check_size("q_des", q_des, m.nq);
    check_size("v_des", v_des, m.nv);
    check_size("a_des", a_des, m.nv);
    law_.torque(q, v, q_des, v_des, a_des, tau_);
    return tau_;
  }

 private:
  static void check_size(const char* name, const VecRef& x, long n) {
    if (x.size() != n)
      throw std::invalid_argument(std::string(name) + ": expected shape (" + std::to_string(n) + ",), got " +
                                  std::to_string(x.size()) + " values");
  }

  bp::object owner_;
  Law law_;
  Vec tau_;
};

}  // namespace ctc_kernel

BOOST_PYTHON_MODULE(_kernel) {
  namespace bp = boost::python;
  eigenpy::enableEigenPy();
  bp::scope().attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  bp::scope().attr("EIGENPY_VERSION") = EIGENPY_VERSION;
  auto table = [](const auto& names) {
    bp::list out;
    for (const char* name : names) out.append(name);
    return bp::tuple(out);
  };
  bp::scope().attr("CONTROLLER_KINDS") = table(ctc_kernel::CONTROLLER_KINDS);
  bp::scope().attr("FRICTION_COMPENSATIONS") = table(ctc_kernel::FRICTION_COMPENSATIONS);
  bp::scope().attr("VELOCITY_ESTIMATES") = table(ctc_kernel::VELOCITY_ESTIMATES);
  bp::scope().attr("FORWARD_DYNAMICS") = table(ctc_kernel::FORWARD_DYNAMICS);
  bp::scope().attr("FRICTION_STEPS") = table(ctc_kernel::FRICTION_STEPS);
  bp::scope().attr("STATUS_NAMES") = table(ctc_kernel::STATUS_NAMES);
  bp::def("run_batch", &ctc_kernel::run_batch,
          (bp::arg("plant"), bp::arg("controller"), bp::arg("cases"), bp::arg("records"), bp::arg("threads"),
           bp::arg("lanes") = true),
          "Run closed-loop cases (dicts of arrays, checked by ctc.engines.kernel) on threads, writing each record into its "
          "dict of arrays (lanes: cases sharing a plant_forward_lanes run 4 per forward call on each thread, the same "
          "records); one (n_valid, status, message, saturated, steps, statistics, seconds) tuple per case.");
  bp::class_<ctc_kernel::StepLaw, boost::noncopyable>(
      "ControlLaw", "A built-in control law on a pin.Model (a dict of its kind, gains and friction compensation, "
      "checked by ctc.engines.kernel).",
      bp::init<bp::object, const bp::dict&>((bp::arg("model"), bp::arg("spec"))))
      .def("torque", &ctc_kernel::StepLaw::torque,
           (bp::arg("self"), bp::arg("q"), bp::arg("v"), bp::arg("q_des"), bp::arg("v_des"), bp::arg("a_des")),
           "Joint torques tau [N m], shape (nv,), from float64 arrays q (nq,), v (nv,), q_des (nq,), v_des, a_des.");
}
