r"""The articulated-body algorithm of :func:`pinocchio.aba`, unrolled joint by joint: q̈ = M(q)⁻¹ (u − h(q, v)).

Featherstone's three passes (Rigid Body Dynamics Algorithms, 2008, Table 7.1), in Pinocchio's
conventions (motion (linear, angular) in each joint's frame, armature added to :math:`D_i`):

.. math::

    &\text{1 (base to tips):}\quad v_i = {}^iX_{\lambda(i)} v_{\lambda(i)} + S_i \dot q_i, \quad
    c_i = v_i \times S_i \dot q_i, \quad I^A_i = I_i, \quad p^A_i = v_i \times^* I_i v_i

    &\text{2 (tips to base):}\quad U_i = I^A_i S_i, \quad D_i = S_i^\top U_i + \mathrm{armature}_i, \quad
    u_i = u_i - S_i^\top p^A_i,

    &\qquad I^a_i = I^A_i - U_i D_i^{-1} U_i^\top, \quad p^a_i = p^A_i + I^a_i c_i + U_i D_i^{-1} u_i, \quad
    I^A_{\lambda(i)} \mathrel{+}= {}^{\lambda(i)}X_i^* I^a_i\, {}^iX_{\lambda(i)}, \quad
    p^A_{\lambda(i)} \mathrel{+}= {}^{\lambda(i)}X_i^* p^a_i

    &\text{3 (base to tips):}\quad a'_i = {}^iX_{\lambda(i)} a_{\lambda(i)} + c_i, \quad
    \ddot q_i = D_i^{-1} (u_i - U_i^\top a'_i), \quad a_i = a'_i + S_i \ddot q_i

with :math:`a_0 = -g`. Why the ABA and not CRBA + a factorisation of M: its work and its C grow as
nv on any tree (M of a chain is dense: nv² entries whatever the factorisation's sparsity), and a
body's articulated inertia of the last joint of a branch is a constant folded at generation time.
The congruence :math:`X^* I X` is written in two steps, the joint's own motion (a rotation about
its axis, a translation along it: sparse) then the joint's placement (a constant, often the identity
rotation): both fold far more than the product of the two would. A rotation about a coordinate axis
turns each 3×3 block's in-plane part by the double angle (cos 2θ, sin 2θ once per joint): 18
operations for a symmetric block instead of 30.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from ctc.engines.dynamics_writer.algebra import (
    Code,
    Mat,
    Scalar,
    Vec,
    add,
    cross,
    div,
    dot,
    matvec,
    mul,
    neg,
    sub,
    tmatvec,
    vadd,
)
from ctc.engines.dynamics_writer.joints import Joint
from ctc.exceptions import KernelUnavailable

__all__ = ["Inertia6", "aba"]


class Inertia6(NamedTuple):
    """A symmetric spatial (articulated) inertia in blocks: f = A v + B w, n = Bᵀ v + C w.

    Attributes:
        a: the linear–linear block, 3×3 symmetric [kg].
        b: the linear–angular block, 3×3 [kg m].
        c: the angular–angular block, 3×3 symmetric [kg m²].
    """

    a: Mat
    b: Mat
    c: Mat


def _skew(p: Vec) -> Mat:
    return [[0.0, neg(p[2]), p[1]], [p[2], 0.0, neg(p[0])], [neg(p[1]), p[0], 0.0]]


def _matmul(x: Mat, y: Mat) -> Mat:
    return [[dot(x[i], [y[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]


def _symmetric(entry: Callable[[int, int], Scalar], code: Code) -> Mat:
    """The 3×3 symmetric matrix of ``entry(i, j)`` for i ≤ j, each written once."""
    out: Mat = [[0.0] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            out[i][j] = out[j][i] = code.let(entry(i, j))
    return out


def _lets(m: Mat, code: Code) -> Mat:
    """Each entry of ``m`` that is an operation as a temporary (constants, names and negations stay)."""
    return [[code.let(x) if isinstance(x, str) and " " in x else x for x in row] for row in m]


def body_inertia(jt: Joint) -> Inertia6:
    """The body's spatial inertia about the joint's origin (constants): A = m 1, B = −m [c]×, C = I_c − m [c]×²."""
    m, cx = jt.mass, _skew(jt.lever)
    cc = _matmul(cx, cx)
    a: Mat = [[m if i == j else 0.0 for j in range(3)] for i in range(3)]
    b: Mat = [[-m * float(cx[i][j]) for j in range(3)] for i in range(3)]
    c: Mat = [[float(jt.inertia[i][j]) - m * float(cc[i][j]) for j in range(3)] for i in range(3)]
    return Inertia6(a, b, c)


def _rotate(y: Inertia6, r: Mat, code: Code) -> Inertia6:
    """R Y Rᵀ block by block (the inertia seen from a frame rotated by R)."""
    ra, rb, rc = (_lets(_matmul(r, m), code) for m in y)
    b = _lets([[dot(rb[i], r[j]) for j in range(3)] for i in range(3)], code)
    return Inertia6(_symmetric(lambda i, j: dot(ra[i], r[j]), code), b, _symmetric(lambda i, j: dot(rc[i], r[j]), code))


def _translate(y: Inertia6, p: Vec, code: Code) -> Inertia6:
    """The inertia about a point −p from its origin: A, B − A P, C + P B + (P B)ᵀ − P A P with P = [p]×."""
    px = _skew(p)
    ap = _lets(_matmul(y.a, px), code)
    pb = _lets(_matmul(px, y.b), code)
    b = _lets([[sub(y.b[i][j], ap[i][j]) for j in range(3)] for i in range(3)], code)

    def c(i: int, j: int) -> Scalar:
        return add(y.c[i][j], pb[i][j], pb[j][i], neg(dot(px[i], [ap[k][j] for k in range(3)])))

    return Inertia6(y.a, b, _symmetric(c, code))


def _aligned(axis: Vec) -> int | None:
    """The coordinate axis k a joint turns about (its axis e_k), or None."""
    hits = [k for k in range(3) if axis[k] == 1.0]
    return hits[0] if len(hits) == 1 and sum(1 for x in axis if x != 0.0) == 1 else None


class _Plane(NamedTuple):
    """A rotation by θ about e_k: R_ii = R_jj = c, R_ji = −R_ij = s on the plane (i, j) = (k + 1, k + 2) mod 3."""

    i: int
    j: int
    c: Scalar
    s: Scalar
    c2: Scalar  # cos 2θ = c² − s²
    s2: Scalar  # sin 2θ = 2 c s


def _plane(k: int, c: Scalar, s: Scalar, code: Code) -> _Plane:
    c2 = code.let(sub(mul(c, c), mul(s, s)))
    return _Plane((k + 1) % 3, (k + 2) % 3, c, s, c2, code.let(mul(2.0, mul(c, s))))


def _half(a: Scalar, b: Scalar, code: Code) -> tuple[Scalar, Scalar]:
    """((a + b) / 2, (a − b) / 2)."""
    return code.let(mul(add(a, b), 0.5)), code.let(mul(sub(a, b), 0.5))


def _turn(x: Scalar, y: Scalar, r: _Plane) -> tuple[Scalar, Scalar]:
    """The rotation of the in-plane pair (x, y): (c x − s y, s x + c y)."""
    return sub(mul(r.c, x), mul(r.s, y)), add(mul(r.s, x), mul(r.c, y))


def _turn_symmetric(m: Mat, r: _Plane, k: int, code: Code) -> Mat:
    """R M Rᵀ of a symmetric M by the double angle: the in-plane block through (cos 2θ, sin 2θ), 18 operations."""
    i, j = r.i, r.j
    mean, half = _half(m[i][i], m[j][j], code)
    x = code.let(sub(mul(half, r.c2), mul(m[i][j], r.s2)))
    out: Mat = [[0.0] * 3 for _ in range(3)]
    out[k][k] = m[k][k]
    out[i][i], out[j][j] = code.let(add(mean, x)), code.let(sub(mean, x))
    out[i][j] = out[j][i] = code.let(add(mul(half, r.s2), mul(m[i][j], r.c2)))
    ik, jk = _turn(m[i][k], m[j][k], r)
    out[i][k] = out[k][i] = code.let(ik)
    out[j][k] = out[k][j] = code.let(jk)
    return out


def _turn_general(m: Mat, r: _Plane, k: int, code: Code) -> Mat:
    """R M Rᵀ of any M by the double angle: its in-plane block's symmetric part turns by 2θ, the rest stays."""
    i, j = r.i, r.j
    mean, half = _half(m[i][i], m[j][j], code)
    sym, skew = _half(m[i][j], m[j][i], code)
    x = code.let(sub(mul(half, r.c2), mul(sym, r.s2)))
    turned = code.let(add(mul(half, r.s2), mul(sym, r.c2)))
    out: Mat = [[0.0] * 3 for _ in range(3)]
    out[k][k] = m[k][k]
    out[i][i], out[j][j] = code.let(add(mean, x)), code.let(sub(mean, x))
    out[i][j], out[j][i] = code.let(add(turned, skew)), code.let(sub(turned, skew))
    out[i][k], out[j][k] = code.vec(list(_turn(m[i][k], m[j][k], r)))
    out[k][i], out[k][j] = code.vec(list(_turn(m[k][i], m[k][j], r)))
    return out


