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
// Loop (dt the step, N steps, desired arrays on the half-step grid t_j = j dt / 2, j = 0..2N):
//   e = difference(Mc, q, q_des[j]), e_dot = v_des[j] - v
//   ctc:        tau = rnea(Mc, q, v, a_des[j] + kd e_dot + kp e)      (paper eqs. 2, 4)
//   pd:         tau = m0 (kp e + kd e_dot)
//   pd_gravity: tau = m0 (kp e + kd e_dot) + g_Mc(q)
//   plant:      (qdot, vdot) = (v, aba(P, q, v, tau))
//   continuous control: stage torques at (q_k, v_k, 2k), (q2, v2, 2k+1), (q3, v3, 2k+1), (q4, v4, 2k+2);
//   sampled control (hold m): tau(q_k, v_k, 2k) when k % m == 0, held over every stage of the step.

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <eigenpy/eigenpy.hpp>

#include <boost/python.hpp>

#include <Python.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <deque>
#include <exception>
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
// equal CONTROLLER_KINDS and KERNEL_STATUSES of ctc/engines/contract.py.
enum Controller { CTC = 0, PD = 1, PD_GRAVITY = 2 };
const char* const CONTROLLER_KINDS[] = {"ctc", "pd", "pd_gravity"};
enum Status { COMPLETED = 0, NON_FINITE = 1, TAU_BOUND = 2, V_BOUND = 3, ERROR = 4 };
const char* const STATUS_NAMES[] = {"completed", "non_finite", "tau_bound", "v_bound", "error"};

// One closed-loop run; the Python wrapper has checked every shape and value.
struct Case {
  int controller;
  Mat kp, kd, m0;              // (nv, nv) [1/s^2], [1/s], [kg m^2]
  double dt;                   // [s]
  long n_steps;                // N
  long hold;                   // 0: continuous control; m >= 1: sampled, control period m dt
  Vec q0, v0;                  // (nq,), (nv,)
  RowMap q_des, v_des, a_des;  // (2N+1, nq), (2N+1, nv), (2N+1, nv): the numpy arrays, read in place
  double tau_bound, v_bound;
};

// The record: N+1 rows in numpy arrays written in place; rows k = 0..n_valid-1 are valid (fewer on divergence,
// and then row n_valid holds the unhealthy state).
struct Record {
  RowMapOut q, v, tau, e, e_dot;  // (N+1, nq), (N+1, nv) x 4
  long n_valid = 0;
  int status = COMPLETED;
  std::string message;  // the C++ exception's, for status ERROR
};

using VecRef = Eigen::Ref<const Vec>;

// The control law of the built-in controllers: torque from the state (q, v) and the desired (q_des, v_des, a_des).
// Used by the loop below and by Python's one-call step (StepLaw, exposed as _kernel.ControlLaw).
class Law {
 public:
  Law(const Model& model, int kind, const Mat& kp, const Mat& kd, const Mat& m0)
      : model_(model), data_(model), kind_(kind), kp_(kp), kd_(kd), m0_(m0), e_(model.nv), e_dot_(model.nv),
        y_(model.nv) {}

  void torque(const VecRef& q, const VecRef& v, const VecRef& q_des, const VecRef& v_des, const VecRef& a_des,
              Vec& tau) {
    pinocchio::difference(model_, q, q_des, e_);  // (nv,) q_des - q
    e_dot_ = v_des - v;                            // (nv,)
    // Products accumulate in place (noalias: no temporaries in the loop), in the order written in the comments.
    if (kind_ == CTC) {
      y_ = a_des;  // y = (a_des + kd e_dot) + kp e, eq. (4)
      y_.noalias() += kd_ * e_dot_;
      y_.noalias() += kp_ * e_;
      tau = pinocchio::rnea(model_, data_, q, v, y_);  // eq. (2): M y + C v + G
    } else {
      y_.noalias() = kp_ * e_;  // tau = m0 (kp e + kd e_dot) [+ g(q)]
      y_.noalias() += kd_ * e_dot_;
      tau.noalias() = m0_ * y_;
      if (kind_ == PD_GRAVITY) tau += pinocchio::computeGeneralizedGravity(model_, data_, q);
    }
  }

  const Model& model() const { return model_; }

 private:
  const Model& model_;
  Data data_;
  const int kind_;
  const Mat kp_, kd_, m0_;
  Vec e_, e_dot_, y_;
};

// The plant: forward dynamics of the (true) model. Friction and disturbances would enter here.
class Plant {
 public:
  explicit Plant(const Model& model) : model_(model), data_(model) {}

  const Vec& acceleration(const Vec& q, const Vec& v, const Vec& tau) {
    return pinocchio::aba(model_, data_, q, v, tau);
  }

