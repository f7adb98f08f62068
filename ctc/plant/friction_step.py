r"""The implicit friction step (``[plant] friction_step = "implicit"``): dry friction without sub-steps.

Dry friction F_c tanh(q̇/ε) has slope F_c/ε at rest, so near a velocity reversal the plant of eq. (1)
has an eigenvalue λ ≈ −F_c/(ε μ) (μ an eigenvalue of M), −3·10⁴ 1/s on the paper's forearm at the default
ε = 1 mm/s: classical RK4 at dt = 1 ms needs 256 sub-steps there (the "substep" step of
:meth:`ctc.plant.plant.Plant.substeps`). The implicit step splits eq. (1) instead (Strang splitting):

.. math::

    \underbrace{\dot q = 0,\ \dot v = a_0 - M(q)^{-1} F(v)}_{\mathcal F:\ \text{friction, stiff}}
    \qquad
    \underbrace{\dot q = v,\ \dot v = \mathrm{ABA}(q, v, \tau_a - \tau_d) - a_0}_{\mathcal R:\ \text{the rest, RK4}}

    \Phi_{dt} = \mathcal F_{dt/2} \circ \mathcal R_{dt} \circ \mathcal F_{dt/2}

The engines take this step where dry friction is stiff: on a step near a velocity reversal of a joint
with dry friction, |v_i| ≤ dt |a_i| + 4 ε (the steps "substep" cuts into up to 256 sub-steps). Elsewhere
tanh(v/ε) is flat, the friction is no stiffer than its viscous part, and the step is RK4 with the friction
inside, as "substep" takes it (event-aware: the implicit step's cost only where it is needed).

The rest (rigid body, applied and disturbance torques, actuator lag, adaptive estimates, the continuous
law at every stage) keeps the engines' RK4 unchanged, cut into sub-steps only where a stiff term of its
own needs them (a fast actuator); the friction, viscous and dry, is moved out of it. The constant a_0, the
rest's acceleration at the step's start (q_k, v_k), is added to one part and taken from the other
("balanced" splitting, Speth et al. 2013): the sum is eq. (1) exactly, and a joint that sticks, where dry
friction balances the rest (F(v) ≈ M a_0), is a rest point of each part, so the split parts do not pull
v to 0 and back within each step (measured on the two-link arm with F_c = (0.6, 0.4) N m at dt = 1 ms, the
implicit step on every step: max |q̇ error| 0.13 rad/s split plainly, 1.0e-5 rad/s balanced). With q frozen the
friction sub-problem is an ODE in v alone whose Jacobian −M⁻¹ diag(F'(v)) has real eigenvalues ≤ 0
(F' = F_v + F_c sech²(v/ε)/ε ≥ 0): it is solved by the two-stage, stiffly accurate SDIRK

.. math::

    M (X_1 - v - h\gamma a_0) + h\gamma\,F(X_1) = 0, \qquad
    M (X_2 - b_2 - h\gamma a_0) + h\gamma\,F(X_2) = 0,\quad b_2 = v + \tfrac{1-\gamma}{\gamma}(X_1 - v), \qquad
    v^+ = X_2

(Butcher tableau [[γ, 0], [1 − γ, γ]], b = (1 − γ, γ)), of order 2 for γ = 1 ± 1/√2. Its stability function
R(z) = (1 + (1 − 2γ) z)/(1 − γ z)² tends to 0 as z → −∞ (L-stable); γ = 1 + 1/√2 (:data:`GAMMA`) makes
1 − 2γ < 0, so R(z) > 0 on the whole negative axis: a step never carries a joint's velocity past zero nor
makes it oscillate, however stiff (a_0 = 0: a joint with nothing but friction; γ = 1 − 1/√2 would, by
R ≈ −0.41/(γ² z) per step). Strang splitting of order-2 solvers with RK4 is of order 2 as dt → 0
(tests/plant/test_friction_step.py shows it).

Each stage is M(x − b) + c F(x) = 0, c = hγ > 0: the gradient of the strictly convex
½ (x − b)ᵀ M (x − b) + c Σ P_i(x_i) (P_i' = F_i), so it has one root; :func:`solve_stage` finds it by
Newton's method on the SPD matrix M + c diag(F'(x)), with a fixed rule both engines follow
(``_kernel.cpp``'s ``FrictionSolver`` is this code in C++):

- start at x = v (the first stage) or x = X_1 (the second);
- a Newton step δ longer than ε on some joint (it may jump across the band |v| ≲ ε where tanh is steep)
  is halved, at most :data:`MAX_HALVINGS` times, until the slope of the convex function along it at the new
  point is ≤ :data:`LINE_SEARCH_SLOPE` times its magnitude at the old one, r(x + sδ)·δ ≤ η |r(x)·δ|, which stops
  the classic tanh overshoot (a step from one side of the band to the other, back and forth); shorter
  steps are taken whole;
- stop after a whole step with max |δ| ≤ :data:`NEWTON_TOL` (ε + max |x|), or after :data:`MAX_NEWTON` steps.

Both engines converge to the one root to ~1e-16, so they agree to 1e-12 whichever rounding differences they
have. M(q) comes from CRBA; the half-step that ends step k and the one that starts step k + 1 share it.

It is not the default (:data:`ctc.plant.friction.DEFAULT_FRICTION_STEP`): of order 2, it is less accurate at
dt = 1 ms than RK4 sub-stepped near reversals (the paper run with F_c = 0.5 N m: max |q error| 9.0e-6 rad
against 5.0e-10, sampled control), but it needs no sub-steps at any smoothing and costs 2.5-3.3x the plain run
there instead of 8.6-14x (1.9x instead of 46x on the Panda).

A controller that adds its model's friction at the true velocity in every stage (continuous control on the
true state, ``friction_compensation = "model"``, a model with friction) cancels the plant's inside each
evaluation; split apart, the two stiff terms would not. Such a run keeps the sub-stepped step (see
:meth:`ctc.plant.plant.Plant.friction_step_for`), and its summary says so.
"""

