r"""The C of the task-space law (:class:`ctc.controller.task_space.TaskSpace`), for :mod:`ctc.export.c_code`.

Each step as ``TaskSpace.task_torque`` computes it, in world coordinates (``LOCAL_WORLD_ALIGNED``):

- ``law_frame``: the placements of the joints that support the frame, root first,
  :math:`{}^oM_j = {}^oM_{\lambda(j)}\,M_j\,X_J(q_j)` (the joints' placements as constants; a continuous joint's
  (cos, sin) read as they are), then the frame's on its parent joint; with the world axis :math:`a_j` of each,
  the velocities :math:`\omega_j = \omega_\lambda + a_j\dot q_j` (revolute),
  :math:`v_j = v_\lambda + \omega_\lambda\times r_j\ (+\,a_j\dot q_j)` (prismatic) of the joint origins
  (:math:`r_j = p_j - p_\lambda`), their classical accelerations at q̈ = 0,
  :math:`\dot\omega_j = \dot\omega_\lambda + (\omega_\lambda\times a_j)\dot q_j`,
  :math:`\ddot p_j = \ddot p_\lambda + \dot\omega_\lambda\times r_j + \omega_\lambda\times(\omega_\lambda\times r_j)
  \ (+\,2(\omega_\lambda\times a_j)\dot q_j)`, the frame's ν = (ṗ, ω) and J̇q̇ = (p̈, ω̇) (what
  ``pin.getFrameVelocity`` and ``pin.getFrameClassicalAcceleration`` give after ``forwardKinematics(q, q̇, 0)``),
  and the Jacobian's columns :math:`(a_j\times(p - p_j),\ a_j)` (revolute), :math:`(a_j,\ 0)` (prismatic);
- ``law_log3``: Pinocchio 4.1's ``log3`` (``pinocchio/src/spatial/log.hxx``) line by line: the matrix
  renormalised, θ from the trace with its expansions within ``prec`` = ε^(1/3) of 0 and π, θ/sin θ or its
  series, and near π (cos θ < −1 + prec) the axis from the largest diagonal entry; its sums in Eigen's
  order (the trace d0 + (d1 + d2)), so that it equals ``pin.log3`` to the bit. Its argument
  :math:`R_{des}R^\top` is summed as numpy's BLAS (OpenBLAS with FMA) sums ``rot_des @ R.T``:
  ``fma(a2, b2, fma(a1, b1, a0 b0))``. That matters: just off log3's series near π
  (π − θ ≈ 4e-3 .. 3e-2), θ/sin θ turns one ulp of the argument into 1e-11 of the rotation error. The
  frame's placement is Pinocchio's to the bit too (``law_mul33``: Eigen's order of 3 × 3 products);
- ``law_smallest_eigenvalue``: σ_min² of the m × m matrix J_S J_Sᵀ by cyclic Jacobi rotations;
- ``law_solve``: (J_S J_Sᵀ + λ² I) y = rhs by Gaussian elimination with partial pivoting;
- ``law_task_eval``: e, ė, a*, the posture q̈_0, λ², q̈* = J_Sᵀ y + q̈_0, τ = RNEA(q, q̇, q̈*) (+ F̂).

The frame's desired motion ``x`` is 24 doubles, the :class:`ctc.engines.contract.TaskGrid` row's order:
p_des [m] (3), R_des row-major (9), ν_des = (ṗ_des [m/s], ω_des [rad/s]) (6), ν̇_des (6).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.engines.dynamics_writer.writer import joint_kind
from ctc.export.c_text import literal, matvec
from ctc.export.law import ExportedLaw, ExportedTask

__all__ = ["TARGET_SIZE", "task_functions", "x_des_vector"]

#: Doubles of x_des: p_des (3), R_des row-major (9), ν_des (6), ν̇_des (6).
TARGET_SIZE = 24
#: Pinocchio's ``TaylorSeriesExpansion<double>::precision<2>()`` = ε^(1/3), the bound of log3's expansions.
LOG3_PRECISION = float(np.finfo(float).eps) ** (1.0 / 3.0)


def x_des_vector(p: np.ndarray, rot: np.ndarray, nu: np.ndarray, dnu: np.ndarray) -> np.ndarray:
    """x_des as ``ctc_law_task_*`` take it, shape (24,): p [m] (3,), R (3, 3) row-major, ν (6,), ν̇ (6,)."""
    return np.concatenate([np.ravel(p), np.asarray(rot, dtype=float).reshape(9), np.ravel(nu), np.ravel(dnu)])


def _vec(values: np.ndarray) -> str:
    return "{" + ", ".join(literal(x) for x in np.ravel(values)) + "}"


def _unaligned_rotation(axis: np.ndarray) -> list[str]:
    """``X`` = exp(θ[u]×) from c, s as Pinocchio's ``toRotationMatrix(axis, cos, sin)`` writes it (row-major)."""
    u = [literal(x) for x in np.asarray(axis, dtype=float)]
    return ["    double X[9], sa[3], ca[3], tmp;",
            *(f"    sa[{k}] = s * {u[k]}; ca[{k}] = (1.0 - c) * {u[k]};" for k in range(3)),
            f"    tmp = ca[0] * {u[1]}; X[1] = tmp - sa[2]; X[3] = tmp + sa[2];",
            f"    tmp = ca[0] * {u[2]}; X[2] = tmp + sa[1]; X[6] = tmp - sa[1];",
            f"    tmp = ca[1] * {u[2]}; X[5] = tmp - sa[0]; X[7] = tmp + sa[0];",
            *(f"    X[{4 * k}] = ca[{k}] * {u[k]} + c;" for k in range(3))]  # fmt: skip


