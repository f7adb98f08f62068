r"""The compiled closed loop: the built-in controllers with the RK4 plant, in C++ (``ctc.engines._kernel``).

The kernel runs the loop of :mod:`ctc.engines.python_loop` (the reference) on the very
``pin.Model`` objects the Python side built (locked joints, changed gravity, a mismatched
controller model), received by reference, with no copy; it takes and returns the same
:class:`~ctc.engines.contract.LoopInput` and :class:`~ctc.engines.contract.LoopOutput`.
The desired trajectory is evaluated up front on the half-step grid :math:`t_j = j\,dt/2`,
:math:`j = 0..2N`, because RK4 evaluates the controller at :math:`t_k`,
:math:`t_k + dt/2` and :math:`t_k + dt`.

Control laws (:class:`~ctc.engines.contract.KernelLaw`), with :math:`e = q_{des} \ominus q`
(``pin.difference``) and :math:`\dot e = v_{des} - v`:

.. math::

    \text{ctc:}\quad \tau = M_c(q)\,y + C_c(q, v)\,v + G_c(q),\quad
        y = a_{des} + K_d \dot e + K_p e \qquad \text{(eqs. 2, 4)}

    \text{pd:}\quad \tau = M_0 (K_p e + K_d \dot e) \qquad
    \text{pd\_gravity:}\quad \tau = M_0 (K_p e + K_d \dot e) + G_c(q)

    \text{adaptive:}\quad \tau = Y_c(q, v, \dot q_r, \ddot q_r)\,\hat\Phi + K_D s,\quad
        \dot{\hat\Phi} = \Gamma Y_c^\top s \qquad \text{(Slotine \& Li 1987, see :mod:`ctc.controller.adaptive`)}

    \text{task\_space:}\quad \tau = \mathrm{RNEA}_c\big(q, v, J^+(a^* - \dot J v - J \ddot q_0) + \ddot q_0\big)
        \qquad \text{(the frame's error, see :mod:`ctc.controller.task_space`)}

Plant: :math:`\dot q = v`, :math:`\dot v = \mathrm{ABA}_P(q, v, \tau)`, classical RK4
on the configuration manifold (``pin.integrate``). In continuous control (``hold`` 0) each RK4
stage evaluates the controller; in sampled control the torque computed at step
``k`` with ``k % hold == 0`` is held (zero-order hold) over ``hold`` steps. An adaptive law's
estimates Φ̂ are a state: RK4 with (q, v) under continuous control, forward Euler over the period
under sampled control, recorded in the extra "phi" (see :mod:`ctc.engines.python_loop`).

Record, ``N + 1`` rows ``k = 0..N``: ``q_k``, ``v_k``, ``tau_k`` (the first-stage torque,
or the torque held during step ``k``), ``e_k``, ``e_dot_k`` (against the desired sample
``2k``). A run stops at the first row whose q, v or tau is not finite, or whose
:math:`\max|\tau|` exceeds ``tau_bound`` or :math:`\max|v|` exceeds ``v_bound``; the
record then holds the rows before it, and that row is kept in ``divergence``.

The C++ module's tables of controller kinds and statuses are checked at import against
:mod:`ctc.engines.contract`'s; ``import pinocchio`` happens here before the extension is imported:
it loads the libraries the extension links (``libpinocchio_default``, ``libeigenpy``, boost.python).
"""

from __future__ import annotations

import importlib
import math
import os
import threading
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any, NamedTuple, cast

import eigenpy
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.engines import workers

if TYPE_CHECKING:
    from ctc.engines.dynamics_writer.library import GeneratedDynamics
from ctc.engines.contract import (
    KernelLaw,
    LoopController,
    LoopInput,
    LoopOutput,
    LoopStats,
    PlantTerms,
    ProgressFn,
    SensorTerms,
    divergence,
    empty_record,
    engine_name,
)
from ctc.exceptions import CtcError, InvalidSimulation, InvalidTrajectory, KernelUnavailable
from ctc.names import (
    CONTROLLER_KINDS,
    FORWARD_DYNAMICS,
    FRICTION_COMPENSATIONS,
    FRICTION_STEPS,
    KERNEL_STATUSES,
    VELOCITY_ESTIMATES,
    DivergenceCause,
    EngineName,
    KernelStatus,
)

__all__ = [
    "GENERATED_LAW_KINDS",
    "LANES_MIN_NV",
    "ControlLaw",
    "Outcome",
    "available",
    "engine_choice",
    "extension",
    "generated_addresses",
    "law_dict",
    "load_extension",
    "run_batch",
    "run_cases",
    "run_loop",
    "unavailable_reason",
    "usable_cores",
]


