"""``ctc simulate`` as a library: a run from its spec to its folder, and back.

- :mod:`ctc.runs.run`: :func:`~ctc.runs.run.build_run`, the :class:`~ctc.runs.run.Run` ready to simulate;
- :mod:`ctc.runs.summary`: the facts of ``summary.json`` and the printed table;
- :mod:`ctc.runs.saved`: :func:`~ctc.runs.saved.run` (``ctc.run``), writing a run folder
  (:func:`~ctc.runs.saved.write_run`, :func:`~ctc.runs.saved.simulate_to_folder`) and reading one
  (:func:`~ctc.runs.saved.load_run`);
- :mod:`ctc.runs.folder`: output folders staged and committed as a whole, the manifest;
- :mod:`ctc.runs.plots`: the figures (Figs. 2–5).

The spec itself is :mod:`ctc.spec`.
"""
