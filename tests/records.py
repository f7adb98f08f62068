"""Comparing two records field by field (the engines' agreement tests: tests/plant, tests/controller, tests/engines)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: The record's arrays the engines must agree on (phi: the adaptive law's estimates; None elsewhere).
RECORD = ("q", "v", "tau", "e", "e_dot", "a", "tau_cmd", "q_meas", "v_meas", "phi")


def assert_same_record(a, b, tol: float = 1e-12, fields: Sequence[str] = RECORD) -> None:
    """Two records agree field by field within ``tol`` relative to each field's scale (max(1, max |x|))."""
    assert len(a.t) == len(b.t)
    for name in fields:
        x, y = getattr(a, name, None), getattr(b, name, None)
        assert (x is None) == (y is None), name
        if x is not None:
            scale = max(1.0, float(np.max(np.abs(x))))
            assert float(np.max(np.abs(x - y))) <= tol * scale, name
