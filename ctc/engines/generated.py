r"""Generated dynamics: a model's RNEA and forward dynamics as straight-line C, compiled once per model.

For a fixed-base tree of revolute and prismatic joints (nq = nv, no mimic joint), the generator
writes the recursive Newton–Euler algorithm of :func:`pinocchio.rnea` unrolled joint by joint, with
the model's placements, axes, inertias, armature and gravity as literal constants and every product
with a constant 0 or 1 left out, and the forward dynamics

.. math::

    M(q)\,\ddot q = u - h(q, \dot q), \qquad M_{:,j} = \mathrm{RNEA}(q, 0, e_j)\big|_{g = 0}, \qquad
    h = \mathrm{RNEA}(q, \dot q, 0)

solved by an unrolled Cholesky factorisation (the columns of M by unit accelerations: the terms of
bodies that do not move with joint j vanish at generation time). Conventions are Pinocchio's
(spatial motion = (linear, angular) in the joint frame, ``jointPlacements`` from the parent joint).

:func:`compiled` compiles the C file with the C compiler (``$CC``, else ``cc`` or ``gcc``, ``-O2``)
into a cache folder keyed by a hash of the model's numbers (``$CTC_CACHE`` or
``~/.cache/ctc/generated``), loads it with :mod:`ctypes`, and hands the kernel the two function
addresses (``engine="generated"`` of :func:`ctc.simulation.simulate`).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ctc.engines.contract import has_mimic_joints
from ctc.exceptions import KernelUnavailable

__all__ = ["GeneratedDynamics", "c_source", "compiled", "model_key", "unsupported_reason"]

_AXES = {"RX": 0, "RY": 1, "RZ": 2, "PX": 0, "PY": 1, "PZ": 2}

Scalar = float | str  # a literal constant, or the name of a C variable (or a parenthesised expression)


def unsupported_reason(model: pin.Model) -> str | None:
    """Why the generator cannot write this model's dynamics (None: it can)."""
    if has_mimic_joints(model):
        return "the model has mimic joints"
    for i in range(1, model.njoints):
        kind = _kind(model.joints[i])
        if kind is None:
            return f"joint {model.names[i]!r} is a {model.joints[i].shortname()} (revolute and prismatic only)"
    return None


def _kind(joint) -> tuple[str, np.ndarray] | None:
    """('R' or 'P', unit axis) of a joint, or None."""
    name = joint.shortname().removeprefix("JointModel")
    if name in _AXES:
        axis = np.zeros(3)
        axis[_AXES[name]] = 1.0
        return name[0], axis
    if name in ("RevoluteUnaligned", "PrismaticUnaligned"):
        return name[0], np.asarray(joint.extract().axis, dtype=float)
    return None