def load_extension() -> tuple[ModuleType | None, str | None]:
    """Import ``ctc.engines._kernel`` and check it: (the module, None), or (None, why it cannot be used)."""
    try:
        _kernel = importlib.import_module("ctc.engines._kernel")
    except ImportError as err:
        return None, f"ctc.engines._kernel is not built ({err}); reinstall ctc with pip (pip install -e .)"
    built = (_kernel.PINOCCHIO_VERSION, _kernel.EIGENPY_VERSION)
    running = (pin.__version__, eigenpy.__version__)
    if built != running:
        return None, (
            f"ctc.engines._kernel was built against pin {built[0]} / eigenpy {built[1]} but pin {running[0]} / eigenpy "
            f"{running[1]} is installed (C++ ABI): rebuild it with pip install -e ."
        )
    tables = (
        ("CONTROLLER_KINDS", CONTROLLER_KINDS),
        ("FRICTION_COMPENSATIONS", FRICTION_COMPENSATIONS),
        ("VELOCITY_ESTIMATES", VELOCITY_ESTIMATES),
        ("FORWARD_DYNAMICS", FORWARD_DYNAMICS),
        ("STATUS_NAMES", KERNEL_STATUSES),
    )
    for name, ours in tables:
        theirs = getattr(_kernel, name, None)
        if theirs != ours:
            return None, (
                f"ctc.engines._kernel's {name} {theirs} differ from ctc.engines.contract's {ours}: rebuild it with "
                "pip install -e ."
            )
    return _kernel, None


_kernel, _UNAVAILABLE = load_extension()


def extension() -> ModuleType | None:
    """The compiled extension in use (None when it is unavailable: :func:`unavailable_reason`)."""
    return _kernel


def available() -> bool:
    """True when the compiled kernel is built and matches the installed pin, eigenpy and our tables."""
    return _kernel is not None


def unavailable_reason(controller: LoopController | None = None) -> str | None:
    """Why the kernel cannot run (this controller, when given); ``None`` when it can."""
    if controller is not None and controller.kernel_law() is None:
        return (
            f"the kernel runs the built-in controllers only ({', '.join(CONTROLLER_KINDS)}), not "
            f"{type(controller).__name__}"
        )
    return _UNAVAILABLE


#: The laws that call the controller model's RNEA, which engine "generated" runs as generated code (pd calls
#: none; the adaptive law's regressor stays Pinocchio's).
GENERATED_LAW_KINDS = ("ctc", "feedforward", "pd_gravity", "task_space")
#: The fewest velocities a plant has for a batch to run its cases in lanes (4 a forward call, in lockstep). Measured
#: (CPU per case, 128 continuous computed-torque cases of a gain grid, medians of 7 interleaved rounds, one thread):
#: lanes ÷ one by one 1.04 for the two-link arm (0.1 s cases: its forward dynamics are 62 flops, the lockstep costs
#: more than the lanes save), 0.81 for the UR5 (6 joints), 0.75 for the Panda (7).
LANES_MIN_NV = 6
#: Whether the kernel computes the cos and sin of the revolute joints' angles once per configuration for the law's
#: generated RNEA and the plant's generated forward dynamics (the records are bit for bit the same either way).
SHARE_TRIG = True
#: The laws whose RNEA is at the measured configuration, which the plant's forward dynamics at a stage share
#: (feedforward's is at q_des).
TRIG_LAW_KINDS = ("ctc", "pd_gravity", "task_space")


def _generated_models(controller: LoopController, plant: pin.Model, law: KernelLaw | None = None) -> list[pin.Model]:
    """The models engine "generated" writes as C: the plant's, and the law's when it calls RNEA.

    ``law``: the controller's :meth:`kernel_law`, when the caller has it (None: asked here).
    """
    law = controller.kernel_law() if law is None else law
    return [plant] + ([law.model] if law is not None and law.kind in GENERATED_LAW_KINDS else [])


def generated_reason(controller: LoopController, plant: pin.Model) -> str | None:
    """Why engine "generated" cannot run this controller on this plant (a joint it does not write); None: it can."""
    return _unwritable(_generated_models(controller, plant))


def _unwritable(models: Sequence[pin.Model]) -> str | None:
    """Why one of the models cannot be written as C (the joint named), or None."""
    from ctc.engines.dynamics_writer import unsupported_joint

    for model in models:
        bad = unsupported_joint(model)
        if bad is not None:
            return bad[1]
    return None


