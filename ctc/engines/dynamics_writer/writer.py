r"""The C writer: a model's RNEA and forward dynamics as straight-line C with its numbers as constants.

For a fixed-base tree of revolute, continuous (nq = 2: q = (cos θ, sin θ)) and prismatic joints, no
mimic joint, :func:`c_source` writes the recursive Newton–Euler algorithm of :func:`pinocchio.rnea`
unrolled joint by joint, with the model's placements, axes, inertias, armature and gravity as literal
constants and every product with a constant 0 or 1 left out, and the forward dynamics

.. math::

    M(q)\,\ddot q = u - h(q, \dot q), \qquad M_{:,j} = \mathrm{RNEA}(q, 0, e_j)\big|_{g = 0}, \qquad
    h = \mathrm{RNEA}(q, \dot q, 0)

solved by an unrolled Cholesky factorisation (the columns of M by unit accelerations: the terms of
bodies that do not move with joint j vanish at generation time). Conventions are Pinocchio's
(spatial motion = (linear, angular) in the joint frame, ``jointPlacements`` from the parent joint;
a continuous joint's (cos θ, sin θ) used as given, as Pinocchio does). ``model.armature`` is in both,
as in Pinocchio's RNEA and ABA; ``model.rotorInertia`` is in neither (Pinocchio's RNEA ignores it).

Every constant written is a finite number: a model with a number that is not (a placement, inertia,
armature or gravity; named by joint), or whose constants overflow when folded, is refused, never
written as ``inf`` or ``nan``. The C grows as nv² (104 lines for the two-link arm, 1 305 for the Panda,
13 536 for a 30-joint chain): ``max_lines`` stops the writer at a bound instead of writing past it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ctc.exceptions import KernelUnavailable

__all__ = ["JointKind", "c_source", "joint_kind", "non_finite", "unsupported_joint"]

#: Pinocchio's joint models the generator writes (``shortname()`` without "JointModel"), by kind:
#: "R" revolute (nq = 1), "C" continuous (revolute unbounded, nq = 2), "P" prismatic.
_KINDS = {
    **dict.fromkeys(("RX", "RY", "RZ", "RevoluteUnaligned"), "R"),
    **dict.fromkeys(("RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned"), "C"),
    **dict.fromkeys(("PX", "PY", "PZ", "PrismaticUnaligned"), "P"),
}

Scalar = float | str  # a literal constant, or the name of a C variable (or a parenthesised expression)


@dataclass(frozen=True)
class JointKind:
    """What the generator needs of a joint: its kind and its unit axis.

    Attributes:
        kind: "R" (revolute), "C" (continuous: q = (cos θ, sin θ)) or "P" (prismatic).
        axis: the joint axis in the joint frame, shape (3,) (Pinocchio's motion subspace S).
    """

    kind: str
    axis: np.ndarray


def joint_kind(model: pin.Model, i: int) -> JointKind | None:
    """The kind and axis of joint ``i`` (1 … njoints − 1), or None for a joint the generator does not write."""
    joint = model.joints[i]
    kind = _KINDS.get(joint.shortname().removeprefix("JointModel"))
    if kind is None:
        return None
    data = joint.createData()
    joint.calc(data, pin.neutral(model))
    s = np.asarray(data.S, dtype=float).reshape(6)  # (linear, angular)
    return JointKind(kind, s[3:].copy() if kind in "RC" else s[:3].copy())


def unsupported_joint(model: pin.Model) -> tuple[str, str] | None:
    """The first joint the generator cannot write and why, as (joint name, reason); None when it writes them all."""
    for i in range(1, model.njoints):
        if joint_kind(model, i) is None:
            short = model.joints[i].shortname().removeprefix("JointModel")
            what = "mimic" if "Mimic" in short else short
            return model.names[i], (
                f"joint {model.names[i]!r} is a {what} joint (revolute, continuous and prismatic joints only)"
            )
    return None


class _TooLong(Exception):
    """The C being written has passed its bound of lines."""


class _Code:
    """Straight-line C: scalars fold at generation time, intermediate results go to named temporaries."""

    def __init__(self, max_lines: float = math.inf) -> None:
        self.lines: list[str] = []
        self._count = 0
        self.max_lines = max_lines

    def let(self, value: Scalar) -> Scalar:
        """``value`` as a constant or a variable (an expression is assigned to a new temporary)."""
        if isinstance(value, float) or value.isidentifier() or value.replace("[", "").replace("]", "").isidentifier():
            return value
        if len(self.lines) >= self.max_lines:
            raise _TooLong
        name = f"t{self._count}"
        self._count += 1
        self.lines.append(f"  const double {name} = {value};")
        return name

    def vec(self, values: list[Scalar]) -> list[Scalar]:
        return [self.let(x) for x in values]


def _lit(x: Scalar) -> str:
    if isinstance(x, float):
        if not math.isfinite(x):  # the model's numbers are finite (checked): a product of them overflowed
            raise KernelUnavailable(
                f"generated dynamics: a constant of the model's C is {x!r} (a product of the model's numbers "
                "overflows): not written as C"
            )
        text = repr(x)
        return f"({text})" if x < 0 else text
    return x


def _mul(a: Scalar, b: Scalar) -> Scalar:
    if isinstance(a, float) and isinstance(b, float):
        return a * b
    if (isinstance(a, float) and a == 0.0) or (isinstance(b, float) and b == 0.0):
        return 0.0
    if isinstance(a, float) and a == 1.0:
        return b
    if isinstance(b, float) and b == 1.0:
        return a
    return f"({_lit(a)} * {_lit(b)})"


def _add(*terms: Scalar) -> Scalar:
    live = [t for t in terms if not (isinstance(t, float) and t == 0.0)]
    if not live:
        return 0.0
    if len(live) == 1:
        return live[0]
    if all(isinstance(t, float) for t in live):
        return float(sum(live))  # type: ignore[arg-type]
    return "(" + " + ".join(_lit(t) for t in live) + ")"


def _neg(a: Scalar) -> Scalar:
    return -a if isinstance(a, float) else f"(-{a})"


def _sub(a: Scalar, b: Scalar) -> Scalar:
    return _add(a, _neg(b))


def _dot(a: list[Scalar], b: list[Scalar]) -> Scalar:
    return _add(*(_mul(x, y) for x, y in zip(a, b, strict=True)))


def _cross(a: list[Scalar], b: list[Scalar]) -> list[Scalar]:
    return [
        _sub(_mul(a[1], b[2]), _mul(a[2], b[1])),
        _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
        _sub(_mul(a[0], b[1]), _mul(a[1], b[0])),
    ]


def _matvec(m: list[list[Scalar]], x: list[Scalar]) -> list[Scalar]:
    return [_dot(row, x) for row in m]


def _tmatvec(m: list[list[Scalar]], x: list[Scalar]) -> list[Scalar]:
    return [_dot([m[r][c] for r in range(3)], x) for c in range(3)]


def _vadd(a: list[Scalar], b: list[Scalar]) -> list[Scalar]:
    return [_add(x, y) for x, y in zip(a, b, strict=True)]


def _consts(x: np.ndarray) -> list[Scalar]:
    return [float(v) for v in x]


@dataclass
class _Joint:
    parent: int
    kind: str  # "R", "C" or "P"
    axis: list[Scalar]
    iv: int  # idx_v: its entry of v, a, tau
    rotation: list[list[Scalar]]  # liMi's rotation (q-dependent)
    translation: list[Scalar]  # liMi's translation
    mass: float
    lever: list[Scalar]
    inertia: list[list[Scalar]]  # about the centre of mass, in the joint frame
    armature: float


def _joints(model: pin.Model, code: _Code) -> list[_Joint]:
    """The placement liMi of every joint in its parent, from q, with the joint's constants."""
    out: list[_Joint] = []
    for i in range(1, model.njoints):
        jk = joint_kind(model, i)
        assert jk is not None  # checked by c_source
        iq, iv = model.joints[i].idx_q, model.joints[i].idx_v
        place = model.jointPlacements[i]
        rp: list[list[Scalar]] = [_consts(row) for row in place.rotation]
        tp = _consts(place.translation)
        rotation: list[list[Scalar]]
        if jk.kind == "P":
            rotation = rp
            translation = code.vec(_vadd(tp, _matvec(rp, [_mul(float(u), f"q[{iq}]") for u in jk.axis])))
        else:
            c: Scalar = f"q[{iq}]"  # a continuous joint's (cos, sin)
            s: Scalar = f"q[{iq + 1}]"
            if jk.kind == "R":
                c, s = code.let(f"cos(q[{iq}])"), code.let(f"sin(q[{iq}])")
            rj = _axis_rotation(jk.axis, c, s, code)
            rotation = [code.vec([_dot(rp[r], [rj[m][col] for m in range(3)]) for col in range(3)]) for r in range(3)]
            translation = tp
        inertia = model.inertias[i]
        rows: list[list[Scalar]] = [_consts(row) for row in inertia.inertia]
        out.append(
            _Joint(model.parents[i] - 1, "P" if jk.kind == "P" else "R", _consts(jk.axis), iv, rotation, translation,
                   float(inertia.mass), _consts(inertia.lever), rows, float(model.armature[iv]))
        )  # fmt: skip
    return out


def _axis_rotation(axis: np.ndarray, c: Scalar, s: Scalar, code: _Code) -> list[list[Scalar]]:
    """The rotation by the joint angle about a unit axis: exact c/s patterns for x, y, z, else Rodrigues."""
    for k in range(3):
        if axis[k] == 1.0 and np.count_nonzero(axis) == 1:
            i, j = (k + 1) % 3, (k + 2) % 3
            r: list[list[Scalar]] = [[0.0] * 3 for _ in range(3)]
            r[k][k], r[i][i], r[j][j], r[i][j], r[j][i] = 1.0, c, c, _neg(s), s
            return r
    omc = code.let(_sub(1.0, c))
    u = [float(x) for x in axis]
    skew = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]]
    outer = [[u[a] * u[b] for b in range(3)] for a in range(3)]
    return [
        [_add(c if a == b else 0.0, _mul(s, skew[a][b]), _mul(omc, outer[a][b])) for b in range(3)] for a in range(3)
    ]