from __future__ import annotations

import math

import numpy as np

from ctc.plant.friction import FloatArray, Friction

__all__ = ["GAMMA", "LINE_SEARCH_SLOPE", "MAX_HALVINGS", "MAX_NEWTON", "NEWTON_TOL", "friction_flow", "solve_stage"]

#: γ of the two-stage SDIRK: 1 + 1/√2 (order 2, L-stable, R(z) > 0 for z < 0).
GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
#: Newton stops after a whole step with max |δ| ≤ NEWTON_TOL (ε + max |x|).
NEWTON_TOL = 1e-13
#: The most Newton steps of one stage.
MAX_NEWTON = 60
#: The most halvings of one long Newton step.
MAX_HALVINGS = 40
#: η of the halving rule: a long step s δ is taken when r(x + s δ)·δ ≤ η |r(x)·δ|.
LINE_SEARCH_SLOPE = 1e-3


def _residual(m: FloatArray, b: FloatArray, c: float, x: FloatArray, f: Friction) -> tuple[FloatArray, FloatArray]:
    """(r, tanh(x/ε)): r = M (x − b) + c F(x) [N m s], shape (nv,) each."""
    th = np.tanh(x / f.smoothing)
    return m @ (x - b) + c * (f.viscous * x + f.coulomb * th), th


def solve_stage(m: FloatArray, b: FloatArray, c: float, x: FloatArray, f: Friction) -> FloatArray:
    """The root x [rad/s] of M (x − b) + c F(x) = 0 by Newton's method from ``x`` (the rule of the module docstring).

    Args:
        m: M(q) [kg m²], shape (nv, nv), symmetric positive definite.
        b: the stage's base velocity [rad/s], shape (nv,).
        c: h γ [s] > 0.
        x: the first guess [rad/s], shape (nv,).
        f: the plant's friction.
    """
    eps, fv, fc = f.smoothing, f.viscous, f.coulomb
    r, th = _residual(m, b, c, x, f)
    for _ in range(MAX_NEWTON):
        jac = m + np.diag(c * (fv + fc * (1.0 - th * th) / eps))  # (nv, nv) M + c diag(F'(x))
        delta = -np.linalg.solve(jac, r)  # (nv,)
        longest = float(np.max(np.abs(delta)))
        x_new = x + delta
        r_new, th_new = _residual(m, b, c, x_new, f)
        whole = True
        if longest > eps:
            slope0, s, halvings = abs(float(r @ delta)), 1.0, 0
            while float(r_new @ delta) > LINE_SEARCH_SLOPE * slope0 and halvings < MAX_HALVINGS:
                s *= 0.5
                halvings += 1
                x_new = x + s * delta
                r_new, th_new = _residual(m, b, c, x_new, f)
            whole = halvings == 0
        x, r, th = x_new, r_new, th_new
        if whole and longest <= NEWTON_TOL * (eps + float(np.max(np.abs(x)))):
            break
    return x


def friction_flow(m: FloatArray, v: FloatArray, h: float, f: Friction, a0: FloatArray) -> FloatArray:
    """v⁺ [rad/s], shape (nv,): the friction sub-problem v̇ = a_0 − M⁻¹F(v) over h [s] from v, by the two-stage SDIRK.

    Args:
        m: M(q) [kg m²], shape (nv, nv) (q frozen over the sub-problem).
        v: the velocity [rad/s], shape (nv,).
        h: the step [s] > 0.
        f: the plant's friction.
        a0: the balance a_0 [rad/s²], shape (nv,): the rest's acceleration at the step's start.
    """
    c = h * GAMMA
    shift = c * a0  # (nv,) the stages' bases move by h γ a_0
    x1 = solve_stage(m, v + shift, c, v, f)
    b2 = v + ((1.0 - GAMMA) / GAMMA) * (x1 - v)
    return solve_stage(m, b2 + shift, c, x1, f)