#: Per frame axis of a revolute joint: (the column kept, the column turned = c col[m0] + s col[m1], (m0, m1), the
#: column crossed = col[a] x col[b], (a, b)), as ``TransformRevoluteTpl::se3Action`` writes R_j X_J.
_ALIGNED = {0: (0, 1, (1, 2), 2, (0, 1)), 1: (1, 2, (2, 0), 0, (1, 2)), 2: (2, 0, (0, 1), 1, (2, 0))}


def _aligned_rotation(axis: int) -> list[str]:
    """``Rl`` = Rj X_J for a joint about a frame axis, as Pinocchio's ``TransformRevolute::se3Action`` (columns)."""
    kept, turned, (m0, m1), crossed, (a, b) = _ALIGNED[axis]
    return [f"    for (i = 0; i < 3; ++i) Rl[3 * i + {kept}] = Rj[3 * i + {kept}];",
            f"    for (i = 0; i < 3; ++i) Rl[3 * i + {turned}] = c * Rj[3 * i + {m0}] + s * Rj[3 * i + {m1}];",
            f"    Rl[{crossed}] = Rl[3 + {a}] * Rl[6 + {b}] - Rl[6 + {a}] * Rl[3 + {b}];",
            f"    Rl[3 + {crossed}] = Rl[6 + {a}] * Rl[{b}] - Rl[{a}] * Rl[6 + {b}];",
            f"    Rl[6 + {crossed}] = Rl[{a}] * Rl[3 + {b}] - Rl[3 + {a}] * Rl[{b}];"]  # fmt: skip


