r"""The C of an exported law, ``ctc_law.c`` (C99, libm only; its header: :mod:`ctc.export.c_header`).

The controller model's RNEA is the writer's ``ctc_rnea`` body
(:func:`ctc.engines.dynamics_writer.writer.function_bodies`: straight-line, the model's numbers as constants),
made ``static`` as ``law_rnea``; the gains, M_0, F̂ and the adaptation
are literal constants (entries that are zero left out); the adaptive law's regressor products
(:math:`Y\hat\Phi`, :math:`Y^\top s`) are :mod:`ctc.export.c_regressor`'s. The laws, with
:math:`e = q_{des} \ominus q`, :math:`\dot e = \dot q_{des} - \dot q`:

.. math::

    \text{ctc: } \tau = \mathrm{RNEA}(q, \dot q, \ddot q_{des} + K_d\dot e + K_p e) \qquad
    \text{feedforward: } \tau = \mathrm{RNEA}(q_{des}, \dot q_{des}, \ddot q_{des}) + M_0 (K_p e + K_d \dot e)

    \text{pd: } \tau = M_0 K_p e + M_0 K_d \dot e \qquad
    \text{pd\_gravity: } \tau = M_0 K_p e + M_0 K_d \dot e + \mathrm{RNEA}(q, 0, 0)

    \text{adaptive: } \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\hat\Phi + \operatorname{diag}(a_m)\ddot q_r + K_D s

each plus :math:`\hat F(\dot q)` ("model") or :math:`\hat F(\dot q_{des})` ("desired"). Every
operation is the Python controller's, in its order where it matters (sums of the same terms). The
task-space law is :mod:`ctc.export.c_task`'s (``ctc_law_task_torque``, ``ctc_law_task_step``).
"""

from __future__ import annotations

import re

import numpy as np

from ctc.engines.dynamics_writer.library import MAX_SOURCE_LINES
from ctc.engines.dynamics_writer.writer import function_bodies, joint_kind
from ctc.exceptions import InvalidConfig, KernelUnavailable
from ctc.export.c_header import ERROR_NEEDS_TARGET, ERROR_NON_FINITE_INPUT, ERROR_NON_FINITE_TORQUE
from ctc.export.c_regressor import regressor_functions
from ctc.export.c_task import TARGET_SIZE, task_functions
from ctc.export.c_text import literal, matvec
from ctc.export.law import ExportedLaw

__all__ = ["live_lines", "source_text"]


def _difference(law: ExportedLaw) -> list[str]:
    """``law_difference(q0, q1, d)``: d = q1 ⊖ q0 (``pin.difference``), one line per degree of freedom."""
    model = law.model
    lines = ["/* d = q1 - q0 on the configuration manifold (pin.difference); a continuous joint's (cos, sin). */",
             "static void law_difference(const double *q0, const double *q1, double *d) {"]  # fmt: skip
    for j in range(1, model.njoints):
        kind = joint_kind(model, j)
        assert kind is not None  # checked by law_of_controller
        iq, iv = model.joints[j].idx_q, model.joints[j].idx_v
        if kind.kind == "C":
            c0, s0, c1, s1 = f"q0[{iq}]", f"q0[{iq + 1}]", f"q1[{iq}]", f"q1[{iq + 1}]"
            lines.append(f"  d[{iv}] = atan2({s1} * {c0} - {s0} * {c1}, {c0} * {c1} + {s0} * {s1});")
        else:
            lines.append(f"  d[{iv}] = q1[{iq}] - q0[{iq}];")
    return [*lines, "}", ""]


def _friction(law: ExportedLaw) -> list[str]:
    """``law_friction(v, tau)``: τ += F̂(v) = F_v v + F_c tanh(v / ε) over the joints with friction."""
    f = law.friction
    lines = ["/* tau += F_v v + F_c tanh(v / eps): the controller model's friction. */",
             "static void law_friction(const double *v, double *tau) {"]  # fmt: skip
    eps = literal(f.smoothing)
    for i in range(law.nv):
        fv, fc = float(f.viscous[i]), float(f.coulomb[i])
        if fv == 0.0 and fc == 0.0:
            continue
        lines.append(f"  tau[{i}] = tau[{i}] + ({literal(fv)} * v[{i}] + {literal(fc)} * tanh(v[{i}] / {eps}));")
    return [*lines, "}", ""]


