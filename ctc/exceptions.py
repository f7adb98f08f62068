"""The one place for ctc's exceptions.

Every error ctc raises on bad input is a :class:`CtcError`. Each specific
class also subclasses the matching builtin (``ValueError``, ``FileNotFoundError``
...), so ``except ValueError`` keeps working for callers who do not know ctc.
The fields carry the structured facts (file, link, joint, value) so that a
program can react without parsing the message; the CLI prints ``str(err)`` on
one line and exits with code 2.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class CtcError(Exception):
    """Root of every error ctc raises on purpose."""


class RobotFileError(CtcError, ValueError):
    """A robot description file is missing, unreadable or invalid.

    Attributes:
        path: the file concerned (may be ``None`` for in-memory text).
        link: the link concerned, if any.
        joint: the joint concerned, if any.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | None = None,
        link: str | None = None,
        joint: str | None = None,
    ) -> None:
        prefix = f"{path}: " if path else ""
        super().__init__(prefix + message)
        self.path = path
        self.link = link
        self.joint = joint


class RobotNotFound(CtcError, LookupError):
    """A robot name or file that ctc cannot find.

    Attributes:
        name: what was asked for.
        choices: the close matches, or the valid names.
    """

    def __init__(self, name: str, choices: Sequence[str] = (), hint: str = "") -> None:
        message = f"unknown robot {name!r}"
        if choices:
            message += f"; did you mean one of: {', '.join(choices)}?"
        if hint:
            message += f" ({hint})"
        super().__init__(message)
        self.name = name
        self.choices = tuple(choices)


class InvalidGain(CtcError, ValueError):
    """A gain or a time-domain specification that cannot be used.

    Attributes:
        name: the gain or spec concerned ("kp", "kd", "zeta", ...).
        value: the offending value.
    """

    def __init__(self, name: str, value: Any, reason: str) -> None:
        shown = value.tolist() if hasattr(value, "tolist") else value  # a NumPy array on one line
        super().__init__(f"invalid {name} = {shown!r}: {reason}")
        self.name = name
        self.value = value


class InvalidTrajectory(CtcError, ValueError):
    """A desired trajectory that is not finite, not increasing in time, or outside the limits."""


class InvalidConfig(CtcError, ValueError):
    """A run configuration with an unknown key, a wrong type or a missing value.

    Attributes:
        key: the dotted key path concerned ("trajectory.kind").
        valid: the valid keys or values at that place, if known.
    """

    def __init__(self, key: str, reason: str, valid: Sequence[str] = ()) -> None:
        message = f"config {key!r}: {reason}"
        if valid:
            message += f" (valid: {', '.join(valid)})"
        super().__init__(message)
        self.key = key
        self.valid = tuple(valid)


class InvalidSimulation(CtcError, ValueError):
    """Simulation settings that cannot run: step, duration, control period, initial state."""


class SimulationDiverged(CtcError, RuntimeError):
    """A run whose state or torque became non-finite or exceeded its bound.

    Attributes:
        time: the simulated time [s] at which it was detected.
        step: the step index at which it was detected.
        result: the partial record up to that point (a ``SimulationResult``).
        joint: the first joint (or configuration entry) whose state or torque broke, if known.
    """

    def __init__(self, message: str, *, time: float, step: int, result: Any = None, joint: str | None = None) -> None:
        super().__init__(message)
        self.time = time
        self.step = step
        self.result = result
        self.joint = joint


class KernelUnavailable(CtcError, ImportError):
    """The compiled closed loop ``ctc.engines._kernel`` is not built, or was built against other library versions.

    Also: engine "generated" cannot run (a joint it does not write, no C compiler, a compiler error).

    Attributes:
        joint: the joint concerned, if any.
    """

    def __init__(self, message: object, *, joint: str | None = None) -> None:
        super().__init__(message)
        self.joint = joint


class CacheEntryDamaged(KernelUnavailable):
    """A compiled model in the cache that fails its check (no record, other bytes, truncated, no functions).

    Engine "generated" builds it again, once, instead of loading it.

    Attributes:
        path: the file concerned.
    """

    def __init__(self, message: object, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class OutputDirError(CtcError, FileExistsError):
    """An output folder that holds files ctc did not write (use ``--force``)."""


class InvalidData(CtcError, ValueError):
    """Identification data that cannot be used: a file that is not a table, a missing column, bad values.

    Attributes:
        path: the file concerned, if any.
        column: the column concerned, if any.
        joint: the joint concerned, if any.
    """

    def __init__(self, message: str, *, path: str | None = None, column: str | None = None, joint: str | None = None):
        prefix = f"{path}: " if path else ""
        super().__init__(prefix + message)
        self.path = path
        self.column = column
        self.joint = joint


class NotIdentifiable(CtcError, ValueError):
    """A motion that does not determine every base parameter (the stacked regressor is rank-deficient).

    Attributes:
        rank: the numeric rank of the data's base regressor.
        expected: the number of base parameters.
        parameters: the base parameters the data determine worst (may be empty).
        cond: cond(W) of the data's base regressor.
    """

    def __init__(self, *, rank: int, expected: int, parameters: Sequence[str] = (), cond: float = float("inf")):
        message = f"the data determine {rank} of the {expected} base parameters (cond(W) = {cond:.3g})"
        if parameters:
            message += f"; weakest: {', '.join(parameters)}"
        super().__init__(message + ": use a more exciting motion (ctc excite) or more samples")
        self.rank = rank
        self.expected = expected
        self.parameters = tuple(parameters)
        self.cond = cond


class RunTooLarge(InvalidSimulation):
    """A run whose record would not fit in the memory budget (refused before it starts).

    Attributes:
        steps: the number of steps asked for (duration / dt; may be inf).
        bytes_needed: the estimated memory of the record and the desired motion [bytes].
        budget: the memory budget [bytes].
    """

    def __init__(self, message: str, *, steps: float, bytes_needed: float, budget: int) -> None:
        super().__init__(message)
        self.steps = steps
        self.bytes_needed = bytes_needed
        self.budget = budget


class DerivationTimeout(CtcError, TimeoutError):
    """A symbolic derivation (``ctc derive``) that did not finish within its time limit.

    Attributes:
        dof: degrees of freedom of the robot derived.
        timeout: the limit [s].
        stage: what was being computed when it was stopped ("" if unknown).
    """

    def __init__(self, *, dof: int, timeout: float, stage: str = "") -> None:
        where = f"; stopped while computing {stage}" if stage else ""
        super().__init__(
            f"the derivation of a {dof}-DOF chain did not finish in {timeout:g} s{where} (the expressions grow "
            "about 5x per joint with generic axes: chains of up to 4 joints take seconds; give more time "
            "with --timeout)"
        )
        self.dof = dof
        self.timeout = timeout
        self.stage = stage