def _own_rotation(y: Inertia6, jt: Joint, code: Code) -> Inertia6:
    """R_J Y R_Jᵀ for the joint's own rotation: by the double angle about an axis e_k, else as any rotation."""
    assert jt.own_rotation is not None
    k = _aligned(jt.axis)
    if k is None:
        return _rotate(y, _lets(jt.own_rotation, code), code)
    i, j = (k + 1) % 3, (k + 2) % 3
    r = _plane(k, jt.own_rotation[i][i], jt.own_rotation[j][i], code)
    return Inertia6(_turn_symmetric(y.a, r, k, code), _turn_general(y.b, r, k, code), _turn_symmetric(y.c, r, k, code))


def _to_parent(y: Inertia6, jt: Joint, code: Code) -> Inertia6:
    """X* Y X in the parent's frame: through the joint's own motion, then through its constant placement."""
    if jt.own_rotation is not None:
        y = _own_rotation(y, jt, code)
    if jt.own_translation is not None:
        y = _translate(y, code.vec(jt.own_translation), code)
    return _translate(_rotate(y, jt.placement_rotation, code), jt.placement_translation, code)


def _plus(x: Inertia6, y: Inertia6, code: Code) -> Inertia6:
    def both(i: int, j: int, k: int) -> Scalar:
        return add(x[k][i][j], y[k][i][j])

    b = _lets([[both(i, j, 1) for j in range(3)] for i in range(3)], code)
    return Inertia6(_symmetric(lambda i, j: both(i, j, 0), code), b, _symmetric(lambda i, j: both(i, j, 2), code))