def _rnea(
    joints: list[_Joint], code: _Code, v: list[Scalar] | None, a: list[Scalar], gravity: list[Scalar]
) -> list[Scalar]:
    """τ of the unrolled RNEA (v None: zero velocity), one expression per joint."""
    nb = len(joints)
    vel: list[tuple[list[Scalar], list[Scalar]]] = []
    acc: list[tuple[list[Scalar], list[Scalar]]] = []
    force: list[tuple[list[Scalar], list[Scalar]]] = []
    zero: list[Scalar] = [0.0, 0.0, 0.0]
    for jt in joints:
        vp, wp = vel[jt.parent] if jt.parent >= 0 else (zero, zero)
        ap, alp = acc[jt.parent] if jt.parent >= 0 else ([_neg(g) for g in gravity], zero)
        rot, p = jt.rotation, jt.translation
        qd: Scalar = 0.0 if v is None else f"v[{jt.iv}]"
        qdd = a[jt.iv]
        sv = [_mul(u, qd) for u in jt.axis]  # S qd, the joint's part
        # v_i = liMi^-1 v_parent + S qd: w = R^T w_p, v = R^T (v_p - p x w_p)
        w = code.vec(_tmatvec(rot, wp))
        lin = code.vec(_tmatvec(rot, [_sub(x, y) for x, y in zip(vp, _cross(p, wp), strict=True)]))
        w_joint, v_joint = (sv, zero) if jt.kind == "R" else (zero, sv)
        w, lin = code.vec(_vadd(w, w_joint)), code.vec(_vadd(lin, v_joint))
        vel.append((lin, w))
        # a_i = liMi^-1 a_parent + S qdd + v_i x (S qd)
        al = code.vec(_tmatvec(rot, alp))
        aa = code.vec(_tmatvec(rot, [_sub(x, y) for x, y in zip(ap, _cross(p, alp), strict=True)]))
        sa = [_mul(u, qdd) for u in jt.axis]
        if jt.kind == "R":  # (v, w) x (0, s) = (v x s, w x s)
            aa, al = _vadd(aa, _cross(lin, sv)), _vadd(_vadd(al, sa), _cross(w, sv))
        else:  # (v, w) x (s, 0) = (w x s, 0)
            aa, al = _vadd(_vadd(aa, sa), _cross(w, sv)), al
        aa, al = code.vec(aa), code.vec(al)
        acc.append((aa, al))
        # f_i = I a_i + v_i x* (I v_i); I (v, w) = (m (v - c x w), Ic w + c x m (v - c x w))
        f_lin, f_ang = _inertia_times(jt, aa, al, code)
        h_lin, h_ang = _inertia_times(jt, lin, w, code)
        f_lin = code.vec(_vadd(f_lin, _cross(w, h_lin)))  # (v, w) x* (f, n) = (w x f, w x n + v x f)
        f_ang = code.vec(_vadd(_vadd(f_ang, _cross(w, h_ang)), _cross(lin, h_lin)))
        force.append((f_lin, f_ang))
    tau: list[Scalar] = [0.0] * nb
    for i in reversed(range(nb)):
        jt = joints[i]
        f_lin, f_ang = force[i]
        tau_i = _dot(jt.axis, f_ang if jt.kind == "R" else f_lin)
        tau[jt.iv] = code.let(_add(tau_i, _mul(jt.armature, a[jt.iv])))
        if jt.parent >= 0:  # f_parent += liMi f_i: (R f, R n + p x R f)
            rf = code.vec(_matvec(jt.rotation, f_lin))
            rn = code.vec(_vadd(_matvec(jt.rotation, f_ang), _cross(jt.translation, rf)))
            pl, pa = force[jt.parent]
            force[jt.parent] = (code.vec(_vadd(pl, rf)), code.vec(_vadd(pa, rn)))
    return tau


