"""``ctc bench``: speed and memory, as ratios measured in one run.

- :mod:`ctc.bench.suite`: :func:`~ctc.bench.suite.run_benchmark` and its workloads;
- :mod:`ctc.bench.memory`: peak RSS of a workload in a child process;
- :mod:`ctc.bench.mujoco`: the same arm and loop in MuJoCo;
- :mod:`ctc.bench.report`: the machine, the goals and the printed table.
"""
