"""Sweeps: many runs of one configuration over a grid, random or Latin-hypercube design of its settings.

A spec (:mod:`.spec`) names a base run config, overrides for every case, and axes by config key
(:mod:`.paths`, :mod:`.axes`); each case (:mod:`.cases`) has a stable id and its own seed. The
cases' inputs are built on shared models (:mod:`.loop_inputs`), run in chunks as kernel batches
(:mod:`.chunk`) on an executor (:mod:`.executors`: threads, processes, dask), and only their figures
are kept (:mod:`.metrics`, :mod:`.table`); a folder (:mod:`.folder`) makes a sweep resumable, with
its summary (:mod:`.summary`) and figures (:mod:`.figures`); its memory is estimated before it starts
(:mod:`.memory`). :func:`sweep` (:mod:`.runner`) is the entry, :class:`SweepResult` (:mod:`.result`)
its result, :func:`replay` (:mod:`.replay`) runs one case again with its full record.

pyarrow, dask and tqdm come with ``pip install 'ctc[sweep]'``; they are imported when used.

The library's top level names the function: ``ctc.sweep(spec, out=None, executor="threads", ...)`` is
:func:`ctc.sweeps.runner.sweep`.
"""

from __future__ import annotations

from ctc.sweeps.cases import Case, CaseSet
from ctc.sweeps.replay import Replay, replay
from ctc.sweeps.result import SweepResult
from ctc.sweeps.runner import sweep
from ctc.sweeps.spec import SweepSpec, load_spec, spec_from_dict

__all__ = ["Case", "CaseSet", "Replay", "SweepResult", "SweepSpec", "load_spec", "replay", "spec_from_dict", "sweep"]