def _inertia_times(jt: _Joint, v: list[Scalar], w: list[Scalar], code: _Code) -> tuple[list[Scalar], list[Scalar]]:
    lin = code.vec([_mul(jt.mass, x) for x in [_sub(a, b) for a, b in zip(v, _cross(jt.lever, w), strict=True)]])
    return lin, code.vec(_vadd(_matvec(jt.inertia, w), _cross(jt.lever, lin)))


def non_finite(model: pin.Model) -> tuple[str, str] | None:
    """The first joint with a number that is not finite, and which (joint name, what); None when all are finite.

    Checked: each joint's placement in its parent, its body's inertia (mass, centre of mass, rotational
    inertia), its armature; gravity (named "gravity").
    """
    if not np.all(np.isfinite(model.gravity.linear)):
        return "gravity", f"gravity {np.asarray(model.gravity.linear).tolist()}"
    for i in range(1, model.njoints):
        inertia, iv, nv_i = model.inertias[i], model.joints[i].idx_v, model.joints[i].nv
        parts = {
            "placement": model.jointPlacements[i].homogeneous,
            "inertia": inertia.toDynamicParameters(),
            "armature": np.asarray(model.armature)[iv : iv + nv_i],
        }
        for what, x in parts.items():
            if not np.all(np.isfinite(x)):
                return model.names[i], f"{what} {np.asarray(x).ravel().tolist()}"
    return None


