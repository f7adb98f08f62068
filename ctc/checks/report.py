"""The report of ``ctc check``: its rows, the sampled states they are computed on, and how errors compare.

A check compares two independent computations of a quantity over many sampled
states and reports the largest absolute and relative difference. The relative
error is the absolute one divided by the largest magnitude of the reference
over the samples, so it stays meaningful where the reference crosses zero.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

#: Default agreement required of two computations of the same quantity.
DEFAULT_TOL = 1e-9


@dataclass(frozen=True)
class CheckRow:
    """One checked quantity.

    Attributes:
        name: what was compared ("M (CRBA) vs closed form").
        value: the figure the check is judged on (an error, or an estimated bound such as μ1).
        max_rel: max relative error, or ``None`` where not meaningful.
        tol: the bound the value is judged against (see ``kind``), ``None`` for estimates.
        passed: whether the check holds.
        unit: the unit of ``value``.
        note: a short explanation (estimated bound, equation number).
        section: where the property comes from: "closed form" (paper Sec. 4) or the
            paper's Sec. 2 property number ("2.1", "1.a", "eq. 1", "energy").
        kind: "max" (passes when value ≤ tol), "min" (value ≥ tol), "estimate"
            (a figure that passes when finite and consistent) or "skipped" (not computed
            for this robot; the note says why).
    """

    name: str
    value: float
    max_rel: float | None
    tol: float | None
    passed: bool
    unit: str = ""
    note: str = ""
    section: str = "closed form"
    kind: str = "max"


@dataclass
class CheckReport:
    """All rows of one ``ctc check`` run.

    Attributes:
        robot: the robot's name.
        samples: number of sampled states of the property checks.
        seed: the random seed used.
        rows: the checks, in order.
        closed_form_samples: number of sampled states of the closed-form rows, if any.
    """

    robot: str
    samples: int
    seed: int
    rows: list[CheckRow] = field(default_factory=list)
    closed_form_samples: int | None = None

    @property
    def passed(self) -> bool:
        """True when every row passed."""
        return all(r.passed for r in self.rows)

    def to_dict(self) -> dict[str, Any]:
        """The report as plain JSON-ready data."""
        return {
            "robot": self.robot,
            "samples": self.samples,
            "closed_form_samples": self.closed_form_samples,
            "seed": self.seed,
            "passed": self.passed,
            "checks": [asdict(r) for r in self.rows],
        }

    def to_json(self) -> str:
        """The report as indented JSON text."""
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        """The report as a readable fixed-width table."""
        head = f"{'sec.':<11} {'check':<44} {'value':>11} {'max rel':>11} {'bound':>10}  result  note"
        closed = "" if self.closed_form_samples is None else f"; closed form: {self.closed_form_samples}"
        title = f"ctc check: {self.robot}, {self.samples} sampled states{closed} (seed {self.seed})"
        lines = [title, head, "-" * len(head)]
        for r in self.rows:
            rel = "" if r.max_rel is None else f"{r.max_rel:.3e}"
            tol = "" if r.tol is None else ("≥ " if r.kind == "min" else "≤ ") + f"{r.tol:.0e}"
            result = "skip" if r.kind == "skipped" else "pass" if r.passed else "FAIL"
            value = "" if r.kind == "skipped" else f"{r.value:.3e}"
            lines.append(
                f"{r.section:<11} {r.name:<44} {value:>11} {rel:>11} {tol:>10}  {result:<6}  "
                f"{r.unit + ('; ' if r.unit and r.note else '') + r.note}"
            )
        lines.append(f"overall: {'PASS' if self.passed else 'FAIL'}")
        return "\n".join(lines)


@dataclass(frozen=True)
class StateSamples:
    """Sampled states for the cross-checks.

    Attributes:
        q: positions [rad], shape (N, nq).
        v: velocities [rad/s], shape (N, nv).
        a: accelerations [rad/s²], shape (N, nv).
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


def relative_error(got: np.ndarray, ref: np.ndarray, floor: float = 0.0) -> float:
    """Return max |got − ref| / max(max |ref|, floor): 0 where both are 0, inf where only the error is not.

    The floor keeps rounding noise of a quantity that is zero (C of a single joint, G
    about a vertical axis) from counting as a relative error of 1.
    """
    return error_ratio(float(np.max(np.abs(got - ref))), max(float(np.max(np.abs(ref))), floor))


def error_ratio(err: float, scale: float) -> float:
    """Return err / scale, with 0 / 0 = 0 and err / 0 = inf."""
    return err / scale if scale > 0 else (0.0 if err == 0 else np.inf)


def compare(name: str, got: np.ndarray, ref: np.ndarray, tol: float = DEFAULT_TOL, note: str = "") -> CheckRow:
    """A row comparing ``got`` with ``ref`` (same shapes): max absolute and relative error."""
    err = float(np.max(np.abs(got - ref)))
    passed = bool(np.isfinite(err) and err <= tol)
    return CheckRow(
        name=name, value=err, max_rel=relative_error(got, ref), tol=tol, passed=passed, unit="max abs", note=note
    )