def _placement(model: pin.Model, j: int, parent: int) -> list[str]:
    """C for R{j}, p{j}: ``oMi = oMi[parent] * (jointPlacement * M_J(q))`` in Pinocchio's own operations.

    The joint's placement ``Rj``, ``tj`` (constants) and its motion: about or along a frame axis (RX, RUBZ, PY,
    ...: Pinocchio's specialised products), or about or along any axis (``toRotationMatrix``, a general
    product); the products as Eigen evaluates 3 × 3 ones (``law_mul33``), so the frame's rotation, whose log3
    is taken, is Pinocchio's to the bit.
    """
    joint = model.joints[j]
    short = joint.shortname().removeprefix("JointModel")
    kind = joint_kind(model, j)
    assert kind is not None
    iq = joint.idx_q
    aligned = short in ("RX", "RY", "RZ", "RUBX", "RUBY", "RUBZ", "PX", "PY", "PZ")
    lines = ["    double Rl[9], tl[3];"]
    if kind.kind in "RC":
        cs = f"c = cos(q[{iq}]), s = sin(q[{iq}])" if kind.kind == "R" else f"c = q[{iq}], s = q[{iq + 1}]"
        lines.append(f"    const double {cs};")
        if aligned:
            lines += _aligned_rotation("XYZ".index(short[-1]))
        else:
            lines += [*_unaligned_rotation(kind.axis), "    law_mul33(Rj, X, Rl);"]
        lines.append("    for (i = 0; i < 3; ++i) tl[i] = tj[i];")
    elif aligned:
        axis = "XYZ".index(short[-1])
        lines += ["    for (i = 0; i < 9; ++i) Rl[i] = Rj[i];",
                  f"    for (i = 0; i < 3; ++i) tl[i] = tj[i] + Rj[3 * i + {axis}] * q[{iq}];"]  # fmt: skip
    else:
        u = [literal(x) for x in kind.axis]
        lines += ["    for (i = 0; i < 9; ++i) Rl[i] = Rj[i];",
                  f"    {{ const double d[3] = {{{u[0]} * q[{iq}], {u[1]} * q[{iq}], {u[2]} * q[{iq}]}};",
                  "      law_mul3(Rj, d, t); }",
                  "    for (i = 0; i < 3; ++i) tl[i] = tj[i] + t[i];"]  # fmt: skip
    if parent == 0:
        lines += [f"    for (i = 0; i < 9; ++i) R{j}[i] = Rl[i];", f"    for (i = 0; i < 3; ++i) p{j}[i] = tl[i];"]
    else:
        lines += [f"    law_mul33(R{parent}, Rl, R{j});",
                  f"    law_mul3(R{parent}, tl, t);",
                  f"    for (i = 0; i < 3; ++i) p{j}[i] = p{parent}[i] + t[i];"]  # fmt: skip
    return lines


