r"""The adaptive law's regressor products in C: :math:`Y\hat\Phi` and :math:`Y^\top s`, Φ̂ a run-time array.

The straight-line writer (:mod:`ctc.engines.dynamics_writer`) folds the model's inertias into its
constants; the adaptive law needs them as variables (its estimates Φ̂) and also the transposed
product :math:`Y^\top s`, which that writer does not produce. So this module writes one table-driven
C function, ``law_regressor``, over the model's kinematics (parents, joint kinds, axes, placements as
``static const`` tables) — the same recursion as Pinocchio's ``computeJointTorqueRegressor``.

With the standard regressor :math:`Y_0(q, v, a)` (body b's force :math:`f_b = I_b a_b + v_b \times^* I_b v_b`,
linear in its ten parameters: :math:`f_b = Z_b \Phi_b`; gravity as the base's acceleration), the
Slotine–Li regressor is the polarisation of :func:`ctc.regressor.mixed_regressor`:

.. math::

    Y = Y_0(q, 0, \ddot q_r) + \tfrac14\left[Y_0(q, \dot q + \dot q_r, 0) - Y_0(q, \dot q - \dot q_r, 0)\right]

    (Y\hat\Phi)_i = S_i^\top \sum_{b \succeq i} {}^iX_b^* f_b(\hat\Phi_b), \qquad
    (Y^\top s)_b = Z_b^\top u_b, \quad u_b = \sum_{i \preceq b} {}^bX_i S_i s_i

(u_b the velocity of body b were the joint velocities s), and :math:`Z^\top u` follows from
:math:`u \cdot (I w)` and :math:`u \cdot (v \times^* I v) = -(v \times u) \cdot (I v)`, with
:math:`I(\Phi)(w_l, w_\omega) = (m w_l + w_\omega \times h,\ I_O w_\omega + h \times w_l)`, h = m c and
:math:`I_O` the inertia about the joint frame's origin (Pinocchio's order ``m, mx, my, mz, Ixx, Ixy,
Iyy, Ixz, Iyz, Izz``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.engines.dynamics_writer.writer import joint_kind
from ctc.export.c_text import literal

__all__ = ["regressor_functions"]

_KIND_CODE = {"R": 0, "C": 1, "P": 2}


def _tables(model: pin.Model) -> list[str]:
    nj = model.njoints - 1
    parent, kind, iq, iv, axis, rot, trans = [], [], [], [], [], [], []
    for j in range(1, model.njoints):
        jk = joint_kind(model, j)
        assert jk is not None  # checked by law_of_controller
        parent.append(str(model.parents[j] - 1))
        kind.append(str(_KIND_CODE[jk.kind]))
        iq.append(str(model.joints[j].idx_q))
        iv.append(str(model.joints[j].idx_v))
        axis.append("{" + ", ".join(literal(x) for x in jk.axis) + "}")
        place = model.jointPlacements[j]
        rot.append("{" + ", ".join("{" + ", ".join(literal(x) for x in row) + "}" for row in place.rotation) + "}")
        trans.append("{" + ", ".join(literal(x) for x in place.translation) + "}")
    g = np.asarray(model.gravity.linear, dtype=float)
    return [
        f"#define LAW_NJ {nj}",
        f"static const int law_parent[LAW_NJ] = {{{', '.join(parent)}}}; /* -1: the base */",
        f"static const int law_kind[LAW_NJ] = {{{', '.join(kind)}}}; /* 0 revolute, 1 continuous, 2 prismatic */",
        f"static const int law_iq[LAW_NJ] = {{{', '.join(iq)}}};",
        f"static const int law_iv[LAW_NJ] = {{{', '.join(iv)}}};",
        f"static const double law_axis[LAW_NJ][3] = {{{', '.join(axis)}}};",
        f"static const double law_rot[LAW_NJ][3][3] = {{{', '.join(rot)}}}; /* placement in the parent */",
        f"static const double law_trans[LAW_NJ][3] = {{{', '.join(trans)}}};",
        f"static const double law_gravity[3] = {{{', '.join(literal(x) for x in g)}}};",
        "",
    ]


_FUNCTIONS = r"""
static void reg_cross(const double *a, const double *b, double *out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The joint's placement liMi in its parent: rotation R, translation p. */
static void reg_placement(const double *q, int j, double R[3][3], double p[3]) {
  const double *u = law_axis[j];
  int r, c, k;
  if (law_kind[j] == 2) {
    const double x = q[law_iq[j]];
    for (r = 0; r < 3; ++r) {
      p[r] = law_trans[j][r]
             + (law_rot[j][r][0] * (u[0] * x) + law_rot[j][r][1] * (u[1] * x) + law_rot[j][r][2] * (u[2] * x));
      for (c = 0; c < 3; ++c) R[r][c] = law_rot[j][r][c];
    }
  } else {
    double co, si, Rj[3][3], omc;
    if (law_kind[j] == 1) {
      co = q[law_iq[j]];
      si = q[law_iq[j] + 1];
    } else {
      co = cos(q[law_iq[j]]);
      si = sin(q[law_iq[j]]);
    }
    omc = 1.0 - co;
    /* Rodrigues: R = c 1 + s [u]x + (1 - c) u u^T */
    Rj[0][0] = co + omc * u[0] * u[0];
    Rj[0][1] = omc * u[0] * u[1] - si * u[2];
    Rj[0][2] = omc * u[0] * u[2] + si * u[1];
    Rj[1][0] = omc * u[1] * u[0] + si * u[2];
    Rj[1][1] = co + omc * u[1] * u[1];
    Rj[1][2] = omc * u[1] * u[2] - si * u[0];
    Rj[2][0] = omc * u[2] * u[0] - si * u[1];
    Rj[2][1] = omc * u[2] * u[1] + si * u[0];
    Rj[2][2] = co + omc * u[2] * u[2];
    for (r = 0; r < 3; ++r) {
      p[r] = law_trans[j][r];
      for (c = 0; c < 3; ++c) {
        double x = 0.0;
        for (k = 0; k < 3; ++k) x += law_rot[j][r][k] * Rj[k][c];
        R[r][c] = x;
      }
    }
  }
}

/* Motion m (linear, angular) of the parent seen in the child: (R^T (v - p x w), R^T w). */
static void reg_to_child(double R[3][3], const double *p, const double *m, double *out) {
  double pw[3], d[3];
  int c;
  reg_cross(p, m + 3, pw);
  d[0] = m[0] - pw[0]; d[1] = m[1] - pw[1]; d[2] = m[2] - pw[2];
  for (c = 0; c < 3; ++c) {
    out[c] = R[0][c] * d[0] + R[1][c] * d[1] + R[2][c] * d[2];
    out[3 + c] = R[0][c] * m[3] + R[1][c] * m[4] + R[2][c] * m[5];
  }
}

/* The spatial motion cross product (v, w) x (ul, uw) = (w x ul + v x uw, w x uw). */
static void reg_motion_cross(const double *m, const double *u, double *out) {
  double a[3], b[3];
  reg_cross(m + 3, u, a);
  reg_cross(m, u + 3, b);
  out[0] = a[0] + b[0]; out[1] = a[1] + b[1]; out[2] = a[2] + b[2];
  reg_cross(m + 3, u + 3, out + 3);
}

/* f = I(phi) w = (m wl + ww x h, I_O ww + h x wl). */
static void reg_inertia(const double *phi, const double *w, double *f) {
  const double m = phi[0], h[3] = {phi[1], phi[2], phi[3]};
  double wh[3], hw[3];
  reg_cross(w + 3, h, wh);
  reg_cross(h, w, hw);
  f[0] = m * w[0] + wh[0]; f[1] = m * w[1] + wh[1]; f[2] = m * w[2] + wh[2];
  f[3] = phi[4] * w[3] + phi[5] * w[4] + phi[7] * w[5] + hw[0];
  f[4] = phi[5] * w[3] + phi[6] * w[4] + phi[8] * w[5] + hw[1];
  f[5] = phi[7] * w[3] + phi[8] * w[4] + phi[9] * w[5] + hw[2];
}

/* f = I a + v x* (I v), body force of the standard regressor; (v, w) x* (f, n) = (w x f, w x n + v x f). */
static void reg_force(const double *phi, const double *vel, const double *acc, double *f) {
  double ia[6], iv[6], a[3], b[3], c[3];
  reg_inertia(phi, acc, ia);
  reg_inertia(phi, vel, iv);
  reg_cross(vel + 3, iv, a);
  reg_cross(vel + 3, iv + 3, b);
  reg_cross(vel, iv, c);
  f[0] = ia[0] + a[0]; f[1] = ia[1] + a[1]; f[2] = ia[2] + a[2];
  f[3] = ia[3] + b[0] + c[0]; f[4] = ia[4] + b[1] + c[1]; f[5] = ia[5] + b[2] + c[2];
}

/* g += k d(u . I(phi) w)/d phi, the ten entries in Pinocchio's order. */
static void reg_gradient(const double *u, const double *w, double k, double *g) {
  double a[3], b[3];
  reg_cross(u, w + 3, a);
  reg_cross(w, u + 3, b);
  g[0] += k * (u[0] * w[0] + u[1] * w[1] + u[2] * w[2]);
  g[1] += k * (a[0] + b[0]);
  g[2] += k * (a[1] + b[1]);
  g[3] += k * (a[2] + b[2]);
  g[4] += k * (u[3] * w[3]);
  g[5] += k * (u[3] * w[4] + u[4] * w[3]);
  g[6] += k * (u[4] * w[4]);
  g[7] += k * (u[3] * w[5] + u[5] * w[3]);
  g[8] += k * (u[4] * w[5] + u[5] * w[4]);
  g[9] += k * (u[5] * w[5]);
}

/* g += k Z(vel, acc)^T u: u . f = u . I acc - (vel x u) . I vel. */
static void reg_transposed(const double *u, const double *vel, const double *acc, double k, double *g) {
  double vu[6];
  reg_gradient(u, acc, k, g);
  reg_motion_cross(vel, u, vu);
  reg_gradient(vu, vel, -k, g);
}

/* yphi = Y(q, v, vr, ar) phi, yts = Y^T s: Y the Slotine-Li regressor (armature apart), by polarisation. */
static void law_regressor(const double *q, const double *v, const double *vr, const double *ar, const double *s,
                          const double *phi, double *yphi, double *yts) {
  double R[LAW_NJ][3][3], p[LAW_NJ][3];
  double vel[3][LAW_NJ][6], acc[3][LAW_NJ][6], u[LAW_NJ][6], f[LAW_NJ][6];
  const double weight[3] = {1.0, 0.25, -0.25};
  int j, k, c;
  for (j = 0; j < LAW_NJ * 10; ++j) yts[j] = 0.0;
  for (j = 0; j < LAW_NJ; ++j) {
    const int iv = law_iv[j], par = law_parent[j], prismatic = law_kind[j] == 2;
    const double *ax = law_axis[j];
    double qd[3], qdd[3], sv[6], base[6];
    reg_placement(q, j, R[j], p[j]);
    qd[0] = 0.0; qd[1] = v[iv] + vr[iv]; qd[2] = v[iv] - vr[iv];
    qdd[0] = ar[iv]; qdd[1] = 0.0; qdd[2] = 0.0;
    for (k = 0; k < 3; ++k) {
      double sq[6], sa[6], vx[6];
      for (c = 0; c < 6; ++c) sq[c] = sa[c] = 0.0;
      for (c = 0; c < 3; ++c) {
        sq[(prismatic ? 0 : 3) + c] = ax[c] * qd[k];
        sa[(prismatic ? 0 : 3) + c] = ax[c] * qdd[k];
      }
      if (par < 0) {
        for (c = 0; c < 6; ++c) vel[k][j][c] = sq[c];
        for (c = 0; c < 6; ++c) base[c] = 0.0;
        base[0] = -law_gravity[0]; base[1] = -law_gravity[1]; base[2] = -law_gravity[2];
        reg_to_child(R[j], p[j], base, acc[k][j]);
      } else {
        reg_to_child(R[j], p[j], vel[k][par], vel[k][j]);
        for (c = 0; c < 6; ++c) vel[k][j][c] += sq[c];
        reg_to_child(R[j], p[j], acc[k][par], acc[k][j]);
      }
      reg_motion_cross(vel[k][j], sq, vx);
      for (c = 0; c < 6; ++c) acc[k][j][c] += sa[c] + vx[c];
    }
    for (c = 0; c < 6; ++c) sv[c] = 0.0;
    for (c = 0; c < 3; ++c) sv[(prismatic ? 0 : 3) + c] = ax[c] * s[iv];
    if (par < 0) {
      for (c = 0; c < 6; ++c) u[j][c] = sv[c];
    } else {
      reg_to_child(R[j], p[j], u[par], u[j]);
      for (c = 0; c < 6; ++c) u[j][c] += sv[c];
    }
    for (c = 0; c < 6; ++c) f[j][c] = 0.0;
    for (k = 0; k < 3; ++k) {
      double fk[6];
      reg_force(phi + 10 * j, vel[k][j], acc[k][j], fk);
      for (c = 0; c < 6; ++c) f[j][c] += weight[k] * fk[c];
      reg_transposed(u[j], vel[k][j], acc[k][j], weight[k], yts + 10 * j);
    }
  }
  for (j = LAW_NJ - 1; j >= 0; --j) {
    const int par = law_parent[j];
    const double *ax = law_axis[j];
    const double *fj = law_kind[j] == 2 ? f[j] : f[j] + 3;
    yphi[law_iv[j]] = ax[0] * fj[0] + ax[1] * fj[1] + ax[2] * fj[2];
    if (par >= 0) { /* f_parent += liMi f_j = (R f, R n + p x R f) */
      double rf[3], rn[3], pr[3];
      for (c = 0; c < 3; ++c) {
        rf[c] = R[j][c][0] * f[j][0] + R[j][c][1] * f[j][1] + R[j][c][2] * f[j][2];
        rn[c] = R[j][c][0] * f[j][3] + R[j][c][1] * f[j][4] + R[j][c][2] * f[j][5];
      }
      reg_cross(p[j], rf, pr);
      for (c = 0; c < 3; ++c) {
        f[par][c] += rf[c];
        f[par][3 + c] += rn[c] + pr[c];
      }
    }
  }
}
"""


def regressor_functions(model: pin.Model) -> list[str]:
    """The C lines of ``law_regressor(q, v, vr, ar, s, phi, yphi, yts)`` for this model (module docstring)."""
    return [*_tables(model), _FUNCTIONS.strip("\n"), ""]