def engine_choice(
    value: object, controller: LoopController, plant: pin.Model, *, generated: bool = True, steps: int | None = None
) -> tuple[EngineName, str | None]:
    """The engine for ``value`` of :func:`ctc.simulation.simulate`, and why "auto" did not take generated code.

    The note is one line when "auto" could not take the generated dynamics (else None).

    "python" stays; "kernel" and "generated" run when they can and raise when they cannot. "auto" is
    "generated" when the kernel can run the controller and the models' dynamics are in the cache or can
    be generated and compiled within "auto"'s bounds (done here, once per set of model numbers, then cached:
    0.06 s for the two-link arm, ~0.6 s for the Panda; at most ``AUTO_MAX_LINES`` lines of C, about 33
    joints: :func:`ctc.engines.dynamics_writer.compiled`),
    else the kernel (with the reason as the note), else the Python loop (a controller
    the kernel does not run: no note, that is what "auto" means). ``generated=False`` leaves generated
    code out of "auto" (a sweep whose cases do not share one model: :mod:`ctc.sweeps.engine`). With ``steps`` (the
    run's), "auto" builds only where the run repays the build (:func:`ctc.engines.dynamics_writer.repaid`;
    else the kernel, no note); a library already built is taken whatever the run.

    Raises:
        InvalidSimulation: ``value`` is no engine name.
        KernelUnavailable: "kernel" or "generated" cannot run (the reason named).
    """
    engine, note, _ = chosen_engine(value, controller, plant, generated=generated, steps=steps)
    return engine, note


def chosen_engine(
    value: object, controller: LoopController, plant: pin.Model, *, generated: bool = True, steps: int | None = None
) -> tuple[EngineName, str | None, tuple[GeneratedDynamics, ...]]:
    """:func:`engine_choice`'s engine and note, with the libraries "auto" loaded when it took generated code.

    The libraries are those of :func:`_generated_models`, in its order (the plant's, then the law model's when
    its law calls RNEA), for :attr:`LoopInput.generated_code`; empty for any other choice. The controller's law
    is built and each model hashed once here.
    """
    engine = engine_name(value)
    if engine == "python":
        return "python", None, ()
    law = controller.kernel_law()
    reason = _UNAVAILABLE if law is not None else unavailable_reason(controller)
    if engine != "auto":
        if engine == "generated" and reason is None:
            reason = _unwritable(_generated_models(controller, plant, law))
        if reason:
            raise KernelUnavailable(f"engine {engine!r} cannot run: {reason}")
        return engine, None, ()
    if reason:
        return "python", None, ()
    return _auto_engine(_generated_models(controller, plant, law), generated, steps)


def _auto_engine(
    models: list[pin.Model], generated: bool, steps: int | None
) -> tuple[EngineName, str | None, tuple[GeneratedDynamics, ...]]:
    """Engine "auto" for a controller the kernel runs: :func:`chosen_engine` given the models to generate."""
    if not generated:
        return "kernel", None, ()
    from ctc.engines.dynamics_writer import model_key

    why = _unwritable(models)
    keys = [model_key(model) for model in models] if why is None else []
    if why is None and steps is not None and not _repaid(models, keys, steps, if_built=True):
        return "kernel", None, ()
    code: tuple[GeneratedDynamics, ...] = ()
    if why is None:
        code, why = _compiled_code(models, keys)
    if why:
        return "kernel", f"engine 'auto': the Pinocchio kernel runs, not generated dynamics: {why}", ()
    return "generated", None, code


def build_repaid(controller: LoopController, plant: pin.Model, steps: int, *, if_built: bool = True) -> bool:
    """Whether a run of ``steps`` repays building the models' generated dynamics (True: built, or it cannot say).

    ``if_built=False``: the models' figures alone decide, not the libraries this machine holds (a sweep's rule,
    :mod:`ctc.sweeps.engine`, the same on every worker).
    """
    from ctc.engines.dynamics_writer import model_key

    models = _generated_models(controller, plant)
    return _repaid(models, [model_key(model) for model in models], steps, if_built=if_built)


def _repaid(models: Sequence[pin.Model], keys: Sequence[str], steps: int, *, if_built: bool) -> bool:
    """:func:`build_repaid` of the models and their :func:`model_key` values."""
    from ctc.engines.dynamics_writer import repaid

    try:
        return all(repaid(m, steps, if_built=if_built, key=k) for m, k in zip(models, keys, strict=True))
    except KernelUnavailable:
        return True  # compiling says why in the note