def _frame(law: ExportedLaw, task: ExportedTask) -> list[str]:
    """``law_frame``: the frame's placement, ν, J̇q̇ at q̈ = 0 and the 6 × nv Jacobian (module docstring)."""
    model = law.model
    frame = model.frames[task.frame_id]
    parent = int(frame.parentJoint)
    support = [int(j) for j in model.supports[parent]][1:]  # root first, the universe left out
    lines = ["/* The frame's world placement (p, R row-major), velocity nu = (pdot, omega), classical acceleration",
             " * at qdd = 0 (pddot, omegadot) and Jacobian J (6 x nv, row-major), all LOCAL_WORLD_ALIGNED. */",
             "static void law_frame(const double *q, const double *v, double *p, double *R, double *nu, double *acc,",
             "                      double *J) {",
             "  static const double R0[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};",
             "  static const double z0[3] = {0.0, 0.0, 0.0};",
             "  const double *Rp = R0, *pp = z0, *wp = z0, *vp = z0, *alp = z0, *acp = z0;",
             "  double r[3], t[3], u[3], wa[3];",
             "  int i;",
             "  (void)q; (void)v;",
             *(f"  double R{j}[9], p{j}[3], w{j}[3], v{j}[3], al{j}[3], ac{j}[3], ax{j}[3];" for j in support),
             "  for (i = 0; i < 6 * CTC_LAW_NV; ++i) J[i] = 0.0;"]  # fmt: skip
    for j in support:
        kind = joint_kind(model, j)
        assert kind is not None  # checked by law_of_controller
        placement = model.jointPlacements[j]
        rot_p, trans_p = np.asarray(placement.rotation), np.asarray(placement.translation)
        axis_p = rot_p @ kind.axis  # the axis in the parent's frame (constant)
        lam = int(model.parents[j])
        iv = model.joints[j].idx_v
        if lam != 0:
            lines.append(f"  Rp = R{lam}; pp = p{lam}; wp = w{lam}; vp = v{lam}; alp = al{lam}; acp = ac{lam};")
        else:
            lines.append("  Rp = R0; pp = z0; wp = z0; vp = z0; alp = z0; acp = z0;")
        lines.append(f"  {{ /* joint {model.names[j]!r}: {dict(R='revolute', C='continuous', P='prismatic')[kind.kind]}"
                     f", axis {kind.axis.tolist()} */")  # fmt: skip
        lines.append(f"    static const double Rj[9] = {_vec(rot_p)}, tj[3] = {_vec(trans_p)}, aj[3] = {_vec(axis_p)};")
        lines += _placement(model, j, lam)
        lines += [f"    law_mul3(Rp, aj, ax{j});",
                  f"    for (i = 0; i < 3; ++i) r[i] = p{j}[i] - pp[i];",
                  f"    law_cross(wp, ax{j}, wa); /* the axis' rate */",
                  "    law_cross(wp, r, u);",
                  f"    for (i = 0; i < 3; ++i) v{j}[i] = vp[i] + u[i];",
                  "    law_cross(wp, u, t);",
                  "    law_cross(alp, r, u);",
                  f"    for (i = 0; i < 3; ++i) ac{j}[i] = (acp[i] + u[i]) + t[i];"]  # fmt: skip
        if kind.kind in "RC":
            lines += [f"    for (i = 0; i < 3; ++i) w{j}[i] = wp[i] + ax{j}[i] * v[{iv}];",
                      f"    for (i = 0; i < 3; ++i) al{j}[i] = alp[i] + wa[i] * v[{iv}];"]  # fmt: skip
        else:
            lines += [f"    for (i = 0; i < 3; ++i) w{j}[i] = wp[i];",
                      f"    for (i = 0; i < 3; ++i) al{j}[i] = alp[i];",
                      f"    for (i = 0; i < 3; ++i) v{j}[i] = v{j}[i] + ax{j}[i] * v[{iv}];",
                      f"    for (i = 0; i < 3; ++i) ac{j}[i] = ac{j}[i] + 2.0 * wa[i] * v[{iv}];"]  # fmt: skip
        lines.append("  }")
    rot_f, trans_f = np.asarray(frame.placement.rotation), np.asarray(frame.placement.translation)
    end = support[-1] if support else None
    if end is None:  # a frame on the universe: fixed, no joint moves it
        lines += [f"  {{ static const double Rf[9] = {_vec(rot_f)}, tf[3] = {_vec(trans_f)};",
                  "    for (i = 0; i < 9; ++i) R[i] = Rf[i];",
                  "    for (i = 0; i < 3; ++i) p[i] = tf[i];",
                  "    for (i = 0; i < 6; ++i) { nu[i] = 0.0; acc[i] = 0.0; }",
                  "  }",
                  "  (void)Rp; (void)pp; (void)wp; (void)vp; (void)alp; (void)acp; (void)r; (void)t; (void)u;",
                  "  (void)wa;",
                  "}", ""]  # fmt: skip
        return lines
    lines += [f"  {{ /* the frame {frame.name!r} on joint {model.names[end]!r} */",
              f"    static const double Rf[9] = {_vec(rot_f)}, tf[3] = {_vec(trans_f)};",
              f"    law_mul33(R{end}, Rf, R);",
              f"    law_mul3(R{end}, tf, r);",
              f"    for (i = 0; i < 3; ++i) p[i] = p{end}[i] + r[i];",
              f"    law_cross(w{end}, r, u);",
              f"    for (i = 0; i < 3; ++i) {{ nu[i] = v{end}[i] + u[i]; nu[3 + i] = w{end}[i]; }}",
              f"    law_cross(w{end}, u, t);",
              f"    law_cross(al{end}, r, u);",
              f"    for (i = 0; i < 3; ++i) {{ acc[i] = (ac{end}[i] + u[i]) + t[i]; acc[3 + i] = al{end}[i]; }}",
              "  }"]  # fmt: skip
    for j in support:
        kind = joint_kind(model, j)
        assert kind is not None
        iv = model.joints[j].idx_v
        if kind.kind in "RC":
            lines += [f"  for (i = 0; i < 3; ++i) r[i] = p[i] - p{j}[i];",
                      f"  law_cross(ax{j}, r, u);",
                      f"  for (i = 0; i < 3; ++i) {{ J[i * CTC_LAW_NV + {iv}] = u[i]; "
                      f"J[(3 + i) * CTC_LAW_NV + {iv}] = ax{j}[i]; }}"]  # fmt: skip
        else:
            lines.append(f"  for (i = 0; i < 3; ++i) J[i * CTC_LAW_NV + {iv}] = ax{j}[i];")
    return [*lines, "  (void)Rp; (void)pp; (void)wp; (void)vp; (void)alp; (void)acp;", "}", ""]