  void integrate(const Vec& q, const Vec& dq, Vec& q_out) const { pinocchio::integrate(model_, q, dq, q_out); }

  const Model& model() const { return model_; }

 private:
  const Model& model_;
  Data data_;
};

class Loop {
 public:
  Loop(const Model& plant, const Model& controller, const Case& c)
      : c_(c), plant_(plant), law_(controller, c.controller, c.kp, c.kd, c.m0), nv_(plant.nv) {
    const long nq = plant.nq;
    for (Vec* x : {&q2_, &q3_, &q4_, &q_next_}) x->resize(nq);
    for (Vec* x : {&v2_, &v3_, &v4_, &a1_, &a2_, &a3_, &a4_, &tau2_, &tau3_, &tau4_, &dq_}) x->resize(nv_);
  }

  void run(Record& r) {
    const long N = c_.n_steps;
    Vec q = c_.q0, v = c_.v0, tau(nv_), e(nv_);
    for (long k = 0; k <= N; ++k) {
      // tau: the continuous law's first stage torque, or the torque held during step k.
      if (c_.hold == 0 || k % c_.hold == 0) control(q, v, 2 * k, tau);
      pinocchio::difference(plant_.model(), q, VecRef(c_.q_des.row(2 * k).transpose()), e);
      r.q.row(k) = q.transpose();
      r.v.row(k) = v.transpose();
      r.tau.row(k) = tau.transpose();
      r.e.row(k) = e.transpose();
      r.e_dot.row(k) = (c_.v_des.row(2 * k).transpose() - v).transpose();
      r.status = check(q, v, tau);
      if (r.status != COMPLETED) break;  // row k stays in the record, past the valid rows
      r.n_valid = k + 1;
      if (k < N) rk4_step(k, q, v, tau);
    }
  }

 private:
  // The law at the state (q, v) and the desired sample j.
  void control(const Vec& q, const Vec& v, long j, Vec& tau) {
    law_.torque(q, v, c_.q_des.row(j).transpose(), c_.v_des.row(j).transpose(), c_.a_des.row(j).transpose(), tau);
  }

  // Stage torque of the continuous law, or the held torque of sampled control.
  const Vec& stage_torque(const Vec& q, const Vec& v, long j, const Vec& held, Vec& out) {
    if (c_.hold != 0) return held;
    control(q, v, j, out);
    return out;
  }

  // One classical RK4 step on the configuration manifold, in place on (q, v); tau1 is the first stage torque.
  void rk4_step(long k, Vec& q, Vec& v, const Vec& tau1) {
    const double dt = c_.dt, h = 0.5 * dt;
    a1_ = plant_.acceleration(q, v, tau1);
    dq_ = h * v;
    plant_.integrate(q, dq_, q2_);
    v2_ = v + h * a1_;
    a2_ = plant_.acceleration(q2_, v2_, stage_torque(q2_, v2_, 2 * k + 1, tau1, tau2_));
    dq_ = h * v2_;
    plant_.integrate(q, dq_, q3_);
    v3_ = v + h * a2_;
    a3_ = plant_.acceleration(q3_, v3_, stage_torque(q3_, v3_, 2 * k + 1, tau1, tau3_));
    dq_ = dt * v3_;
    plant_.integrate(q, dq_, q4_);
    v4_ = v + dt * a3_;
    a4_ = plant_.acceleration(q4_, v4_, stage_torque(q4_, v4_, 2 * k + 2, tau1, tau4_));
    dq_ = (dt / 6.0) * (v + 2.0 * v2_ + 2.0 * v3_ + v4_);
    plant_.integrate(q, dq_, q_next_);
    q = q_next_;
    v = v + (dt / 6.0) * (a1_ + 2.0 * a2_ + 2.0 * a3_ + a4_);
  }

  int check(const Vec& q, const Vec& v, const Vec& tau) const {
    if (!q.allFinite() || !v.allFinite() || !tau.allFinite()) return NON_FINITE;
    if (nv_ > 0 && tau.cwiseAbs().maxCoeff() > c_.tau_bound) return TAU_BOUND;
    if (nv_ > 0 && v.cwiseAbs().maxCoeff() > c_.v_bound) return V_BOUND;
    return COMPLETED;
  }