def c_source(model: pin.Model, *, max_lines: int | None = None, bound: str = "") -> str:
    """The C file: ``ctc_rnea(q, v, a, tau)`` and ``ctc_forward(q, v, u, acc)`` for this model.

    ``q`` has nq entries, ``v``, ``a``, ``tau``, ``u`` and ``acc`` nv; both functions are pure (no state, no
    allocation), so the kernel's threads may call them at once.

    Args:
        model: the model to write.
        max_lines: the most lines of C to write (None: no bound); the writer stops once past it.
        bound: what the bound is, for the message (e.g. "the bound of generated code (15000)").

    Raises:
        KernelUnavailable: the model has a joint the generator does not write (see :func:`unsupported_joint`),
            a number that is not finite (:func:`non_finite`; the joint named) or constants that overflow, or
            its C is longer than ``max_lines``.
    """
    bad = unsupported_joint(model)
    if bad is not None:
        raise KernelUnavailable(f"generated dynamics: {bad[1]}", joint=bad[0])
    wrong = non_finite(model)
    if wrong is not None:
        where = "the model's" if wrong[0] == "gravity" else f"joint {wrong[0]!r}'s"
        raise KernelUnavailable(
            f"generated dynamics: {where} {wrong[1]} is not finite: not written as C",
            joint=None if wrong[0] == "gravity" else wrong[0],
        )
    limit = math.inf if max_lines is None else max_lines
    try:
        lines = _functions(model, limit)
    except _TooLong:
        lines = None
    if lines is None or len(lines) > limit:
        tail = f", {bound}" if bound else ""
        raise KernelUnavailable(
            f"generated dynamics: the model's C (nv = {model.nv}) is longer than {max_lines} lines{tail}"
        )
    return "\n".join(lines)