def _rnea(law: ExportedLaw) -> list[str]:
    """The writer's ``ctc_rnea`` of the controller's model, as ``static void law_rnea``."""
    try:
        bodies = function_bodies(
            law.model, max_lines=MAX_SOURCE_LINES, bound=f"the bound of generated code ({MAX_SOURCE_LINES})"
        )
    except KernelUnavailable as err:
        raise InvalidConfig("controller.model", f"not exported as C: {err}") from None
    head = "static void law_rnea(const double* q, const double* v, const double* a, double* tau) {\n"
    used = "  (void)q;\n  (void)v;\n  (void)a;\n"  # a model may leave one unused (no -Wunused-parameter)
    return ["/* tau = RNEA(q, v, a) of the controller's model (ctc.engines.dynamics_writer, armature included). */",
            head + used + "\n".join(live_lines([*bodies["ctc_rnea"], "}", ""]))]  # fmt: skip


_TEMPORARY = re.compile(r"^  const double (t\d+) = ")
_NAME = re.compile(r"\bt\d+\b")


def live_lines(lines: list[str]) -> list[str]:
    """The lines without the temporaries nothing reads (the writer's forces on the base, unused: -Wunused-variable).

    A temporary ``const double tN = ...;`` whose name no other line reads is dropped, and so on
    until every one left is read: the values computed are unchanged.
    """
    defined = {m.group(1): i for i, line in enumerate(lines) if (m := _TEMPORARY.match(line))}
    uses: dict[str, int] = dict.fromkeys(defined, 0)
    for line in lines:
        m = _TEMPORARY.match(line)
        for name in _NAME.findall(line[m.end() :] if m else line):
            if name in uses:
                uses[name] += 1
    dead = [name for name, count in uses.items() if count == 0]
    removed: set[int] = set()
    while dead:
        name = dead.pop()
        i = defined[name]
        removed.add(i)
        for other in _NAME.findall(lines[i][_TEMPORARY.match(lines[i]).end() :]):  # type: ignore[union-attr]
            if other in uses:
                uses[other] -= 1
                if uses[other] == 0:
                    dead.append(other)
    return [line for i, line in enumerate(lines) if i not in removed]


def _tau_of_kind(law: ExportedLaw) -> list[str]:
    """The body of ``law_eval`` for the non-adaptive kinds (e, e_dot computed before)."""
    nv, kind = law.nv, law.kind
    if kind == "ctc":
        return [f"  double y[{nv}], kde[{nv}];",
                *matvec("kde", law.kd, "ed", "ad"),
                *matvec("y", law.kp, "e", "kde"),
                "  law_rnea(q, v, y, tau);"]  # fmt: skip
    if kind == "feedforward":
        return [f"  double kpe[{nv}], u[{nv}], m0u[{nv}];",
                *matvec("kpe", law.kp, "e"),
                *matvec("u", law.kd, "ed", "kpe"),
                *matvec("m0u", law.m0, "u"),
                "  law_rnea(qd, vd, ad, tau);",
                *(f"  tau[{i}] = tau[{i}] + m0u[{i}];" for i in range(nv))]  # fmt: skip
    m0kp, m0kd = law.m0 @ law.kp, law.m0 @ law.kd  # (nv, nv), as ctc.controller.pd.PD
    lines = [f"  double pe[{nv}];", *matvec("pe", m0kp, "e"), *matvec("tau", m0kd, "ed", "pe")]
    if kind == "pd_gravity":
        lines += [f"  double zero[{nv}] = {{0.0}}, g[{nv}];", "  law_rnea(q, zero, zero, g);",
                  *(f"  tau[{i}] = tau[{i}] + g[{i}];" for i in range(nv))]  # fmt: skip
    return lines