def _times(y: Inertia6, v: Vec, w: Vec) -> tuple[Vec, Vec]:
    """Y (v, w) = (A v + B w, Bᵀ v + C w)."""
    return vadd(matvec(y.a, v), matvec(y.b, w)), vadd(tmatvec(y.b, v), matvec(y.c, w))


class _Body(NamedTuple):
    """What passes 1 and 2 leave of a joint for pass 3."""

    c_lin: Vec
    c_ang: Vec
    u: Vec  # U = I^A S, (linear, angular) stacked: shape (6,)
    d_inv: Scalar
    u_bias: Scalar  # u_i - S^T p^A_i


def aba(joints: list[Joint], code: Code, u: Vec, gravity: Vec) -> Vec:
    """q̈ of the unrolled ABA for joint torques ``u`` (names or constants, indexed by idx_v), one per joint."""
    inertias: list[Inertia6] = []
    biases: list[tuple[Vec, Vec]] = []
    accels: list[tuple[Vec, Vec]] = []
    vel: list[tuple[Vec, Vec]] = []
    for jt in joints:  # pass 1
        lin, w, c = _velocity(jt, code, vel)
        vel.append((lin, w))
        accels.append(c)
        y = body_inertia(jt)
        h_lin, h_ang = _times(y, lin, w)
        h_lin, h_ang = code.vec(h_lin), code.vec(h_ang)
        biases.append((code.vec(cross(w, h_lin)), code.vec(vadd(cross(w, h_ang), cross(lin, h_lin)))))
        inertias.append(y)
    bodies: list[_Body | None] = [None] * len(joints)
    for i in reversed(range(len(joints))):  # pass 2
        bodies[i] = _articulate(joints[i], code, inertias, biases, accels[i], u, i)
    return _accelerations(joints, code, bodies, gravity)


def _velocity(jt: Joint, code: Code, vel: list[tuple[Vec, Vec]]) -> tuple[Vec, Vec, tuple[Vec, Vec]]:
    """v_i = X v_parent + S qd (linear, angular) and c_i = v_i × S qd."""
    zero: Vec = [0.0, 0.0, 0.0]
    vp, wp = vel[jt.parent] if jt.parent >= 0 else (zero, zero)
    sv = [mul(x, f"v[{jt.iv}]") for x in jt.axis]
    w = tmatvec(jt.rotation, wp)
    lin = tmatvec(jt.rotation, [sub(x, y) for x, y in zip(vp, cross(jt.translation, wp), strict=True)])
    if jt.kind == "R":  # (v, w) x (0, s) = (v x s, w x s)
        w = code.vec(vadd(code.vec(w), sv))
        lin = code.vec(lin)
        return lin, w, (code.vec(cross(lin, sv)), code.vec(cross(w, sv)))
    lin, w = code.vec(vadd(code.vec(lin), sv)), code.vec(w)  # (v, w) x (s, 0) = (w x s, 0)
    return lin, w, (code.vec(cross(w, sv)), zero)