def _compiled_code(
    models: Sequence[pin.Model], keys: Sequence[str]
) -> tuple[tuple[GeneratedDynamics, ...], str | None]:
    """Compile (or load from the cache) the models' generated dynamics: the libraries, or () and why that failed."""
    from ctc.engines.dynamics_writer import compiled

    try:
        return tuple(compiled(m, auto=True, key=k) for m, k in zip(models, keys, strict=True)), None
    except KernelUnavailable as err:
        return (), str(err)


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one): run_batch's default threads."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def run_loop(inp: LoopInput, progress: ProgressFn | None = None) -> LoopOutput:
    """The closed loop of :func:`ctc.engines.python_loop.run_loop`, in the compiled kernel.

    The kernel runs the whole loop in one call, on a worker thread with the GIL released (a thread parked
    by an earlier run, :mod:`ctc.engines.workers`: no thread start-up per run), and
    publishes its step in a flag array that this thread reads to report progress (progress(k, N),
    about ten times a second); Ctrl-C (or SIGTERM turned into it by the CLI, or a progress callback
    raising KeyboardInterrupt) sets the stop flag, and the kernel ends at its next check (every 1024
    steps) with the rows so far ("interrupted"; a run that ends first is "interrupted" too).

    Raises:
        KernelUnavailable: the kernel is not built, or the controller has no compiled law.
        InvalidSimulation, InvalidGain, InvalidTrajectory: an input of the wrong shape or value.
    """
    law = _law(inp)
    rec = empty_record(inp.plant, inp.n_steps, inp.extras, _parameters(law), inp.record_every)
    flags = np.zeros(2, dtype=np.int64)  # [step reached, stop requested]
    outcome: list[Outcome] = []
    failure: list[BaseException] = []
    done = threading.Event()  # set after the work: Event.wait stays right when Ctrl-C interrupts it

    def work() -> None:
        try:
            outcome.extend(run_cases([inp], [law], [rec], 1, flags))
        except BaseException as err:  # handed to the caller's thread
            failure.append(err)

    workers.submit(work, done)  # a parked worker thread of an earlier run, or a new one
    interrupted = False
    while not done.is_set():
        try:
            if not done.wait(0.1) and progress is not None and not interrupted:
                progress(int(flags[0]), inp.n_steps)
        except KeyboardInterrupt:  # Ctrl-C (or a progress callback that stops the run): the kernel ends soon
            flags[1], interrupted = 1, True
    if failure:
        raise failure[0]
    done_case = outcome[0]
    rows, status = done_case.rows, done_case.status
    if status == "interrupted" or (interrupted and status == "completed"):
        copied = {k: x[:rows].copy() for k, x in rec.items()}
        return LoopOutput.of_record(copied, rows, "interrupted", None, *done_case.figures)
    if status != "completed":
        return _diverged(inp, rec, done_case)
    if progress is not None:
        progress(inp.n_steps, inp.n_steps)
    return LoopOutput.of_record(rec, rows, "completed", None, *done_case.figures)


def run_batch(inputs: Sequence[LoopInput], threads: int | None = None, *, lanes: bool = True) -> list[LoopOutput]:
    """Run many closed loops sharing one plant and one controller model, on threads, the GIL released.

    The kernel reads float64 C-contiguous desired arrays in place (inputs that share one grid share
    its memory; other arrays are converted once) and writes each record straight into its arrays.
    Gains, trajectories, initial states, steps and bounds may differ from input to input.

    Args:
        inputs: the runs; all on the same plant ``pin.Model`` object, all their controllers' laws
            on the same controller ``pin.Model`` object (not to be changed while this runs).
        threads: worker threads; default: the cores this process may use.
        lanes: on generated code with lanes (:data:`ctc.engines.dynamics_writer.LANES` cases per call of the
            plant's forward dynamics, SIMD), each thread runs that many cases in lockstep; the records are
            those of the cases run one by one, bit for bit (False: one by one).

    Returns:
        one record per input, in order (a truncated record is copied out of its allocation).

    Raises:
        KernelUnavailable: the kernel is not built, or a controller has no compiled law.
        InvalidSimulation, InvalidGain, InvalidTrajectory: an input of the wrong shape or value, or
            inputs on different models (the message names the input's index).
    """
    if threads is None:
        threads = usable_cores()
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InvalidSimulation(f"threads: expected an integer >= 1, got {threads!r}")
    laws = [_law(inp, case_prefix(i, len(inputs))) for i, inp in enumerate(inputs)]
    records = [  # the kernel writes into them
        empty_record(inp.plant, inp.n_steps, inp.extras, _parameters(law), inp.record_every)
        for inp, law in zip(inputs, laws, strict=True)
    ]
    outcomes = run_cases(inputs, laws, records, threads, lanes=lanes)
    return [
        LoopOutput.of_record(rec, case.rows, "completed", None, *case.figures)
        if case.status == "completed"
        else _diverged(inp, rec, case)
        for inp, rec, case in zip(inputs, records, outcomes, strict=True)
    ]