def _adaptive_body(law: ExportedLaw) -> list[str]:
    """The body of ``law_eval`` for the adaptive law: s, v_r, a_r, τ and Φ̂̇ = Γ Yᵀ s."""
    a = law.adaptation
    assert a is not None
    nv, p = law.nv, law.n_parameters
    armature = np.array(law.model.armature, dtype=float)
    lines = [f"  double lam_e[{nv}], s[{nv}], vr[{nv}], ar[{nv}], yphi[{nv}], yts[{p}], kds[{nv}];",
             *matvec("lam_e", a.lambda_, "e"),
             *(f"  s[{i}] = ed[{i}] + lam_e[{i}];" for i in range(nv)),
             *(f"  vr[{i}] = vd[{i}] + lam_e[{i}];" for i in range(nv)),
             *matvec("ar", a.lambda_, "ed", "ad"),
             "  law_regressor(q, v, vr, ar, s, phi, yphi, yts);",
             *matvec("kds", a.damping, "s")]  # fmt: skip
    for i in range(nv):
        arm = f" + {literal(armature[i])} * ar[{i}]" if armature[i] != 0.0 else ""
        lines.append(f"  tau[{i}] = (yphi[{i}]{arm}) + kds[{i}];")
    lines += matvec("dphi", a.gamma, "yts")
    return lines


def _eval(law: ExportedLaw) -> list[str]:
    """``law_eval``: τ (and Φ̂̇ for the adaptive law) at a measured state and desired sample."""
    nv = law.nv
    adaptive = law.adaptation is not None
    args = "const double *phi, " if adaptive else ""
    tail = ", double *dphi" if adaptive else ""
    what = " and phi; dphi = Gamma Y^T s. */" if adaptive else ". */"
    lines = ["/* The law: tau at the measured (q, v) and the desired (qd, vd, ad)" + what,
             f"static void law_eval({args}const double *q, const double *v, const double *qd, const double *vd,",
             f"                     const double *ad, double *tau{tail}) {{",
             "  (void)q; (void)v; (void)qd; (void)vd; (void)ad; /* a law may leave one unused */",
             f"  double e[{law.nv}], ed[{law.nv}];",
             "  law_difference(q, qd, e);",
             *(f"  ed[{i}] = vd[{i}] - v[{i}];" for i in range(nv))]  # fmt: skip
    lines += _adaptive_body(law) if adaptive else _tau_of_kind(law)
    if law.compensation == "model":
        lines.append("  law_friction(v, tau);")
    elif law.compensation == "desired":
        lines.append("  law_friction(vd, tau);")
    return [*lines, "}", ""]


def _state(law: ExportedLaw) -> list[str]:
    nv, nq = law.nv, law.nq
    lines = ["struct ctc_law_state {", "  int started; /* 0 before the first period */"]
    if law.velocity == "difference":
        lines += [f"  double q_prev[{nq}]; /* the measured q of the last period */",
                  f"  double est[{nv}]; /* the velocity estimate [rad/s | m/s] */"]  # fmt: skip
    if law.delay:
        lines += [f"  unsigned int head; /* the row of this period's command, (period mod {law.delay + 1}) */",
                  f"  double ring[{law.delay + 1}][{nv}]; /* the delay line, one command a row */"]  # fmt: skip
    if law.adaptation is not None:
        lines.append(f"  double phi[{law.n_parameters}]; /* the estimates of the inertial parameters */")
    return [*lines, "};", ""]


def _finite() -> list[str]:
    return ["static int law_finite(const double *x, int n) {",
            "  int i;",
            "  for (i = 0; i < n; ++i) {",
            "    if (!isfinite(x[i])) return 0;",
            "  }",
            "  return 1;",
            "}",
            ""]  # fmt: skip


def _inputs_finite(with_time: bool, task: bool = False) -> str:
    t = "isfinite(t) && " if with_time else ""
    x = f" && law_finite(x_des, {TARGET_SIZE})" if task else ""
    return (f"{t}law_finite(q, CTC_LAW_NQ) && law_finite(v, CTC_LAW_NV) && law_finite(q_des, CTC_LAW_NQ) && "
            f"law_finite(v_des, CTC_LAW_NV) && law_finite(a_des, CTC_LAW_NV){x}")  # fmt: skip