  const Case& c_;
  Plant plant_;
  Law law_;
  const long nv_;
  Vec q2_, q3_, q4_, q_next_, v2_, v3_, v4_, a1_, a2_, a3_, a4_, tau2_, tau3_, tau4_, dq_;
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

// --- Python boundary -------------------------------------------------------------------------------

// Float64 C-contiguous numpy arrays seen in place through the buffer protocol. Each view holds a reference
// to its array until this object is destroyed (the GIL held), so the arrays outlive the threads that use them.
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

Case case_from_dict(const bp::dict& d, long nq, long nv, Views& views) {
  const long rows = 2 * bp::extract<long>(d["n_steps"])() + 1;
  return Case{bp::extract<int>(d["controller"]),
              bp::extract<Mat>(d["kp"]),
              bp::extract<Mat>(d["kd"]),
              bp::extract<Mat>(d["m0"]),
              bp::extract<double>(d["dt"]),
              bp::extract<long>(d["n_steps"]),
              bp::extract<long>(d["hold"]),
              bp::extract<Vec>(d["q0"]),
              bp::extract<Vec>(d["v0"]),
              views.read(d["q_des"], rows, nq, "q_des"),
              views.read(d["v_des"], rows, nv, "v_des"),
              views.read(d["a_des"], rows, nv, "a_des"),
              bp::extract<double>(d["tau_bound"]),
              bp::extract<double>(d["v_bound"])};
}

Record record_from_dict(const bp::dict& d, long rows, long nq, long nv, Views& views) {
  return Record{views.write(d["q"], rows, nq, "q"), views.write(d["v"], rows, nv, "v"),
                views.write(d["tau"], rows, nv, "tau"), views.write(d["e"], rows, nv, "e"),
                views.write(d["e_dot"], rows, nv, "e_dot")};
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
// the matching dict of `records` (see record_from_dict); returns one (n_valid, status, message) tuple per case.
bp::list run_batch(const Model& plant, const Model& controller, const bp::list& cases, const bp::list& records,
                   int threads) {
  const long n = bp::len(cases);
  if (bp::len(records) != n) throw std::invalid_argument("records: expected one dict per case");
  Views views;  // declared first: released last, after the threads are done, with the GIL
  std::vector<Case> inputs;
  std::vector<Record> outputs;
  inputs.reserve(n);
  outputs.reserve(n);
  for (long i = 0; i < n; ++i) {
    inputs.push_back(case_from_dict(bp::extract<bp::dict>(cases[i]), plant.nq, plant.nv, views));
    outputs.push_back(record_from_dict(bp::extract<bp::dict>(records[i]), inputs[i].n_steps + 1, plant.nq,
                                       plant.nv, views));
  }
  {
    GilRelease no_gil;
    std::atomic<long> next{0};
    auto worker = [&]() {
      for (long i = next++; i < n; i = next++) run_case(plant, controller, inputs[i], outputs[i]);
    };
    const long n_threads = std::max(1L, std::min<long>(threads, n));
    std::vector<std::thread> pool;
    for (long t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
  }
  bp::list out;
  for (const Record& r : outputs) out.append(bp::make_tuple(r.n_valid, r.status, r.message));
  return out;
}

// One controller step from Python: keeps the pin.Model object alive and owns its pin::Data.
class StepLaw {
 public:
  StepLaw(bp::object model, int kind, const Mat& kp, const Mat& kd, const Mat& m0)
      : owner_(model), law_(bp::extract<const Model&>(model)(), kind, kp, kd, m0), tau_(law_.model().nv) {}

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
  bp::list kinds, statuses;
  for (const char* name : ctc_kernel::CONTROLLER_KINDS) kinds.append(name);
  for (const char* name : ctc_kernel::STATUS_NAMES) statuses.append(name);
  bp::scope().attr("CONTROLLER_KINDS") = bp::tuple(kinds);
  bp::scope().attr("STATUS_NAMES") = bp::tuple(statuses);
  bp::def("run_batch", &ctc_kernel::run_batch,
          (bp::arg("plant"), bp::arg("controller"), bp::arg("cases"), bp::arg("records"), bp::arg("threads")),
          "Run closed-loop cases (dicts of arrays, checked by ctc.engines.kernel) on threads, writing each record into its "
          "dict of arrays; one (n_valid, status, message) tuple per case.");
  bp::class_<ctc_kernel::StepLaw, boost::noncopyable>(
      "ControlLaw", "A built-in control law on a pin.Model (kind 0 ctc, 1 pd, 2 pd_gravity; checked by ctc.engines.kernel).",
      bp::init<bp::object, int, const ctc_kernel::Mat&, const ctc_kernel::Mat&, const ctc_kernel::Mat&>(
          (bp::arg("model"), bp::arg("kind"), bp::arg("kp"), bp::arg("kd"), bp::arg("m0"))))
      .def("torque", &ctc_kernel::StepLaw::torque,
           (bp::arg("self"), bp::arg("q"), bp::arg("v"), bp::arg("q_des"), bp::arg("v_des"), bp::arg("a_des")),
           "Joint torques tau [N m], shape (nv,), from float64 arrays q (nq,), v (nv,), q_des (nq,), v_des, a_des.");
}
