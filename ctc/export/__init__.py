r"""The control law as a C library: ``ctc export`` writes it, a replay proves it equal to ctc's own.

An export folder holds ``ctc_law.h`` (the ABI: ``ctc_law_state_size``, ``ctc_law_init``,
``ctc_law_step``, ``ctc_law_torque``), ``ctc_law.c`` (C99, libm only, no allocation, no global
mutable state), ``CMakeLists.txt`` and ``README.md`` (the law, units, joint order, provenance)::

    law = law_of_run(build_run(RunSpec.load("run.toml")))   # or law_of_controller(controller, period=0.001)
    write_export(law, "law/")
    compiled = compile_export("law/")                        # gcc -std=c99 -Wall -Wextra -Werror -pedantic
    check = check_run("results/")                            # the record replayed through ctc_law_step

A task-space law (kind "task_space") adds ``ctc_law_task_torque`` and ``ctc_law_task_step``, which take the
frame's target x_des (24 doubles: :func:`x_des_vector`); its ``ctc_law_torque`` / ``ctc_law_step`` return
``CTC_LAW_ERROR_NEEDS_TARGET``.

- :mod:`.law`: :class:`ExportedLaw`, what the C computes (the controller's law, its period, the
  sensor-side velocity estimate, the delay), and the provenance of its model;
- :mod:`.c_code`: the C (the controller model's RNEA from :mod:`ctc.engines.dynamics_writer`);
- :mod:`.c_regressor`: the adaptive law's regressor products in C;
- :mod:`.c_task`: the task-space law in C (the frame's kinematics, Pinocchio's log3, the damped solve);
- :mod:`.readme`: README.md and CMakeLists.txt;
- :mod:`.build`: writing, compiling with the strict flags, calling through ctypes;
- :mod:`.replay`: ``ctc export --check``.
"""

from __future__ import annotations

from ctc.export.build import EXPORT_FILES, STRICT_FLAGS, CompiledLaw, LawStepError, compile_export, write_export
from ctc.export.c_task import x_des_vector
from ctc.export.law import EXPORTED_KINDS, ExportedLaw, ExportedTask, Provenance, law_of_controller, law_of_run
from ctc.export.replay import ReplayCheck, check_run, replay_record, task_at_steps

__all__ = [
    "EXPORTED_KINDS",
    "EXPORT_FILES",
    "STRICT_FLAGS",
    "CompiledLaw",
    "ExportedLaw",
    "ExportedTask",
    "LawStepError",
    "Provenance",
    "ReplayCheck",
    "check_run",
    "compile_export",
    "law_of_controller",
    "law_of_run",
    "replay_record",
    "task_at_steps",
    "write_export",
    "x_des_vector",
]