def _functions(model: pin.Model, limit: float) -> list[str]:
    """The file's lines (raises _TooLong once a function's body passes ``limit`` lines)."""
    nv = model.nv
    gravity = _consts(model.gravity.linear)
    rnea = _Code(limit)
    tau = _rnea(_joints(model, rnea), rnea, [f"v[{k}]" for k in range(nv)], [f"a[{k}]" for k in range(nv)], gravity)
    body = [*rnea.lines, *(f"  tau[{k}] = {_lit(t)};" for k, t in enumerate(tau))]
    fwd = _Code(limit - len(body))
    joints = _joints(model, fwd)
    h = _rnea(joints, fwd, [f"v[{k}]" for k in range(nv)], [0.0] * nv, gravity)
    columns = [_rnea(joints, fwd, None, [1.0 if k == j else 0.0 for k in range(nv)], [0.0] * 3) for j in range(nv)]
    lines = [*fwd.lines, *_cholesky_solve(columns, h, nv)]
    return [
        "/* Generated by ctc.engines.dynamics_writer: RNEA and forward dynamics of one model (do not edit). */",
        "#include <math.h>",
        "",
        "void ctc_rnea(const double* q, const double* v, const double* a, double* tau) {",
        *body,
        "}",
        "",
        "void ctc_forward(const double* q, const double* v, const double* u, double* acc) {",
        *lines,
        "}",
        "",
    ]


def _cholesky_solve(columns: list[list[Scalar]], h: list[Scalar], nv: int) -> list[str]:
    """C lines solving M acc = u - h by M = L L^T (M's lower triangle from its columns)."""
    out = [f"  double L[{nv}][{nv}], y[{nv}];"]
    for j in range(nv):
        for i in range(j, nv):
            terms = " - ".join([_lit(columns[j][i]), *(f"L[{i}][{k}] * L[{j}][{k}]" for k in range(j))])
            if i == j:
                out.append(f"  L[{j}][{j}] = sqrt({terms});")
            else:
                out.append(f"  L[{i}][{j}] = ({terms}) / L[{j}][{j}];")
    for i in range(nv):
        terms = " - ".join([f"u[{i}]", f"({_lit(h[i])})", *(f"L[{i}][{k}] * y[{k}]" for k in range(i))])
        out.append(f"  y[{i}] = ({terms}) / L[{i}][{i}];")
    for i in reversed(range(nv)):
        terms = " - ".join([f"y[{i}]", *(f"L[{k}][{i}] * acc[{k}]" for k in range(i + 1, nv))])
        out.append(f"  acc[{i}] = ({terms}) / L[{i}][{i}];")
    return out
