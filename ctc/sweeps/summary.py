"""``summary.json`` of a sweep: counts by status, quantiles of the figures, the best case by a stated criterion."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.sweeps.metrics import CASE_STATUSES
from ctc.sweeps.spec import SweepSpec

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["CRITERION_TEXT", "QUANTILES", "best_case", "completed_mask", "criterion_values", "sweep_summary"]

#: The quantiles reported of each figure.
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
#: What each criterion of the best case means (the smallest among the completed cases).
CRITERION_TEXT = {
    "peak_abs_error": "the completed case with the smallest max |e| over joints and time [rad]",
    "peak_rms_error": "the completed case with the smallest RMS e of its worst joint [rad]",
    "peak_abs_torque": "the completed case with the smallest max |tau| over joints and time [N m]",
}


def criterion_values(table: pa.Table, criterion: str) -> np.ndarray:
    """Per row, the criterion's value (NaN for rows without figures), computed on the table's buffers."""
    if criterion == "peak_abs_error":
        column = table.column("peak_abs_error").combine_chunks()
        return column.to_numpy(zero_copy_only=False).astype(float)  # nulls become NaN
    name = {"peak_rms_error": "rms_error", "peak_abs_torque": "max_abs_torque"}[criterion]
    lists = table.column(name).combine_chunks()
    out = np.full(len(lists), np.nan)
    offsets = lists.offsets.to_numpy()
    values = lists.values.to_numpy(zero_copy_only=False)
    filled = np.flatnonzero((offsets[1:] > offsets[:-1]) & ~lists.is_null().to_numpy(zero_copy_only=False))
    if filled.size:
        starts, lengths = offsets[:-1][filled], (offsets[1:] - offsets[:-1])[filled]
        firsts = np.concatenate([[0], np.cumsum(lengths)[:-1]])  # each row's first value in the compact array
        compact = values[np.repeat(starts - firsts, lengths) + np.arange(lengths.sum())]
        out[filled] = np.maximum.reduceat(compact, firsts)
    return out


def completed_mask(table: pa.Table) -> np.ndarray:
    """Per row, True for a completed case."""
    import pyarrow.compute as pc

    return pc.equal(table.column("status"), "completed").combine_chunks().to_numpy(zero_copy_only=False)


def best_case(table: pa.Table, spec: SweepSpec) -> dict[str, Any] | None:
    """The best completed case by the spec's criterion (lowest index among ties), or None when none completed."""
    values = criterion_values(table, spec.best)
    completed = completed_mask(table)
    values = np.where(completed & np.isfinite(values), values, np.inf)
    if not values.size or not np.isfinite(values.min()):
        return None
    row = table.slice(int(np.argmin(values)), 1).to_pylist()[0]
    return {"criterion": spec.best, "value": float(values.min()), **row}


def _quantiles(values: np.ndarray) -> dict[str, float] | None:
    values = values[np.isfinite(values)]
    if not values.size:
        return None
    return {f"{q:g}": float(v) for q, v in zip(QUANTILES, np.quantile(values, QUANTILES), strict=True)}


def sweep_summary(table: pa.Table, spec: SweepSpec, **facts: Any) -> dict[str, Any]:
    """The content of ``summary.json``.

    Args:
        table: the results (every case).
        spec: the sweep's spec.
        **facts: more facts to record (the executor, the wall and CPU time of this run).

    Returns:
        ``cases``, ``counts`` by status, ``quantiles`` of peak |e| [rad], of the worst joint's RMS e [rad]
        and of peak |tau| [N m] over the completed cases, ``best`` (its row) with ``criterion`` stated,
        the axes, and the facts given.
    """
    import pyarrow.compute as pc

    completed = completed_mask(table)
    quantiles = {c: _quantiles(criterion_values(table, c)[completed]) for c in CRITERION_TEXT}
    counts = {s: int(pc.sum(pc.equal(table.column("status"), s)).as_py() or 0) for s in CASE_STATUSES}
    return {
        "cases": table.num_rows,
        "counts": counts,
        "design": spec.design,
        "axes": spec.keys,
        "quantiles": quantiles,
        "criterion": {"name": spec.best, "meaning": CRITERION_TEXT[spec.best]},
        "best": best_case(table, spec),
        **facts,
    }
