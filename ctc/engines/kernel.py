r"""The compiled closed loop: the built-in controllers with the RK4 plant, in C++ (``ctc.engines._kernel``).

The kernel runs the same loop as the pure-Python simulator (the reference path) on the
very ``pin.Model`` objects the Python side built (locked joints, changed gravity, a
mismatched controller model), received by reference, with no copy. The desired
trajectory is evaluated up front on the half-step grid :math:`t_j = j\,dt/2`,
:math:`j = 0..2N`, because RK4 evaluates the controller at :math:`t_k`,
:math:`t_k + dt/2` and :math:`t_k + dt`.

Control laws, with :math:`e = q_{des} \ominus q` (``pin.difference``) and
:math:`\dot e = v_{des} - v`:

.. math::

    \text{ctc:}\quad \tau = M_c(q)\,y + C_c(q, v)\,v + G_c(q),\quad
        y = a_{des} + K_d \dot e + K_p e \qquad \text{(eqs. 2, 4)}

    \text{pd:}\quad \tau = M_0 (K_p e + K_d \dot e) \qquad
    \text{pd\_gravity:}\quad \tau = M_0 (K_p e + K_d \dot e) + G_c(q)

Plant: :math:`\dot q = v`, :math:`\dot v = \mathrm{ABA}_P(q, v, \tau)`, classical RK4
on the configuration manifold (``pin.integrate``). In ``"continuous"`` control each RK4
stage evaluates the controller; in ``"sampled"`` control the torque computed at step
``k`` with ``k % hold == 0`` is held (zero-order hold) over ``hold`` steps.

Record, ``N + 1`` rows ``k = 0..N``: ``q_k``, ``v_k``, ``tau_k`` (the first-stage torque,
or the torque held during step ``k``), ``e_k``, ``edot_k`` (against the desired sample
``2k``). A run stops at the first row whose q, v or tau is not finite, or whose
:math:`\max|\tau|` exceeds ``tau_bound`` or :math:`\max|v|` exceeds ``v_bound``; the
record then holds the rows before it and ``status`` says why.

``import pinocchio`` happens here before the extension is imported: it loads the
libraries the extension links (``libpinocchio_default``, ``libeigenpy``, boost.python).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import eigenpy
import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidGain, InvalidSimulation, InvalidTrajectory, KernelUnavailable

#: Controller kinds the kernel runs, in the order of the C++ enum.
CONTROLLERS = ("ctc", "pd", "pd_gravity")
#: Control modes: every RK4 stage, or a zero-order hold over ``hold`` steps.
CONTROL_MODES = ("continuous", "sampled")


def _load_extension():
    try:
        from ctc.engines import _kernel
    except ImportError as err:
        return None, f"ctc.engines._kernel is not built ({err}); reinstall ctc with pip (pip install -e .)"
    built = (_kernel.PINOCCHIO_VERSION, _kernel.EIGENPY_VERSION)
    running = (pin.__version__, eigenpy.__version__)
    if built != running:
        return None, (
            f"ctc.engines._kernel was built against pin {built[0]} / eigenpy {built[1]} but pin {running[0]} / eigenpy "
            f"{running[1]} is installed (C++ ABI): rebuild it with pip install -e ."
        )
    return _kernel, None


_kernel, _UNAVAILABLE = _load_extension()


def available() -> bool:
    """True when the compiled kernel is built and matches the installed pin and eigenpy."""
    return _kernel is not None


def unavailable_reason() -> str | None:
    """Why :func:`available` is False (``None`` when it is True)."""
    return _UNAVAILABLE


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one): run_batch's default threads."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@dataclass(frozen=True, eq=False)
class KernelCase:
    """One closed-loop run for the kernel.

    Attributes:
        controller: ``"ctc"``, ``"pd"`` or ``"pd_gravity"``.
        kp: proportional gain K_p [1/s²], shape (nv, nv).
        kd: derivative gain K_d [1/s], shape (nv, nv).
        dt: integration step [s].
        n_steps: number of steps N (the run lasts N·dt).
        q0: initial configuration [rad], shape (nq,).
        v0: initial velocity [rad/s], shape (nv,).
        q_des: desired configurations at t_j = j·dt/2, shape (2N+1, nq).
        v_des: desired velocities [rad/s], shape (2N+1, nv).
        a_des: desired accelerations [rad/s²], shape (2N+1, nv).
        m0: constant inertia M_0 [kg m²] of the PD baselines, shape (nv, nv); unused by ``"ctc"``.
        control: ``"continuous"`` or ``"sampled"``.
        hold: for ``"sampled"``: steps per control period (period = hold·dt), ≥ 1.
        tau_bound: the run stops when max|tau| exceeds it [N m].
        v_bound: the run stops when max|v| exceeds it [rad/s].
    """

    controller: str
    kp: np.ndarray
    kd: np.ndarray
    dt: float
    n_steps: int
    q0: np.ndarray
    v0: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    m0: np.ndarray | None = None
    control: str = "continuous"
    hold: int = 1
    tau_bound: float = math.inf
    v_bound: float = math.inf


@dataclass(frozen=True, eq=False)
class KernelResult:
    """The record of one kernel run, rows k = 0..n_valid−1 at t_k = k·dt.

    Attributes:
        q: configurations [rad], shape (n_valid, nq).
        v: velocities [rad/s], shape (n_valid, nv).
        tau: controller torques [N m], shape (n_valid, nv).
        e: position errors q_des ⊖ q [rad], shape (n_valid, nv).
        edot: velocity errors v_des − v [rad/s], shape (n_valid, nv).
        dt: integration step [s].
        n_steps: the number of steps asked for (a full record has n_steps + 1 rows).
        status: ``"ok"``, or why the run stopped: ``"non_finite"``, ``"tau_bound"``, ``"v_bound"``.
        message: what happened where, for an error message ("" when ok).
    """

    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    dt: float
    n_steps: int
    status: str
    message: str

    @property
    def n_valid(self) -> int:
        """Number of valid rows (n_steps + 1 unless the run diverged)."""
        return self.q.shape[0]

    @property
    def diverged(self) -> bool:
        """True when the run stopped before its end."""
        return self.status != "ok"

    @property
    def t(self) -> np.ndarray:
        """Times of the rows [s], shape (n_valid,)."""
        return self.dt * np.arange(self.n_valid)


def run(plant: pin.Model, case: KernelCase, *, controller_model: pin.Model | None = None) -> KernelResult:
    """Run one closed loop in the compiled kernel.

    Args:
        plant: the simulated robot's model P.
        case: the run.
        controller_model: the model M_c the controller believes (default: the plant's).

    Returns:
        the record; check ``diverged`` before use.

    Raises:
        KernelUnavailable: the kernel is not built or does not match the installed pin.
        InvalidSimulation, InvalidGain, InvalidTrajectory: an input of the wrong shape or value.
    """
    return run_batch(plant, [case], controller_model=controller_model, threads=1)[0]


def run_batch(
    plant: pin.Model,
    cases: Sequence[KernelCase],
    *,
    controller_model: pin.Model | None = None,
    threads: int | None = None,
) -> list[KernelResult]:
    """Run many closed loops sharing one plant and controller model, on threads, the GIL released.

    The kernel reads float64 C-contiguous desired arrays in place (cases that share one grid share
    its memory; other arrays are converted once) and writes each record straight into its arrays.

    Args:
        plant: the simulated robot's model P (not to be changed while this runs).
        cases: the runs (gains, trajectories, initial states, steps may all differ).
        controller_model: the model M_c the controller believes (default: the plant's).
        threads: worker threads; default: the cores this process may use.

    Returns:
        one record per case, in order.

    Raises:
        KernelUnavailable: the kernel is not built or does not match the installed pin.
        InvalidSimulation, InvalidGain, InvalidTrajectory: an input of the wrong shape or value
            (the message names the case index).
    """
    if _kernel is None:
        raise KernelUnavailable(_UNAVAILABLE)
    ctrl = plant if controller_model is None else controller_model
    _check_models(plant, ctrl)
    if threads is None:
        threads = usable_cores()
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InvalidSimulation(f"threads: expected an integer >= 1, got {threads!r}")
    packed = [_pack(plant, case, i) for i, case in enumerate(cases)]  # desired arrays: the very ones, when float64
    records = [_empty_record(plant, case.n_steps) for case in cases]  # the kernel writes into them
    raw = _kernel.run_batch(plant, ctrl, packed, records, threads)
    return [_unpack(case, rec, out, i) for i, (case, rec, out) in enumerate(zip(cases, records, raw, strict=True))]


def _check_models(plant: pin.Model, ctrl: pin.Model) -> None:
    for name, model in (("plant", plant), ("controller_model", ctrl)):
        if not isinstance(model, pin.Model):
            raise InvalidSimulation(f"{name}: expected a pin.Model, got {type(model).__name__}")
    if (ctrl.nq, ctrl.nv) != (plant.nq, plant.nv):
        raise InvalidSimulation(
            f"controller_model: expected nq = {plant.nq}, nv = {plant.nv} as the plant, got nq = {ctrl.nq}, "
            f"nv = {ctrl.nv}"
        )


def _as_float(value, what: str, error) -> np.ndarray:
    try:
        return np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{what}: expected an array of numbers, got {type(value).__name__}") from None


def _array(value, shape: tuple[int, ...], what: str, error) -> np.ndarray:
    arr = _as_float(value, what, error)
    if arr.shape != shape:
        raise error(f"{what}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{what}: expected finite numbers, got {np.count_nonzero(~np.isfinite(arr))} non-finite")
    return arr


def _law_gains(controller: str, kp, kd, m0, nv: int, index: int | None = None) -> tuple[np.ndarray, ...]:
    """The checked (kp, kd, m0) of a control law (m0 zeros for ``"ctc"`` without one); ``index``: the batch case."""
    case, where = ("", "") if index is None else (f"case {index}: ", f" (case {index})")
    if controller not in CONTROLLERS:
        raise InvalidSimulation(f"{case}controller: expected one of {', '.join(CONTROLLERS)}, got {controller!r}")
    if m0 is None and controller != "ctc":
        raise InvalidGain(
            "m0", None, f"controller {controller!r} needs a constant inertia of shape ({nv}, {nv}){where}"
        )
    return tuple(_gain(x, nv, name, where) for x, name in ((kp, "kp"), (kd, "kd"), (m0, "m0")))


def _gain(value, nv: int, name: str, where: str) -> np.ndarray:
    if value is None:  # m0 of "ctc": unused
        return np.zeros((nv, nv))
    arr = _as_float(value, f"{name}{where}", InvalidSimulation)
    got = f"array of shape {arr.shape}"
    if arr.shape != (nv, nv):
        raise InvalidGain(name, got, f"expected shape ({nv}, {nv}){where}")
    if not np.all(np.isfinite(arr)):
        raise InvalidGain(name, got, f"expected finite numbers{where}")
    return arr


def _check_unit_pairs(plant: pin.Model, q: np.ndarray, what: str) -> None:
    """Continuous joints store (cos, sin): each pair must have norm 1."""
    for jid in range(1, plant.njoints):
        j = plant.joints[jid]
        if j.nq == 2 and j.nv == 1:
            norm = np.hypot(q[..., j.idx_q], q[..., j.idx_q + 1])
            worst = float(np.max(np.abs(norm - 1.0)))
            if worst > 1e-9:
                raise InvalidTrajectory(
                    f"{what}: joint {plant.names[jid]!r} is continuous, (cos, sin) must have norm 1, got an error "
                    f"of {worst:.3g}"
                )


def _pack(plant: pin.Model, case: KernelCase, index: int) -> dict:
    where = f"case {index}: "
    nq, nv = plant.nq, plant.nv
    kp, kd, m0 = _law_gains(case.controller, case.kp, case.kd, case.m0, nv, index)
    _check_settings(case, where)
    rows = 2 * int(case.n_steps) + 1
    q0 = _array(case.q0, (nq,), f"{where}q0", InvalidSimulation)
    q_des = _array(case.q_des, (rows, nq), f"{where}q_des (2 n_steps + 1 rows)", InvalidTrajectory)
    _check_unit_pairs(plant, q0, f"{where}q0")
    _check_unit_pairs(plant, q_des, f"{where}q_des")
    return {
        "controller": CONTROLLERS.index(case.controller),
        "kp": kp,
        "kd": kd,
        "m0": m0,
        "dt": float(case.dt),
        "n_steps": int(case.n_steps),
        "hold": 0 if case.control == "continuous" else int(case.hold),
        "q0": q0,
        "v0": _array(case.v0, (nv,), f"{where}v0", InvalidSimulation),
        "q_des": q_des,
        "v_des": _array(case.v_des, (rows, nv), f"{where}v_des (2 n_steps + 1 rows)", InvalidTrajectory),
        "a_des": _array(case.a_des, (rows, nv), f"{where}a_des (2 n_steps + 1 rows)", InvalidTrajectory),
        "tau_bound": float(case.tau_bound),
        "v_bound": float(case.v_bound),
    }


def _check_settings(case: KernelCase, where: str) -> None:
    """The control mode, step, step count, hold and bounds of a case."""
    if case.control not in CONTROL_MODES:
        raise InvalidSimulation(f"{where}control: expected one of {', '.join(CONTROL_MODES)}, got {case.control!r}")
    if not (isinstance(case.dt, int | float) and math.isfinite(case.dt) and case.dt > 0):
        raise InvalidSimulation(f"{where}dt: expected a finite step > 0 s, got {case.dt!r}")
    for name, what in (("n_steps", "an integer"), ("hold", "an integer number of steps")):
        count = getattr(case, name)
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
            raise InvalidSimulation(f"{where}{name}: expected {what} >= 1, got {count!r}")
    for name in ("tau_bound", "v_bound"):
        bound = getattr(case, name)
        if not (isinstance(bound, int | float) and bound > 0):  # NaN fails too
            raise InvalidSimulation(f"{where}{name}: expected a bound > 0 (inf for none), got {bound!r}")


def _empty_record(plant: pin.Model, n_steps: int) -> dict[str, np.ndarray]:
    rows = n_steps + 1
    return {key: np.empty((rows, plant.nq if key == "q" else plant.nv)) for key in ("q", "v", "tau", "e", "edot")}


def _unpack(case: KernelCase, rec: dict[str, np.ndarray], out: tuple[int, int, str], index: int) -> KernelResult:
    n_valid, status, message = out[0], _kernel.STATUS_NAMES[out[1]], out[2]
    if status == "error":  # a C++ exception: an input the checks above let through
        raise InvalidSimulation(f"case {index}: the kernel failed: {message}")
    if n_valid < case.n_steps + 1:  # a truncated record: keep the valid rows only, not the whole allocation
        rec = {key: x[:n_valid].copy() for key, x in rec.items()}
    return KernelResult(dt=float(case.dt), n_steps=int(case.n_steps), status=status, message=message, **rec)


class ControlLaw:
    r"""One built-in control law in the compiled kernel, called once per state (the one-call controller step).

    The same law as the loop's (see the module docstring), with its own ``pin.Data``:
    ``law(q, v, q_des, v_des, a_des)`` returns τ [N m], shape (nv,). Float64 arrays go to C++
    without a copy; anything else (lists, integers) is converted first.

    Args:
        model: the controller's model M_c (kept alive by the law; not to be resized meanwhile).
        controller: ``"ctc"``, ``"pd"`` or ``"pd_gravity"``.
        kp: proportional gain K_p [1/s²], shape (nv, nv).
        kd: derivative gain K_d [1/s], shape (nv, nv).
        m0: constant inertia M_0 [kg m²] of the PD baselines, shape (nv, nv); unused by ``"ctc"``.

    Raises:
        KernelUnavailable: the kernel is not built or does not match the installed pin.
        InvalidSimulation, InvalidGain: a model, controller kind or gain of the wrong type or shape.
    """

    def __init__(self, model: pin.Model, controller: str, kp, kd, m0=None) -> None:
        if _kernel is None:
            raise KernelUnavailable(_UNAVAILABLE)
        if not isinstance(model, pin.Model):
            raise InvalidSimulation(f"model: expected a pin.Model, got {type(model).__name__}")
        gains = _law_gains(controller, kp, kd, m0, model.nv)
        self.controller = controller
        self._law = _kernel.ControlLaw(model, CONTROLLERS.index(controller), *gains)
        self._torque = self._law.torque

    def __call__(self, q, v, q_des, v_des, a_des) -> np.ndarray:
        """Joint torques τ [N m], shape (nv,), from q (nq,), v [rad/s] (nv,), q_des (nq,), v_des, a_des (nv,).

        Raises:
            InvalidSimulation: an argument of the wrong size (the message names it) or not numbers.
        """
        try:
            return self._torque(q, v, q_des, v_des, a_des)
        except TypeError:  # boost.python's ArgumentError: not all float64 arrays
            return self._call_converted(q, v, q_des, v_des, a_des)
        except ValueError as err:  # a size, checked in C++
            raise InvalidSimulation(str(err)) from None

    def _call_converted(self, *values) -> np.ndarray:
        args = [_as_float(x, name, InvalidSimulation) for x, name in zip(values, _ARGS, strict=True)]
        for x, name in zip(args, _ARGS, strict=True):
            if x.ndim != 1:
                raise InvalidSimulation(f"{name}: expected a vector, got shape {x.shape}")
        try:
            return self._torque(*args)
        except ValueError as err:
            raise InvalidSimulation(str(err)) from None


_ARGS = ("q", "v", "q_des", "v_des", "a_des")