def case_prefix(index: int, count: int) -> str:
    """The prefix "case i: " of a message about input i of a batch of several; nothing for a single run."""
    return f"case {index}: " if count > 1 else ""


def _law(inp: LoopInput, where: str = "") -> KernelLaw:
    """The controller's compiled law (``where``: the batch index, for the error message)."""
    if _kernel is None:
        raise KernelUnavailable(_UNAVAILABLE)
    law = inp.controller.kernel_law()
    if law is None:
        raise KernelUnavailable(f"{where}{unavailable_reason(inp.controller)}")
    return law


def _parameters(law: KernelLaw) -> int:
    """The number of estimates p an adaptive law carries (0 for the others)."""
    return 0 if law.adaptation is None else law.adaptation.size


class Outcome(NamedTuple):
    """How the kernel ended one case: valid rows, status, healthy steps, and the figures of :class:`LoopOutput`."""

    rows: int
    status: KernelStatus
    steps: int
    figures: tuple[np.ndarray, LoopStats, float]  # saturated steps per joint, statistics, the loop's seconds


def run_cases(
    inputs: Sequence[LoopInput],
    laws: Sequence[KernelLaw],
    records: Sequence[dict[str, np.ndarray]],
    threads: int,
    flags: np.ndarray | None = None,
    *,
    lanes: bool = True,
) -> list[Outcome]:
    """Check and run the inputs, writing into ``records``; how each ended (:func:`run_batch` builds the records).

    ``flags``: the stop flags the loop polls ([0, 1] stops it at its first check), for the first input.
    """
    if not inputs:
        return []
    plant, ctrl = _shared_models(inputs, laws)
    addresses: dict[tuple[bool, bool], dict[str, int]] = {}  # one plant, one law model: looked up once per kind

    def generated(inp: LoopInput, law: KernelLaw) -> dict[str, int]:
        key = (inp.generated, law.kind in GENERATED_LAW_KINDS)
        if key not in addresses:
            addresses[key] = generated_addresses(inp, law)
        return addresses[key]

    checked: dict = {}  # the desired arrays checked, by grid (a sweep's cases share one)
    packed = [
        _pack(inp, law, case_prefix(i, len(inputs)), generated(inp, law), checked)
        for i, (inp, law) in enumerate(zip(inputs, laws, strict=True))
    ]
    if flags is not None:
        packed[0]["control"] = flags
    raw = cast(ModuleType, _kernel).run_batch(plant, ctrl, packed, list(records), threads, lanes)
    outcomes: list[Outcome] = []
    for i, (rows, code, message, saturated, steps, figures, seconds) in enumerate(raw):
        status = KERNEL_STATUSES[code]
        if status == "error":  # a C++ exception: an input the checks here let through
            raise InvalidSimulation(f"{case_prefix(i, len(inputs))}the kernel failed: {message}")
        stats = LoopStats(steps, *(np.asarray(figures[key], dtype=float) for key in _STATS))
        outcomes.append(Outcome(rows, status, steps, (np.array(saturated, dtype=np.int64), stats, seconds)))
    return outcomes


#: The kernel's statistics, in the order of :class:`LoopStats`' arrays.
_STATS = ("v_max", "tau_max", "e_max", "e_ssq", "q_min", "q_max")


def _diverged(inp: LoopInput, rec: dict[str, np.ndarray], case: Outcome) -> LoopOutput:
    """The output of a run the kernel stopped at step ``case.steps`` (its row ``case.rows`` written, unhealthy)."""
    cause = cast(DivergenceCause, case.status)  # not "completed" (the caller's test) nor "error" (raised by _run)
    rows = case.rows
    failed = divergence(inp, case.steps, {key: x[rows] for key, x in rec.items()}, cause)
    copied = {key: x[:rows].copy() for key, x in rec.items()}
    return LoopOutput.of_record(copied, rows, "diverged", failed, *case.figures)


