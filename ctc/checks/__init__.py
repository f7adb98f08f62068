"""``ctc check``: cross-checks of a robot's dynamics.

- :mod:`ctc.checks.suite`: :func:`~ctc.checks.suite.check_robot`, the entry point;
- :mod:`ctc.checks.report`: the report, its rows, sampled states and error measures;
- :mod:`ctc.checks.closed_form`: Pinocchio against the paper's closed form (two-link arm);
- :mod:`ctc.checks.properties`: the properties of Sec. 2, for any robot;
- :mod:`ctc.checks.dynamics`: the bundle of dynamics functions the checks evaluate;
- :mod:`ctc.checks.energy_balance`: the energy-balance run.
"""
