"""Generated dynamics: a model's RNEA and forward dynamics as straight-line C, compiled once per model.

Engine ``"generated"`` of :func:`ctc.simulation.simulate` runs the compiled kernel's loop on these
functions in place of Pinocchio's: the plant's forward dynamics, and the controller model's RNEA for
the laws that call it (ctc, feedforward, pd_gravity; pd calls none). The adaptive law's regressor
(:func:`pinocchio.computeJointTorqueRegressor`) stays Pinocchio's: with an adaptive controller only the
plant's forward dynamics are generated.

- :mod:`ctc.engines.dynamics_writer.writer`: the C writer (:func:`c_source`), the joints it writes
  (:func:`unsupported_joint`).
- :mod:`ctc.engines.dynamics_writer.library`: compiling and the cache (:func:`compiled`, :func:`model_key`).
"""

from __future__ import annotations

from ctc.engines.dynamics_writer.library import GeneratedDynamics, cache_folder, compiled, model_key
from ctc.engines.dynamics_writer.writer import c_source, unsupported_joint

__all__ = ["GeneratedDynamics", "c_source", "cache_folder", "compiled", "model_key", "unsupported_joint"]