def _shared_models(inputs: Sequence[LoopInput], laws: Sequence[KernelLaw]) -> tuple[pin.Model, pin.Model]:
    """The one plant model and the one controller model of a batch (each the very same object in every input)."""
    plant, ctrl = inputs[0].plant, laws[0].model
    if not isinstance(plant, pin.Model):
        raise InvalidSimulation(f"case 0: plant: expected a pin.Model, got {type(plant).__name__}")
    for i, (inp, law) in enumerate(zip(inputs, laws, strict=True)):
        for what, model, first in (("plant", inp.plant, plant), ("controller model", law.model, ctrl)):
            if model is not first:
                raise InvalidSimulation(
                    f"case {i}: {what}: expected the very {what} object of case 0 (a batch runs on one plant "
                    f"model and one controller model), got another {type(model).__name__}"
                )
    if (ctrl.nq, ctrl.nv) != (plant.nq, plant.nv):
        raise InvalidSimulation(
            f"controller model: expected nq = {plant.nq}, nv = {plant.nv} as the plant, got nq = {ctrl.nq}, "
            f"nv = {ctrl.nv}"
        )
    return plant, ctrl


def _as_float(value: object, what: str, error: Callable[[str], CtcError]) -> np.ndarray:
    try:
        return np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{what}: expected an array of numbers, got {type(value).__name__}") from None


def _array(value: object, shape: tuple[int, ...], what: str, error: Callable[[str], CtcError]) -> np.ndarray:
    arr = _as_float(value, what, error)
    if arr.shape != shape:
        raise error(f"{what}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{what}: expected finite numbers, got {np.count_nonzero(~np.isfinite(arr))} non-finite")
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


def _pack(
    inp: LoopInput, law: KernelLaw, where: str, addresses: dict[str, int], checked: dict | None = None
) -> dict[str, Any]:
    """The kernel's dict of one input, checked (its desired arrays: the very ones, when float64).

    ``where``: the input's :func:`case_prefix`, before each message; ``addresses``: its
    :func:`generated_addresses`; ``checked``: what a batch checked already of the desired arrays, by grid, rows
    and plant (cases sharing a grid check it once, in the same order: the first case raises as it would alone).
    """
    nq, nv = inp.plant.nq, inp.plant.nv
    _check_settings(inp, where)
    grid = inp.grid
    rows = grid.per_step * int(inp.n_steps) + 1
    what = "2 n_steps + 1 rows" if grid.half_steps else "n_steps + 1 rows"
    if not grid.half_steps and not inp.hold:
        raise InvalidSimulation(f"{where}grid: continuous control reads the half-step grid, got the steps alone")
    done = {} if checked is None else checked
    key = (id(grid), rows, id(inp.plant))

    def once(part: str, make: Callable[[], Any]) -> Any:
        if (part, key) not in done:
            done[(part, key)] = make()
        return done[(part, key)]

    q0 = _array(inp.q0, (nq,), f"{where}q0", InvalidSimulation)
    q_des = once("q", lambda: _array(grid.q, (rows, nq), f"{where}q_des ({what})", InvalidTrajectory))
    _check_unit_pairs(inp.plant, q0, f"{where}q0")
    once("pairs", lambda: _check_unit_pairs(inp.plant, q_des, f"{where}q_des"))
    terms, sensor = inp.plant_terms, inp.sensor_terms
    _check_terms(inp, terms, sensor, where)
    if "phi" in inp.extras and law.adaptation is None:
        raise InvalidSimulation(f"{where}extras: 'phi' records an adaptive law's estimates, the law is {law.kind!r}")
    return {
        **law_dict(law),
        "dt": float(inp.dt),
        "n_steps": int(inp.n_steps),
        "hold": int(inp.hold),
        "q0": q0,
        "v0": _array(inp.v0, (nv,), f"{where}v0", InvalidSimulation),
        "q_des": q_des,
        "v_des": once("v", lambda: _array(grid.v, (rows, nv), f"{where}v_des ({what})", InvalidTrajectory)),
        "a_des": once("a", lambda: _array(grid.a, (rows, nv), f"{where}a_des ({what})", InvalidTrajectory)),
        "half_steps": bool(grid.half_steps),
        "record_every": int(inp.record_every),
        "tau_bound": float(inp.tau_bound),
        "v_bound": float(inp.v_bound),
        "delay": int(inp.delay),
        "plant_viscous": terms.friction.viscous,
        "plant_coulomb": terms.friction.coulomb,
        "plant_smoothing": terms.friction.smoothing,
        "disturbance": terms.disturbance,
        "torque_limit": terms.torque_limit,
        "lag": float(terms.actuator_time_constant),
        "substeps": int(terms.substeps),
        "stiff_substeps": int(terms.stiff_substeps),
        "friction_step": _friction_step(terms.friction_step),
        "noise": sensor.noise,
        "resolution": sensor.resolution,
        "velocity": VELOCITY_ESTIMATES.index(sensor.velocity),
        "alpha": float(sensor.filter_gain),
        "control": None,
        "forward_dynamics": FORWARD_DYNAMICS.index(inp.forward_algorithm),
        **addresses,
        **_task_arrays(inp, law, rows, where),
    }


