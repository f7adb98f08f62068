"""The run spec: one typed, sectioned description of a run, shared by Python objects, TOML, the CLI and sweeps.

- :mod:`ctc.spec.run_spec`: :class:`~ctc.spec.run_spec.RunSpec` and its ``[simulation]`` section; the other
  sections live with their concepts (:class:`ctc.robot.RobotSpec`, :class:`ctc.controller.spec.ControllerSpec`,
  :class:`ctc.plant.plant.PlantSpec`, :class:`ctc.plant.sensor.Sensor`, a :class:`ctc.trajectories.Trajectory`);
- :mod:`ctc.spec.schema`: TOML values to typed fields and back, by the fields' annotations;
- :mod:`ctc.spec.paths`: dotted paths over the fields (``plant.payload.mass``), the one way to name a setting;
- :mod:`ctc.spec.describe`: objects built in Python to a spec (:meth:`RunSpec.from_objects`).
"""