def _articulate(
    jt: Joint, code: Code, inertias: list[Inertia6], biases: list[tuple[Vec, Vec]], c: tuple[Vec, Vec], u: Vec, i: int
) -> _Body:
    """Pass 2 at joint ``i``: U, D⁻¹, u − Sᵀ p^A; the articulated inertia and bias force handed to its parent."""
    y, (p_lin, p_ang) = inertias[i], biases[i]
    if jt.kind == "R":  # S = (0, axis)
        big_u = [*code.vec(matvec(y.b, jt.axis)), *code.vec(matvec(y.c, jt.axis))]
    else:  # S = (axis, 0)
        big_u = [*code.vec(matvec(y.a, jt.axis)), *code.vec(tmatvec(y.b, jt.axis))]
    d = add(dot(jt.axis, big_u[3:] if jt.kind == "R" else big_u[:3]), jt.armature)
    if isinstance(d, float) and not d > 0.0:
        raise KernelUnavailable(
            f"generated dynamics: joint {jt.name!r} has no inertia about its axis (D = {d!r}): M is singular",
            joint=jt.name,
        )
    d_inv = code.let(div(1.0, d))
    u_bias = code.let(sub(u[jt.iv], dot(jt.axis, p_ang if jt.kind == "R" else p_lin)))
    body = _Body(c[0], c[1], big_u, d_inv, u_bias)
    if jt.parent < 0:
        return body
    ud = code.vec([mul(x, d_inv) for x in big_u])  # U D^-1, (6,)
    ia = Inertia6(
        _symmetric(lambda r, s: sub(y.a[r][s], mul(big_u[r], ud[s])), code),
        _lets([[sub(y.b[r][s], mul(big_u[r], ud[3 + s])) for s in range(3)] for r in range(3)], code),
        _symmetric(lambda r, s: sub(y.c[r][s], mul(big_u[3 + r], ud[3 + s])), code),
    )
    ic_lin, ic_ang = _times(ia, *c)
    pa_lin = code.vec([add(p_lin[k], ic_lin[k], mul(ud[k], u_bias)) for k in range(3)])
    pa_ang = code.vec([add(p_ang[k], ic_ang[k], mul(ud[3 + k], u_bias)) for k in range(3)])
    inertias[jt.parent] = _plus(inertias[jt.parent], _to_parent(ia, jt, code), code)
    rf = code.vec(matvec(jt.rotation, pa_lin))  # X* (f, n) = (R f, R n + p x R f)
    rn = code.vec(vadd(matvec(jt.rotation, pa_ang), cross(jt.translation, rf)))
    q_lin, q_ang = biases[jt.parent]
    biases[jt.parent] = (code.vec(vadd(q_lin, rf)), code.vec(vadd(q_ang, rn)))
    return body


def _accelerations(joints: list[Joint], code: Code, bodies: list[_Body | None], gravity: Vec) -> Vec:
    """Pass 3: a'_i = X a_parent + c_i, q̈_i = D⁻¹ (u_i − Uᵀ a'_i), a_i = a'_i + S q̈_i (a_0 = −g)."""
    qdd: Vec = [0.0] * len(joints)
    acc: list[tuple[Vec, Vec]] = []
    parents = {jt.parent for jt in joints}
    base: tuple[Vec, Vec] = ([neg(g) for g in gravity], [0.0, 0.0, 0.0])
    for i, (jt, body) in enumerate(zip(joints, bodies, strict=True)):
        assert body is not None
        ap, alp = acc[jt.parent] if jt.parent >= 0 else base
        al = vadd(tmatvec(jt.rotation, alp), body.c_ang)
        aa = vadd(tmatvec(jt.rotation, [sub(x, y) for x, y in zip(ap, cross(jt.translation, alp), strict=True)]),
                  body.c_lin)  # fmt: skip
        aa, al = code.vec(aa), code.vec(al)
        qdd[jt.iv] = x = code.let(mul(sub(body.u_bias, dot(body.u, [*aa, *al])), body.d_inv))
        sa = [mul(k, x) for k in jt.axis]
        if i not in parents:  # a tip: its acceleration is read by no other joint
            acc.append((aa, al))
            continue
        acc.append((code.vec(vadd(aa, sa)), al) if jt.kind == "P" else (aa, code.vec(vadd(al, sa))))
    return qdd