_ARGS = "const double *q, const double *v, const double *q_des, const double *v_des, const double *a_des"


def _needs_target() -> list[str]:
    """``ctc_law_torque`` and ``ctc_law_step`` of a task-space law: they say that it needs its frame target."""
    return ["/* A task-space law needs the frame's target x_des: ctc_law_task_torque, ctc_law_task_step. */",
            f"int ctc_law_torque({_ARGS}, double *tau) {{",
            "  (void)q; (void)v; (void)q_des; (void)v_des; (void)a_des; (void)tau;",
            f"  return {ERROR_NEEDS_TARGET};",
            "}",
            "",
            f"int ctc_law_step(ctc_law_state *s, double t, {_ARGS}, double *tau) {{",
            "  (void)s; (void)t; (void)q; (void)v; (void)q_des; (void)v_des; (void)a_des; (void)tau;",
            f"  return {ERROR_NEEDS_TARGET};",
            "}",
            ""]  # fmt: skip


def _public(law: ExportedLaw) -> list[str]:
    """``ctc_law_state_size``, ``ctc_law_init``, ``ctc_law_step``, ``ctc_law_torque``, ``ctc_law_estimates``.

    A task-space law's ``ctc_law_torque`` and ``ctc_law_step`` return ``CTC_LAW_ERROR_NEEDS_TARGET``; its
    ``ctc_law_task_torque`` and ``ctc_law_task_step`` take x_des too.
    """
    nv, nq, p = law.nv, law.nq, law.n_parameters
    adaptive = law.adaptation is not None
    task = law.task is not None
    lines = ["size_t ctc_law_state_size(void) { return sizeof(struct ctc_law_state); }", "",
             "void ctc_law_init(ctc_law_state *s) {", "  s->started = 0;"]  # fmt: skip
    if law.velocity == "difference":
        lines += [f"  {{ int i; for (i = 0; i < {nq}; ++i) s->q_prev[i] = 0.0; for (i = 0; i < {nv}; ++i) "
                  "s->est[i] = 0.0; }"]  # fmt: skip
    if law.delay:
        lines += ["  s->head = 0;",
                  f"  {{ int k, i; for (k = 0; k < {law.delay + 1}; ++k) for (i = 0; i < {nv}; ++i)",
                  "    s->ring[k][i] = 0.0; }"]  # fmt: skip
    if adaptive:
        lines.append(f"  {{ int i; for (i = 0; i < {p}; ++i) s->phi[i] = law_phi0[i]; }}")
    lines += ["}", ""]
    if task:
        call = "law_task_eval(q, v, q_des, v_des, a_des, x_des, tau)"
    elif adaptive:
        call = "law_eval(law_phi0, q, v, q_des, v_des, a_des, tau, dphi)"
    else:
        call = "law_eval(q, v, q_des, v_des, a_des, tau)"
    name, x_arg = ("ctc_law_task_torque", "const double *x_des, ") if task else ("ctc_law_torque", "")
    lines += [f"int {name}({_ARGS}, {x_arg}double *tau) {{",
              *([f"  double dphi[{p}];"] if adaptive else []),
              f"  if (!({_inputs_finite(False, task)})) return {ERROR_NON_FINITE_INPUT};",
              f"  {call};",
              f"  return law_finite(tau, CTC_LAW_NV) ? 0 : {ERROR_NON_FINITE_TORQUE};",
              "}", ""]  # fmt: skip
    if task:
        lines += _needs_target()
    lines += _step(law)
    lines += ["const double *ctc_law_estimates(const ctc_law_state *s) {",
              "  return s->phi;" if adaptive else "  (void)s;\n  return 0;",
              "}", ""]  # fmt: skip
    return lines