def _helpers() -> list[str]:
    return ["/* C = A B, y = A x (3 x 3 row-major), c = a x b.",
            " * The sums in Eigen's order for fixed 3 x 3 products (rows 0, 1 as one packet, row 2 alone), so that",
            " * placements are Pinocchio's to the bit. */",
            "static void law_mul33(const double *A, const double *B, double *C) {",
            "  int j;",
            "  for (j = 0; j < 3; ++j) {",
            "    C[j] = (A[0] * B[j] + A[1] * B[3 + j]) + A[2] * B[6 + j];",
            "    C[3 + j] = (A[3] * B[j] + A[4] * B[3 + j]) + A[5] * B[6 + j];",
            "    C[6 + j] = A[6] * B[j] + (A[7] * B[3 + j] + A[8] * B[6 + j]);",
            "  }",
            "}",
            "",
            "static void law_mul3(const double *A, const double *x, double *y) {",
            "  y[0] = (A[0] * x[0] + A[1] * x[1]) + A[2] * x[2];",
            "  y[1] = (A[3] * x[0] + A[4] * x[1]) + A[5] * x[2];",
            "  y[2] = A[6] * x[0] + (A[7] * x[1] + A[8] * x[2]);",
            "}",
            "",
            "static void law_cross(const double *a, const double *b, double *c) {",
            "  c[0] = a[1] * b[2] - a[2] * b[1];",
            "  c[1] = a[2] * b[0] - a[0] * b[2];",
            "  c[2] = a[0] * b[1] - a[1] * b[0];",
            "}",
            ""]  # fmt: skip