class _Code:
    """Straight-line C: scalars fold at generation time, intermediate results go to named temporaries."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self._count = 0

    def let(self, value: Scalar) -> Scalar:
        """``value`` as a constant or a variable (an expression is assigned to a new temporary)."""
        if isinstance(value, float) or value.isidentifier() or value.replace("[", "").replace("]", "").isidentifier():
            return value
        name = f"t{self._count}"
        self._count += 1
        self.lines.append(f"  const double {name} = {value};")
        return name

    def vec(self, values: list[Scalar]) -> list[Scalar]:
        return [self.let(x) for x in values]


def _lit(x: Scalar) -> str:
    if isinstance(x, float):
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
    kind: str  # "R" or "P"
    axis: list[Scalar]
    idx: int  # idx_q = idx_v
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
        kind, axis = _kind(model.joints[i]) or ("R", np.zeros(3))
        k = model.joints[i].idx_q
        place = model.jointPlacements[i]
        rp: list[list[Scalar]] = [_consts(row) for row in place.rotation]
        tp = _consts(place.translation)
        rotation: list[list[Scalar]]
        if kind == "P":
            rotation = rp
            translation = code.vec(_vadd(tp, _matvec(rp, [_mul(float(u), f"q[{k}]") for u in axis])))
        else:
            c, s = code.let(f"cos(q[{k}])"), code.let(f"sin(q[{k}])")
            rj = _axis_rotation(axis, c, s, code)
            rotation = [code.vec([_dot(rp[r], [rj[m][col] for m in range(3)]) for col in range(3)]) for r in range(3)]
            translation = tp
        inertia = model.inertias[i]
        rows: list[list[Scalar]] = [_consts(row) for row in inertia.inertia]
        armature = float(model.armature[model.joints[i].idx_v])
        parent = model.parents[i] - 1
        out.append(
            _Joint(parent, kind, _consts(axis), k, rotation, translation, float(inertia.mass), _consts(inertia.lever),
                   rows, armature)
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
        qd: Scalar = 0.0 if v is None else f"v[{jt.idx}]"
        qdd = a[jt.idx]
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
        tau[jt.idx] = code.let(_add(tau_i, _mul(jt.armature, a[jt.idx])))
        if jt.parent >= 0:  # f_parent += liMi f_i: (R f, R n + p x R f)
            rf = code.vec(_matvec(jt.rotation, f_lin))
            rn = code.vec(_vadd(_matvec(jt.rotation, f_ang), _cross(jt.translation, rf)))
            pl, pa = force[jt.parent]
            force[jt.parent] = (code.vec(_vadd(pl, rf)), code.vec(_vadd(pa, rn)))
    return tau


def _inertia_times(jt: _Joint, v: list[Scalar], w: list[Scalar], code: _Code) -> tuple[list[Scalar], list[Scalar]]:
    lin = code.vec([_mul(jt.mass, x) for x in [_sub(a, b) for a, b in zip(v, _cross(jt.lever, w), strict=True)]])
    return lin, code.vec(_vadd(_matvec(jt.inertia, w), _cross(jt.lever, lin)))


def c_source(model: pin.Model) -> str:
    """The C file: ``ctc_rnea(q, v, a, tau)`` and ``ctc_forward(q, v, u, acc)`` for this model (arrays of nv).

    Raises:
        KernelUnavailable: the model has a joint the generator does not write (see :func:`unsupported_reason`).
    """
    why = unsupported_reason(model)
    if why is not None:
        raise KernelUnavailable(f"generated dynamics: {why}")
    nv = model.nv
    gravity = _consts(model.gravity.linear)
    rnea = _Code()
    tau = _rnea(_joints(model, rnea), rnea, [f"v[{k}]" for k in range(nv)], [f"a[{k}]" for k in range(nv)], gravity)
    body = [*rnea.lines, *(f"  tau[{k}] = {_lit(t)};" for k, t in enumerate(tau))]
    fwd = _Code()
    joints = _joints(model, fwd)
    h = _rnea(joints, fwd, [f"v[{k}]" for k in range(nv)], [0.0] * nv, gravity)
    columns = [_rnea(joints, fwd, None, [1.0 if k == j else 0.0 for k in range(nv)], [0.0] * 3) for j in range(nv)]
    lines = [*fwd.lines, *_cholesky_solve(columns, h, nv)]
    return "\n".join(
        [
            "/* Generated by ctc.engines.generated: RNEA and forward dynamics of one model (do not edit). */",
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
    )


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


def model_key(model: pin.Model) -> str:
    """A hash of everything the generated code depends on: joint kinds, axes, tree, placements, inertias, g."""
    digest = hashlib.sha256()
    for i in range(1, model.njoints):
        kind = _kind(model.joints[i])
        digest.update(f"{model.joints[i].shortname()}:{model.parents[i]}:{model.joints[i].idx_q};".encode())
        parts = [
            model.jointPlacements[i].homogeneous, model.inertias[i].toDynamicParameters(),
            kind[1] if kind else np.zeros(3),
        ]  # fmt: skip
        for x in parts:
            digest.update(np.ascontiguousarray(x, dtype="<f8").tobytes())
    digest.update(np.ascontiguousarray(model.armature, dtype="<f8").tobytes())
    digest.update(np.ascontiguousarray(model.gravity.linear, dtype="<f8").tobytes())
    return digest.hexdigest()[:32]


@dataclass(frozen=True, eq=False)
class GeneratedDynamics:
    """One model's compiled dynamics: the shared library and its two functions' addresses.

    Attributes:
        path: the shared library in the cache.
        rnea: the address of ``ctc_rnea(q, v, a, tau)``.
        forward: the address of ``ctc_forward(q, v, u, acc)``.
        library: the loaded library (kept alive while the addresses are used).
    """

    path: Path
    rnea: int
    forward: int
    library: ctypes.CDLL


_LOADED: dict[str, GeneratedDynamics] = {}


def cache_folder() -> Path:
    """Where compiled models are kept: ``$CTC_CACHE/generated`` or ``~/.cache/ctc/generated``."""
    root = os.environ.get("CTC_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "ctc")
    return Path(root) / "generated"


def compiled(model: pin.Model) -> GeneratedDynamics:
    """The model's generated dynamics, compiled on first use and cached by :func:`model_key` (on disk and here).

    Raises:
        KernelUnavailable: an unsupported model, no C compiler, or a compiler error (its message).
    """
    key = model_key(model)
    if key in _LOADED:
        return _LOADED[key]
    folder = cache_folder()
    library = folder / f"ctc_dynamics_{key}.so"
    if not library.is_file():
        _compile(c_source(model), library)
    lib = ctypes.CDLL(str(library))
    address = {name: ctypes.cast(getattr(lib, name), ctypes.c_void_p).value for name in ("ctc_rnea", "ctc_forward")}
    out = GeneratedDynamics(library, int(address["ctc_rnea"] or 0), int(address["ctc_forward"] or 0), lib)
    _LOADED[key] = out
    return out


def _compile(source: str, library: Path) -> None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise KernelUnavailable("generated dynamics: no C compiler (cc or gcc; or set CC)")
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
        c_file, built = Path(tmp) / "dynamics.c", Path(tmp) / library.name
        c_file.write_text(source)
        done = subprocess.run(
            [cc, "-O2", "-shared", "-fPIC", "-fno-math-errno", "-o", str(built), str(c_file), "-lm"],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise KernelUnavailable(f"generated dynamics: the C compiler failed: {done.stderr.strip()[-500:]}")
        os.replace(built, library)  # atomic: another process may compile the same model meanwhile
