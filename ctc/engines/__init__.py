"""The closed-loop engines behind :func:`ctc.simulate`: one contract, two implementations.

- :mod:`ctc.engines.contract`: the input (:class:`~ctc.engines.contract.LoopInput`) and output
  (:class:`~ctc.engines.contract.LoopOutput`) of one closed-loop run, the tables of engine names,
  statuses and controller kinds;
- :mod:`ctc.engines.python_loop`: the reference loop in plain Python (any controller);
- :mod:`ctc.engines.kernel`: the compiled loop (``_kernel.cpp``), its batch API and the chunking driver.
"""