def _log3() -> list[str]:
    """``law_log3``: Pinocchio 4.1's ``log3_impl::run`` and ``internal::compute_theta_axis`` (module docstring)."""
    eps = literal(float(np.finfo(float).eps))
    prec = literal(LOG3_PRECISION)
    pi = literal(np.pi)
    return ["/* Near theta = pi: the axis from diagonal entry i0 (pinocchio's internal::compute_theta_axis). */",
            "static void law_theta_axis(int i0, double val, const double *R, double *angle, double *axis) {",
            "  const int i1 = (i0 + 1) % 3, i2 = (i0 + 2) % 3;",
            f"  const double s = sqrt(val + {eps} + {eps} * {eps}) * (R[3 * i2 + i1] >= R[3 * i1 + i2] ? 1.0 : -1.0);",
            "  double w, norm;",
            "  axis[i0] = s / 2.0;",
            "  axis[i1] = 1.0 / (2.0 * s) * (R[3 * i1 + i0] + R[3 * i0 + i1]);",
            "  axis[i2] = 1.0 / (2.0 * s) * (R[3 * i2 + i0] + R[3 * i0 + i2]);",
            "  w = 1.0 / (2.0 * s) * (R[3 * i2 + i1] - R[3 * i1 + i2]);",
            "  norm = sqrt((axis[0] * axis[0] + axis[1] * axis[1]) + axis[2] * axis[2]);",
            "  *angle = 2.0 * atan2(norm, w);",
            "  axis[0] = axis[0] / norm; axis[1] = axis[1] / norm; axis[2] = axis[2] / norm;",
            "}",
            "",
            "/* out = log3(M) (3 x 3 row-major): pinocchio 4.1's log3, branch for branch. */",
            "static void law_log3(const double *M, double *out) {",
            "  double R[9], n0, n1, tr, c, val[3], th[3], ax[3][3], ths, axs[3], theta, anti[3], n2, t;",
            "  int k, best;",
            "  n0 = sqrt((M[0] * M[0] + M[3] * M[3]) + M[6] * M[6]);",
            "  n1 = sqrt((M[1] * M[1] + M[4] * M[4]) + M[7] * M[7]);",
            "  for (k = 0; k < 3; ++k) { R[3 * k] = M[3 * k] / n0; R[3 * k + 1] = M[3 * k + 1] / n1; }",
            "  R[2] = R[3] * R[7] - R[6] * R[4]; /* col2 = col0 x col1 */",
            "  R[5] = R[6] * R[1] - R[0] * R[7];",
            "  R[8] = R[0] * R[4] - R[3] * R[1];",
            "  R[0] = R[4] * R[8] - R[7] * R[5]; /* col0 = col1 x col2 */",
            "  R[3] = R[7] * R[2] - R[1] * R[8];",
            "  R[6] = R[1] * R[5] - R[4] * R[2];",
            "  tr = R[0] + (R[4] + R[8]); /* Eigen's unrolled sum of the diagonal: d0 + (d1 + d2) */",
            "  c = (tr - 1.0) / 2.0;",
            "  for (k = 0; k < 3; ++k) {",
            "    val[k] = ((2.0 * R[4 * k] - tr) + 1.0);",
            "    law_theta_axis(k, val[k], R, &th[k], ax[k]);",
            "  }",
            "  best = val[0] >= val[1] ? (val[0] >= val[2] ? 0 : 2) : (val[1] >= val[2] ? 1 : 2);",
            "  ths = th[best];",
            "  for (k = 0; k < 3; ++k) axs[k] = ax[best][k];",
            "  {",
            f"    const double expansion = sqrt(2.0 * (1.0 - c) + {eps} * {eps});",
            f"    theta = tr <= 3.0 - {prec} ? (tr >= -1.0 + {prec} ? acos(c) : {pi} - expansion) : expansion;",
            "  }",
            "  anti[0] = 0.5 * (R[7] - R[5]);",
            "  anti[1] = 0.5 * (R[2] - R[6]);",
            "  anti[2] = 0.5 * (R[3] - R[1]);",
            "  n2 = (anti[0] * anti[0] + anti[1] * anti[1]) + anti[2] * anti[2];",
            f"  t = theta >= {prec} ? theta / sin(theta) : (1.0 + n2 / 6.0) + n2 * n2 * 3.0 / 40.0;",
            f"  if (c >= -1.0 + {prec}) {{",
            "    for (k = 0; k < 3; ++k) out[k] = t * anti[k];",
            "  } else {",
            "    for (k = 0; k < 3; ++k) out[k] = ths * axs[k];",
            "  }",
            "}",
            ""]  # fmt: skip