def _friction_step(step: str) -> int:
    """The index of the plant's friction step in the kernel's FRICTION_STEPS (a kernel built before it: substep only).

    Raises:
        InvalidSimulation: "implicit" asked of a kernel that predates it (rebuild it with pip install -e .).
    """
    if step != "substep" and getattr(_kernel, "FRICTION_STEPS", None) != FRICTION_STEPS:
        raise InvalidSimulation(
            f"plant friction_step {step!r}: ctc.engines._kernel predates it, rebuild it with pip install -e ."
        )
    return FRICTION_STEPS.index(step)


def _task_arrays(inp: LoopInput, law: KernelLaw, rows: int, where: str) -> dict[str, np.ndarray | None]:
    """A task-space law's desired frame motion on the grid's rows: "x_p" (rows, 3), "x_rot" (rows, 9), "x_v", "x_a".

    Raises:
        InvalidSimulation: a task-space law without the frame's motion on the grid, or such a motion for another law.
    """
    task = inp.grid.task
    if (law.task is None) != (task is None):
        raise InvalidSimulation(
            f"{where}grid: a task_space law needs the frame's desired motion on the grid (and no other law takes it)"
        )
    if task is None:
        return {"x_p": None, "x_rot": None, "x_v": None, "x_a": None}
    return {
        f"x_{name}": _array(getattr(task, name), (rows, width), f"{where}task {name}", InvalidTrajectory)
        for name, width in (("p", 3), ("rot", 9), ("v", 6), ("a", 6))
    }


def generated_addresses(inp: LoopInput, law: KernelLaw) -> dict[str, Any]:
    """The addresses of the plant's generated forward dynamics and the law model's RNEA (0: Pinocchio's).

    ``plant_forward_lanes``: the plant's forward dynamics of several cases per call (0: the library has none, or
    the plant has fewer than :data:`LANES_MIN_NV` joints). ``plant_forward_trig`` and ``law_rnea_trig``: the two on
    the cos and sin of the revolute joints' angles (``trig_coordinates``, the union of both models' entries of q),
    which the kernel computes once per configuration for both (0 and []: each computes its own; with
    :data:`SHARE_TRIG` False, or a law whose RNEA is not at the plant's configuration).
    """
    none: dict[str, Any] = {
        "plant_forward": 0, "law_rnea": 0, "plant_forward_lanes": 0, "plant_forward_trig": 0, "law_rnea_trig": 0,
        "trig_coordinates": [],
    }  # fmt: skip
    if not inp.generated:
        return none
    from ctc.engines.dynamics_writer import compiled, trig_coordinates

    calls_rnea = law.kind in GENERATED_LAW_KINDS
    if len(inp.generated_code) == 1 + calls_rnea:  # the assembly's libraries: no model hashed again
        plant, rnea = inp.generated_code[0], inp.generated_code[-1] if calls_rnea else None
    else:
        rnea = compiled(law.model) if calls_rnea else None
        plant = compiled(inp.plant)
    lanes = plant.forward_lanes if inp.plant.nv >= LANES_MIN_NV else 0
    out = {**none, "plant_forward": plant.forward, "law_rnea": rnea.rnea if rnea else 0, "plant_forward_lanes": lanes}
    if SHARE_TRIG:
        law_trig = rnea.rnea_trig if rnea is not None and law.kind in TRIG_LAW_KINDS else 0
        coordinates = set(trig_coordinates(inp.plant)) | (set(trig_coordinates(law.model)) if law_trig else set())
        out.update(plant_forward_trig=plant.forward_trig, law_rnea_trig=law_trig, trig_coordinates=sorted(coordinates))
    return out


