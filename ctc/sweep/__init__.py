"""Sweeps: many runs of one configuration over a grid, random or Latin-hypercube design of its settings.

A spec (:mod:`.spec`) names a base run config, overrides for every case, and axes by config key
(:mod:`.paths`, :mod:`.axes`); each case (:mod:`.cases`) has a stable id and its own seed. The
cases' inputs are built on shared models (:mod:`.loop_inputs`), run in chunks as kernel batches
(:mod:`.chunk`) on an executor (:mod:`.executors`: threads, processes, dask), and only their figures
are kept (:mod:`.metrics`, :mod:`.table`); a folder (:mod:`.folder`) makes a sweep resumable, with
its summary (:mod:`.summary`) and figures (:mod:`.figures`). :func:`sweep` (:mod:`.runner`) is the
entry, :class:`SweepResult` (:mod:`.result`) its result, :func:`replay` (:mod:`.replay`) runs one case
again with its full record.

pyarrow, dask and tqdm come with ``pip install 'ctc[sweep]'``; they are imported when used.

The package is callable: ``ctc.sweep(spec, out=None, executor="threads", ...)`` is :func:`sweep`, so
that ``ctc.sweep`` names both the function of the library's top level and this package (whose
modules stay importable as ``ctc.sweep.cases`` ...).
"""

from __future__ import annotations

import sys
import types
from typing import Any

from ctc.sweep.cases import Case, CaseSet
from ctc.sweep.replay import Replay, replay
from ctc.sweep.result import SweepResult
from ctc.sweep.runner import sweep
from ctc.sweep.spec import SweepSpec, load_spec, spec_from_dict


class _CallablePackage(types.ModuleType):
    """This package's type: calling it runs :func:`sweep`."""

    def __call__(self, *args: Any, **kwargs: Any) -> SweepResult:
        """``ctc.sweep(...)``: :func:`ctc.sweep.runner.sweep`."""
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage

__all__ = ["Case", "CaseSet", "Replay", "SweepResult", "SweepSpec", "load_spec", "replay", "spec_from_dict", "sweep"]