def _linear_algebra() -> list[str]:
    """``law_smallest_eigenvalue`` (cyclic Jacobi) and ``law_solve`` (partial pivoting), m × m row-major."""
    return ["/* The smallest eigenvalue of the symmetric m x m matrix A (row-major): cyclic Jacobi rotations until",
            " * the off-diagonal part is below 1e-18 of the whole (at most 60 sweeps). */",
            "static double law_smallest_eigenvalue(const double *A) {",
            "  enum { m = CTC_LAW_TASK_AXES };",
            "  double a[m * m], total = 0.0, least;",
            "  int i, j, k, sweep;",
            "  for (i = 0; i < m * m; ++i) { a[i] = A[i]; total += A[i] * A[i]; }",
            "  for (sweep = 0; sweep < 60; ++sweep) {",
            "    double off = 0.0;",
            "    for (i = 0; i < m; ++i)",
            "      for (j = i + 1; j < m; ++j) off += a[i * m + j] * a[i * m + j];",
            "    if (off <= 1e-36 * total) break;",
            "    for (i = 0; i < m; ++i) {",
            "      for (j = i + 1; j < m; ++j) {",
            "        double theta, t, c, s;",
            "        if (a[i * m + j] == 0.0) continue;",
            "        theta = (a[j * m + j] - a[i * m + i]) / (2.0 * a[i * m + j]);",
            "        t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(1.0 + theta * theta));",
            "        c = 1.0 / sqrt(1.0 + t * t);",
            "        s = t * c;",
            "        for (k = 0; k < m; ++k) { /* A J */",
            "          const double x = a[k * m + i], y = a[k * m + j];",
            "          a[k * m + i] = c * x - s * y;",
            "          a[k * m + j] = s * x + c * y;",
            "        }",
            "        for (k = 0; k < m; ++k) { /* J^T (A J) */",
            "          const double x = a[i * m + k], y = a[j * m + k];",
            "          a[i * m + k] = c * x - s * y;",
            "          a[j * m + k] = s * x + c * y;",
            "        }",
            "      }",
            "    }",
            "  }",
            "  least = a[0];",
            "  for (i = 1; i < m; ++i) least = a[i * m + i] < least ? a[i * m + i] : least;",
            "  return least;",
            "}",
            "",
            "/* b <- A^-1 b, A m x m row-major (overwritten): Gaussian elimination with partial pivoting. */",
            "static void law_solve(double *A, double *b) {",
            "  enum { m = CTC_LAW_TASK_AXES };",
            "  int i, j, k;",
            "  for (k = 0; k < m; ++k) {",
            "    int pivot = k;",
            "    for (i = k + 1; i < m; ++i) pivot = fabs(A[i * m + k]) > fabs(A[pivot * m + k]) ? i : pivot;",
            "    if (pivot != k) {",
            "      double x;",
            "      for (j = 0; j < m; ++j) {",
            "        x = A[k * m + j]; A[k * m + j] = A[pivot * m + j]; A[pivot * m + j] = x;",
            "      }",
            "      x = b[k]; b[k] = b[pivot]; b[pivot] = x;",
            "    }",
            "    for (i = k + 1; i < m; ++i) {",
            "      const double f = A[i * m + k] / A[k * m + k];",
            "      for (j = k; j < m; ++j) A[i * m + j] = A[i * m + j] - f * A[k * m + j];",
            "      b[i] = b[i] - f * b[k];",
            "    }",
            "  }",
            "  for (i = m - 1; i >= 0; --i) {",
            "    double sum = b[i];",
            "    for (j = i + 1; j < m; ++j) sum = sum - A[i * m + j] * b[j];",
            "    b[i] = sum / A[i * m + i];",
            "  }",
            "}",
            ""]  # fmt: skip