def law_dict(law: KernelLaw) -> dict[str, Any]:
    """The kernel's dict of a control law: kind, gains, friction compensation, the model's friction, adaptation."""
    friction = law.friction_model
    out: dict[str, Any] = {
        "controller": CONTROLLER_KINDS.index(law.kind),
        "kp": law.kp,
        "kd": law.kd,
        "m0": law.m0,
        "compensation": FRICTION_COMPENSATIONS.index(law.compensation),
        "law_viscous": friction.viscous,
        "law_coulomb": friction.coulomb,
        "law_smoothing": friction.smoothing,
    }
    if law.adaptation is not None:  # sizes checked by KernelLaw against its model
        a = law.adaptation
        out.update({"lambda": a.lambda_, "damping": a.damping, "gamma": a.gamma, "phi0": a.phi0, "project": a.project})
    if law.task is not None:  # checked by KernelLaw against its model
        t = law.task
        out.update({"frame": t.frame, "rows": list(t.rows), "task_kp": t.kp, "task_kd": t.kd, "threshold": t.threshold})
    return out


def _check_terms(inp: LoopInput, terms: PlantTerms, sensor: SensorTerms, where: str) -> None:
    """Shapes and values of the plant's and the sensor's terms (the arrays made contiguous float64 by their owners)."""
    nv, rows = inp.plant.nv, 2 * int(inp.n_steps) + 1
    if terms.friction.nv != nv:
        raise InvalidSimulation(f"{where}plant friction: expected {nv} joints, got {terms.friction.nv}")
    for name, grid in (("disturbance", terms.disturbance), ("noise", sensor.noise)):
        if grid is not None:
            _array(grid, (rows, nv), f"{where}{name} (2 n_steps + 1 rows)", InvalidSimulation)
    for name, vec in (("torque_limit", terms.torque_limit), ("resolution", sensor.resolution)):
        if vec is not None and np.shape(vec) != (nv,):
            raise InvalidSimulation(f"{where}{name}: expected shape ({nv},), got {np.shape(vec)}")
    for name, count in (("substeps", terms.substeps), ("stiff_substeps", terms.stiff_substeps)):
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
            raise InvalidSimulation(f"{where}{name}: expected an integer >= 1, got {count!r}")
    if inp.delay and not inp.hold:
        raise InvalidSimulation(f"{where}delay: a delay of {inp.delay} periods needs sampled control (hold > 0)")
    if sensor.velocity == "difference" and not inp.hold:
        raise InvalidSimulation(f"{where}sensor velocity 'difference' needs sampled control (hold > 0)")


def _check_settings(inp: LoopInput, where: str) -> None:
    """The step, step count, hold and bounds of an input."""
    if not (isinstance(inp.dt, int | float) and math.isfinite(inp.dt) and inp.dt > 0):
        raise InvalidSimulation(f"{where}dt: expected a finite step > 0 s, got {inp.dt!r}")
    for name, what, least in (("n_steps", "an integer", 1), ("hold", "an integer number of steps (0: continuous)", 0)):
        count = getattr(inp, name)
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < least:
            raise InvalidSimulation(f"{where}{name}: expected {what} >= {least}, got {count!r}")
    every = inp.record_every
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise InvalidSimulation(f"{where}record_every: expected an integer >= 1, got {every!r}")
    for name in ("tau_bound", "v_bound"):
        bound = getattr(inp, name)
        if not (isinstance(bound, int | float) and bound > 0):  # NaN fails too
            raise InvalidSimulation(f"{where}{name}: expected a bound > 0 (inf for none), got {bound!r}")


class ControlLaw:
    r"""One built-in control law in the compiled kernel, called once per state (the one-call controller step).

    The same law as the loop's (see the module docstring), with its own ``pin.Data``:
    ``law(q, v, q_des, v_des, a_des)`` returns τ [N m], shape (nv,). Float64 arrays go to C++
    without a copy; anything else (lists, integers) is converted first.

    Args:
        law: the kind, the controller's model M_c (kept alive; not to be resized meanwhile) and the gains.

    Raises:
        KernelUnavailable: the kernel is not built or does not match the installed pin.
    """

    def __init__(self, law: KernelLaw) -> None:
        if _kernel is None:
            raise KernelUnavailable(_UNAVAILABLE)
        self.law = law
        self._law = _kernel.ControlLaw(law.model, law_dict(law))
        self._torque = self._law.torque

    def __call__(self, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike, a_des: ArrayLike) -> np.ndarray:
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

    def _call_converted(self, *values: ArrayLike) -> np.ndarray:
        args = [_as_float(x, name, InvalidSimulation) for x, name in zip(values, _ARGS, strict=True)]
        for x, name in zip(args, _ARGS, strict=True):
            if x.ndim != 1:
                raise InvalidSimulation(f"{name}: expected a vector, got shape {x.shape}")
        try:
            return self._torque(*args)
        except ValueError as err:
            raise InvalidSimulation(str(err)) from None


_ARGS = ("q", "v", "q_des", "v_des", "a_des")
