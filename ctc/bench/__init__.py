"""``ctc bench``: speed and memory, as ratios measured in one run.

- :mod:`ctc.bench.suite`: :func:`~ctc.bench.suite.run_benchmark` and its workloads;
- :mod:`ctc.bench.memory`: peak RSS of a workload in a child process;
- :mod:`ctc.bench.timing`: alternating rounds, wall and CPU time, medians;
- :mod:`ctc.bench.mujoco`: the same arm and loop in MuJoCo (MJCF from the ``pin.Model``);
- :mod:`ctc.bench.mujoco_c`: the tight and loose MuJoCo loops in C (``mujoco_loop.c``), called through ctypes;
- :mod:`ctc.bench.rollout`: ``mujoco.rollout`` with the C control callback against ``ctc.sweep``;
- :mod:`ctc.bench.chain`: generated dynamics against MuJoCo-C on a 30-joint chain;
- :mod:`ctc.bench.report`: the machine, the goals and the printed table.
"""