def _task_eval(law: ExportedLaw, task: ExportedTask) -> list[str]:
    """``law_task_eval``: τ of the task-space law at a measured state, the posture and x_des (module docstring)."""
    m, nv = task.m, law.nv
    rotation = any(r >= 3 for r in task.rows)
    eps2 = literal(task.threshold * task.threshold)
    lines = ["/* The task-space law: tau at the measured (q, v), the posture (qd, vd, ad) and the frame's x. */",
             "static void law_task_eval(const double *q, const double *v, const double *qd, const double *vd,",
             "                          const double *ad, const double *x, double *tau) {",
             f"  double p[3], R[9], nu[6], bias[6], J[6 * {nv}], Js[{m * nv}], e[{m}], ed[{m}], dnu[{m}];",
             f"  double kde[{m}], as[{m}], rhs[{m}], A[{m * m}], eq[{nv}], ve[{nv}], kdv[{nv}], qdd0[{nv}], qdd[{nv}];",
             "  double sigma2, lam;",
             "  int i, j;",
             "  (void)vd; /* a posture gain may leave it unused */",
             "  law_frame(q, v, p, R, nu, bias, J);"]  # fmt: skip
    if rotation:
        lines += ["  {", "    double Re[9], lg[3]; /* log3(R_des R^T), R_des R^T summed by fma as numpy's BLAS does */",
                  "    for (i = 0; i < 3; ++i)",
                  "      for (j = 0; j < 3; ++j)",
                  "        Re[3 * i + j] = fma(x[3 + 3 * i + 2], R[3 * j + 2], fma(x[3 + 3 * i + 1], R[3 * j + 1], "
                  "x[3 + 3 * i] * R[3 * j]));",
                  "    law_log3(Re, lg);"]  # fmt: skip
        lines += [f"    e[{i}] = lg[{r - 3}];" for i, r in enumerate(task.rows) if r >= 3]
        lines.append("  }")
    for i, r in enumerate(task.rows):
        if r < 3:
            lines.append(f"  e[{i}] = x[{r}] - p[{r}];")
        lines += [f"  ed[{i}] = x[{12 + r}] - nu[{r}];", f"  dnu[{i}] = x[{18 + r}];"]
    lines += [*matvec("kde", task.kd, "ed", "dnu"),
              *matvec("as", task.kp, "e", "kde"),
              "  law_difference(q, qd, eq);",
              f"  for (i = 0; i < {nv}; ++i) ve[i] = vd[i] - v[i];",
              *matvec("kdv", law.kd, "ve", "ad"),
              *matvec("qdd0", law.kp, "eq", "kdv")]  # fmt: skip
    lines += [f"  for (j = 0; j < {nv}; ++j) Js[{i} * {nv} + j] = J[{r} * {nv} + j];" for i, r in enumerate(task.rows)]
    lines += [f"  rhs[{i}] = as[{i}] - bias[{r}];" for i, r in enumerate(task.rows)]
    lines += [f"  for (i = 0; i < {m}; ++i) {{",
              "    double s = 0.0;",
              f"    for (j = 0; j < {nv}; ++j) s += Js[i * {nv} + j] * qdd0[j];",
              "    rhs[i] = rhs[i] - s;",
              f"    for (j = 0; j < {m}; ++j) {{",
              "      double a = 0.0;",
              "      int k;",
              f"      for (k = 0; k < {nv}; ++k) a += Js[i * {nv} + k] * Js[j * {nv} + k];",
              f"      A[i * {m} + j] = a;",
              "    }",
              "  }",
              "  sigma2 = law_smallest_eigenvalue(A);",
              "  sigma2 = sigma2 > 0.0 ? sigma2 : 0.0;",
              f"  lam = sigma2 < {eps2} ? {eps2} - sigma2 : 0.0; /* damped only below the threshold */",
              f"  for (i = 0; i < {m}; ++i) A[i * {m} + i] = A[i * {m} + i] + lam;",
              "  law_solve(A, rhs);",
              f"  for (j = 0; j < {nv}; ++j) {{",
              "    double s = 0.0;",
              f"    for (i = 0; i < {m}; ++i) s += Js[i * {nv} + j] * rhs[i];",
              "    qdd[j] = s + qdd0[j];",
              "  }",
              "  law_rnea(q, v, qdd, tau);"]  # fmt: skip
    if law.compensation == "model":
        lines.append("  law_friction(v, tau);")
    elif law.compensation == "desired":
        lines.append("  law_friction(vd, tau);")
    return [*lines, "}", ""]


def task_functions(law: ExportedLaw) -> list[str]:
    """The C functions of the task-space law, ``law_task_eval`` last (module docstring)."""
    task = law.task
    assert task is not None
    lines = _helpers() + _frame(law, task)
    if any(r >= 3 for r in task.rows):
        lines += _log3()
    return lines + _linear_algebra() + _task_eval(law, task)
