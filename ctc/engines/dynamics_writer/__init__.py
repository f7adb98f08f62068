"""Generated dynamics: a model's RNEA and forward dynamics as straight-line C, compiled once per model.

Engine ``"generated"`` of :func:`ctc.simulation.simulate` runs the compiled kernel's loop on these
functions in place of Pinocchio's: the plant's forward dynamics, and the controller model's RNEA for
the laws that call it (ctc, feedforward, pd_gravity; pd calls none). The adaptive law's regressor
(:func:`pinocchio.computeJointTorqueRegressor`) stays Pinocchio's: with an adaptive controller only the
plant's forward dynamics are generated.

- :mod:`ctc.engines.dynamics_writer.writer`: the C file (:func:`c_source`), the joints it writes
  (:func:`unsupported_joint`), the numbers it refuses (:func:`non_finite`); what it writes with:
  :mod:`~ctc.engines.dynamics_writer.algebra` (scalars folded at generation time),
  :mod:`~ctc.engines.dynamics_writer.joints` (placements from q), :mod:`~ctc.engines.dynamics_writer.rnea`
  (``ctc_rnea``) and :mod:`~ctc.engines.dynamics_writer.aba` (``ctc_forward``: the articulated-body algorithm);
  :mod:`~ctc.engines.dynamics_writer.lanes` (``ctc_forward_lanes``: :data:`LANES` cases a call, each bit for bit
  ``ctc_forward``'s, in files of at most :data:`~ctc.engines.dynamics_writer.writer.LANES_MAX_LINES` lines).
- :mod:`ctc.engines.dynamics_writer.operations`: the floating-point operations of one call (:func:`operation_count`).
- :mod:`ctc.engines.dynamics_writer.choice`: engine "auto"'s rule, a build only where the run repays it.
- :mod:`ctc.engines.dynamics_writer.library`: compiling, its bounds, and loading (:func:`compiled`, :func:`model_key`,
  :func:`repaid`).
- :mod:`ctc.engines.dynamics_writer.trust`: what may be loaded (private folders, the user's own files,
  integrity records, whole ELF libraries).
- :mod:`ctc.engines.dynamics_writer.cache`: the cache on disk: its entries, size cap and eviction, ``ctc cache``.
"""

from __future__ import annotations

from ctc.engines.dynamics_writer.cache import cache_folder
from ctc.engines.dynamics_writer.choice import BuildChoice, build_choice
from ctc.engines.dynamics_writer.lanes import LANES
from ctc.engines.dynamics_writer.library import GeneratedDynamics, compiled, model_key, repaid
from ctc.engines.dynamics_writer.operations import operation_count
from ctc.engines.dynamics_writer.writer import c_source, non_finite, trig_coordinates, unsupported_joint

__all__ = [
    "LANES",
    "BuildChoice",
    "GeneratedDynamics",
    "build_choice",
    "c_source",
    "cache_folder",
    "compiled",
    "model_key",
    "non_finite",
    "operation_count",
    "repaid",
    "trig_coordinates",
    "unsupported_joint",
]
