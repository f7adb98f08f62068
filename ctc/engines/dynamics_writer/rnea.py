r"""The recursive Newton–Euler algorithm of :func:`pinocchio.rnea`, unrolled joint by joint.

.. math::

    v_i = {}^iX_{\lambda(i)} v_{\lambda(i)} + S_i \dot q_i, \qquad
    a_i = {}^iX_{\lambda(i)} a_{\lambda(i)} + S_i \ddot q_i + v_i \times S_i \dot q_i, \qquad
    f_i = I_i a_i + v_i \times^* I_i v_i

    \tau_i = S_i^\top f_i + \mathrm{armature}_i\, \ddot q_i, \qquad
    f_{\lambda(i)} \mathrel{+}= {}^{\lambda(i)}X_i^* f_i

with the base's acceleration :math:`a_0 = -g` (gravity as an acceleration of the base), as Pinocchio does.
"""

from __future__ import annotations

from ctc.engines.dynamics_writer.algebra import Code, Scalar, add, cross, dot, matvec, mul, neg, sub, tmatvec, vadd
from ctc.engines.dynamics_writer.joints import Joint

__all__ = ["inertia_times", "rnea"]


def rnea(
    joints: list[Joint], code: Code, v: list[Scalar] | None, a: list[Scalar], gravity: list[Scalar]
) -> list[Scalar]:
    """τ of the unrolled RNEA (v None: zero velocity), one expression per joint, indexed by idx_v."""
    nb = len(joints)
    vel: list[tuple[list[Scalar], list[Scalar]]] = []
    acc: list[tuple[list[Scalar], list[Scalar]]] = []
    force: list[tuple[list[Scalar], list[Scalar]]] = []
    zero: list[Scalar] = [0.0, 0.0, 0.0]
    for jt in joints:
        vp, wp = vel[jt.parent] if jt.parent >= 0 else (zero, zero)
        ap, alp = acc[jt.parent] if jt.parent >= 0 else ([neg(g) for g in gravity], zero)
        rot, p = jt.rotation, jt.translation
        qd: Scalar = 0.0 if v is None else f"v[{jt.iv}]"
        qdd = a[jt.iv]
        sv = [mul(u, qd) for u in jt.axis]  # S qd, the joint's part
        # v_i = liMi^-1 v_parent + S qd: w = R^T w_p, v = R^T (v_p - p x w_p)
        w = code.vec(tmatvec(rot, wp))
        lin = code.vec(tmatvec(rot, [sub(x, y) for x, y in zip(vp, cross(p, wp), strict=True)]))
        w_joint, v_joint = (sv, zero) if jt.kind == "R" else (zero, sv)
        w, lin = code.vec(vadd(w, w_joint)), code.vec(vadd(lin, v_joint))
        vel.append((lin, w))
        # a_i = liMi^-1 a_parent + S qdd + v_i x (S qd)
        al = code.vec(tmatvec(rot, alp))
        aa = code.vec(tmatvec(rot, [sub(x, y) for x, y in zip(ap, cross(p, alp), strict=True)]))
        sa = [mul(u, qdd) for u in jt.axis]
        if jt.kind == "R":  # (v, w) x (0, s) = (v x s, w x s)
            aa, al = vadd(aa, cross(lin, sv)), vadd(vadd(al, sa), cross(w, sv))
        else:  # (v, w) x (s, 0) = (w x s, 0)
            aa, al = vadd(vadd(aa, sa), cross(w, sv)), al
        aa, al = code.vec(aa), code.vec(al)
        acc.append((aa, al))
        # f_i = I a_i + v_i x* (I v_i); I (v, w) = (m (v - c x w), Ic w + c x m (v - c x w))
        f_lin, f_ang = inertia_times(jt, aa, al, code)
        h_lin, h_ang = inertia_times(jt, lin, w, code)
        f_lin = code.vec(vadd(f_lin, cross(w, h_lin)))  # (v, w) x* (f, n) = (w x f, w x n + v x f)
        f_ang = code.vec(vadd(vadd(f_ang, cross(w, h_ang)), cross(lin, h_lin)))
        force.append((f_lin, f_ang))
    tau: list[Scalar] = [0.0] * nb
    for i in reversed(range(nb)):
        jt = joints[i]
        f_lin, f_ang = force[i]
        tau_i = dot(jt.axis, f_ang if jt.kind == "R" else f_lin)
        tau[jt.iv] = code.let(add(tau_i, mul(jt.armature, a[jt.iv])))
        if jt.parent >= 0:  # f_parent += liMi f_i: (R f, R n + p x R f)
            rf = code.vec(matvec(jt.rotation, f_lin))
            rn = code.vec(vadd(matvec(jt.rotation, f_ang), cross(jt.translation, rf)))
            pl, pa = force[jt.parent]
            force[jt.parent] = (code.vec(vadd(pl, rf)), code.vec(vadd(pa, rn)))
    return tau


def inertia_times(jt: Joint, v: list[Scalar], w: list[Scalar], code: Code) -> tuple[list[Scalar], list[Scalar]]:
    """The body's spatial inertia times a motion (v, w): (m (v − c × w), I_c w + c × m (v − c × w))."""
    lin = code.vec([mul(jt.mass, x) for x in [sub(a, b) for a, b in zip(v, cross(jt.lever, w), strict=True)]])
    return lin, code.vec(vadd(matvec(jt.inertia, w), cross(jt.lever, lin)))
