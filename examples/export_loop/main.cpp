// The exported control law closed around the generated plant: the sampled loop of `ctc simulate`.
//
//   for k = 0..N:
//     if k % hold == 0: tau = ctc_law_step(q, v, q_des[k], v_des[k], a_des[k])   (the law, exported)
//     e = q_des[k] - q; max |e|, sum e^2, max |tau| per joint                       (the run's figures)
//     k < N: one RK4 step of q'' = forward(q, v, tau - F_v v), tau held             (the plant, generated)
//
// Inputs (written by prepare.py): setup.txt (sizes, step, q0, v0, viscous friction, joint names) and
// desired.csv (one row per step: q_des, v_des, a_des). Prints the table of `ctc simulate`; with --full
// also one line of every figure at full precision. Revolute and prismatic joints (nq = nv).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "ctc_law.h"

extern "C" void ctc_forward(const double* q, const double* v, const double* u, double* acc);

namespace {

struct Setup {
  long steps = 0;
  int hold = 1;
  double dt = 0.0;
  std::vector<double> q0, v0, viscous;
  std::vector<std::string> names;
};

Setup read_setup(const std::string& path) {
  std::ifstream in(path);
  Setup s;
  std::string key;
  while (in >> key) {
    if (key == "steps") in >> s.steps;
    else if (key == "hold") in >> s.hold;
    else if (key == "dt") in >> s.dt;
    else {
      std::vector<double>* target = key == "q0" ? &s.q0 : key == "v0" ? &s.v0 : key == "viscous" ? &s.viscous : nullptr;
      std::string line;
      std::getline(in, line);
      std::istringstream items(line);
      if (key == "names") {
        std::string name;
        while (items >> name) s.names.push_back(name);
      } else if (target) {
        double x;
        while (items >> x) target->push_back(x);
      }
    }
  }
  return s;
}

std::vector<std::vector<double>> read_rows(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream items(line);
    std::string cell;
    while (std::getline(items, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

void accel(const Setup& s, const double* q, const double* v, const double* tau, double* a) {
  double u[CTC_LAW_NV];
  for (int i = 0; i < CTC_LAW_NV; ++i) u[i] = tau[i] - s.viscous[i] * v[i];
  ctc_forward(q, v, u, a);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: export_loop setup.txt desired.csv [--full]\n";
    return 2;
  }
  static_assert(CTC_LAW_NQ == CTC_LAW_NV, "the example integrates q + h v: revolute and prismatic joints only");
  const Setup s = read_setup(argv[1]);
  const auto rows = read_rows(argv[2]);
  const int n = CTC_LAW_NV;
  if ((long)rows.size() != s.steps + 1 || (int)s.q0.size() != n || (int)s.names.size() != n) {
    std::cerr << "export_loop: setup.txt and desired.csv do not fit the law (nv = " << n << ")\n";
    return 2;
  }
  std::vector<double> buffer(CTC_LAW_STATE_DOUBLES);
  ctc_law_state* state = reinterpret_cast<ctc_law_state*>(buffer.data());
  ctc_law_init(state);
  double q[CTC_LAW_NQ], v[CTC_LAW_NV], tau[CTC_LAW_NV] = {0.0};
  double e_max[CTC_LAW_NV] = {0.0}, e_ssq[CTC_LAW_NV] = {0.0}, tau_max[CTC_LAW_NV] = {0.0};
  for (int i = 0; i < n; ++i) q[i] = s.q0[i], v[i] = s.v0[i];
  const double h = s.dt, h2 = 0.5 * h, h6 = h / 6.0;
  for (long k = 0; k <= s.steps; ++k) {
    const double* qd = rows[k].data();
    if (k % s.hold == 0 && ctc_law_step(state, k * s.dt, q, v, qd, qd + n, qd + 2 * n, tau) != 0) {
      std::cerr << "export_loop: the law returned an error at step " << k << "\n";
      return 1;
    }
    for (int i = 0; i < n; ++i) {
      const double e = qd[i] - q[i], a = std::fabs(e);
      if (a > e_max[i]) e_max[i] = a;
      e_ssq[i] += e * e;
      if (std::fabs(tau[i]) > tau_max[i]) tau_max[i] = std::fabs(tau[i]);
    }
    if (k == s.steps) break;
    double a1[CTC_LAW_NV], a2[CTC_LAW_NV], a3[CTC_LAW_NV], a4[CTC_LAW_NV];
    double q2[CTC_LAW_NQ], v2[CTC_LAW_NV], q3[CTC_LAW_NQ], v3[CTC_LAW_NV], q4[CTC_LAW_NQ], v4[CTC_LAW_NV];
    accel(s, q, v, tau, a1);
    for (int i = 0; i < n; ++i) q2[i] = q[i] + h2 * v[i], v2[i] = v[i] + h2 * a1[i];
    accel(s, q2, v2, tau, a2);
    for (int i = 0; i < n; ++i) q3[i] = q[i] + h2 * v2[i], v3[i] = v[i] + h2 * a2[i];
    accel(s, q3, v3, tau, a3);
    for (int i = 0; i < n; ++i) q4[i] = q[i] + h * v3[i], v4[i] = v[i] + h * a3[i];
    accel(s, q4, v4, tau, a4);
    for (int i = 0; i < n; ++i) {
      q[i] = q[i] + h6 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
      v[i] = v[i] + h6 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
  }
  std::printf("%-24s %14s %14s %16s\n", "joint", "max |e| [rad]", "rms e [rad]", "max |tau| [N m]");
  const double rows_n = static_cast<double>(s.steps + 1);
  for (int i = 0; i < n; ++i) {
    char e1[32], e2[32], t1[32];
    std::snprintf(e1, sizeof e1, "%.3e", e_max[i]);
    std::snprintf(e2, sizeof e2, "%.3e", std::sqrt(e_ssq[i] / rows_n));
    std::snprintf(t1, sizeof t1, "%.3f", tau_max[i]);
    std::printf("%-24s %14s %14s %16s\n", s.names[i].c_str(), e1, e2, t1);
  }
  if (argc > 3 && std::string(argv[3]) == "--full") {
    std::printf("full");
    for (int i = 0; i < n; ++i) std::printf(" %.17g %.17g %.17g", e_max[i], std::sqrt(e_ssq[i] / rows_n), tau_max[i]);
    std::printf("\n");
  }
  return 0;
}