def _step(law: ExportedLaw) -> list[str]:
    """``ctc_law_step`` (``ctc_law_task_step`` for a task-space law: x_des too): estimate, law, adapt, delay."""
    nv, nq, p, d = law.nv, law.nq, law.n_parameters, law.delay
    adaptive = law.adaptation is not None
    task = law.task is not None
    name, x_arg = ("ctc_law_task_step", "const double *x_des, ") if task else ("ctc_law_step", "")
    lines = [f"int {name}(ctc_law_state *s, double t, {_ARGS}, {x_arg}double *tau) {{",
             f"  double cmd[{nv}];",
             "  const double *vm = v;",
             "  int i;",
             *([f"  double dphi[{p}];"] if adaptive else []),
             f"  if (!({_inputs_finite(True, task)})) return {ERROR_NON_FINITE_INPUT};"]  # fmt: skip
    if law.velocity == "difference":
        lines += ["  if (!s->started) {",
                  f"    for (i = 0; i < {nv}; ++i) s->est[i] = v[i]; /* started on the velocity given */",
                  "  } else {",
                  f"    double raw[{nv}];",
                  "    law_difference(s->q_prev, q, raw);",
                  f"    for (i = 0; i < {nv}; ++i)",
                  "      s->est[i] = s->est[i] + CTC_LAW_FILTER_GAIN * (raw[i] / CTC_LAW_PERIOD - s->est[i]);",
                  "  }",
                  f"  for (i = 0; i < {nq}; ++i) s->q_prev[i] = q[i];",
                  "  vm = s->est;"]  # fmt: skip
    if adaptive:
        lines += ["  law_eval(s->phi, q, vm, q_des, v_des, a_des, cmd, dphi);",
                  f"  for (i = 0; i < {p}; ++i)",
                  "    s->phi[i] = s->phi[i] + CTC_LAW_PERIOD * dphi[i]; /* forward Euler */"]  # fmt: skip
    elif task:
        lines.append("  law_task_eval(q, vm, q_des, v_des, a_des, x_des, cmd);")
    else:
        lines.append("  law_eval(q, vm, q_des, v_des, a_des, cmd);")
    if d:
        size = d + 1
        lines += ["  if (!s->started) { /* the line starts full of the first command */",
                  f"    int k; for (k = 0; k < {size}; ++k) for (i = 0; i < {nv}; ++i) s->ring[k][i] = cmd[i];",
                  "  }",
                  f"  for (i = 0; i < {nv}; ++i) s->ring[s->head][i] = cmd[i];",
                  f"  s->head = (s->head + 1) % {size}u;",
                  f"  for (i = 0; i < {nv}; ++i) tau[i] = s->ring[s->head][i]; /* from {d} periods ago */"]  # fmt: skip
    else:
        lines.append(f"  for (i = 0; i < {nv}; ++i) tau[i] = cmd[i];")
    lines += ["  s->started = 1;",
              f"  return law_finite(tau, CTC_LAW_NV) ? 0 : {ERROR_NON_FINITE_TORQUE};",
              "}", ""]  # fmt: skip
    return lines


def source_text(law: ExportedLaw) -> str:
    """The text of ``ctc_law.c``."""
    lines = ["/* ctc_law.c: the control law exported by ctc (ctc export); do not edit, export again.",
             f" * Law {law.kind!r}, nq = {law.nq}, nv = {law.nv}, control period {law.period!r} s. See README.md. */",
             "#include <math.h>",
             "#include <stddef.h>",
             '#include "ctc_law.h"',
             "",
             *_state(law),
             "/* A ctc_law_state fits in CTC_LAW_STATE_DOUBLES doubles (a buffer the caller may declare). */",
             "typedef char ctc_law_state_fits",
             "    [sizeof(struct ctc_law_state) <= CTC_LAW_STATE_DOUBLES * sizeof(double) ? 1 : -1];",
             "",
             *_finite(),
             *_difference(law)]  # fmt: skip
    if law.compensation != "none":
        lines += _friction(law)
    if law.kind in ("ctc", "feedforward", "pd_gravity", "task_space"):
        lines += _rnea(law)
    if law.adaptation is not None:
        lines.append(_array("law_phi0", law.adaptation.phi0))
        lines += regressor_functions(law.model)
    lines += task_functions(law) if law.task is not None else _eval(law)
    lines += _public(law)
    return "\n".join(lines)


def _array(name: str, values: np.ndarray) -> str:
    body = ", ".join(literal(x) for x in np.asarray(values, dtype=float))
    return f"static const double {name}[{len(values)}] = {{{body}}};\n"
