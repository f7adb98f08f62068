"""``ctc simulate`` as a library: a run from its configuration to its folder, and back.

- :mod:`ctc.runs.config`: :class:`~ctc.runs.config.RunConfig`, the TOML file, values given over it;
- :mod:`ctc.runs.run`: :func:`~ctc.runs.run.build_run`, the :class:`~ctc.runs.run.Run` ready to simulate;
- :mod:`ctc.runs.summary`: the facts of ``summary.json`` and the printed table;
- :mod:`ctc.runs.saved`: writing a run folder (:func:`~ctc.runs.saved.write_run`,
  :func:`~ctc.runs.saved.simulate_to_folder`) and reading one (:func:`~ctc.runs.saved.load_run`);
- :mod:`ctc.runs.folder`: output folders staged and committed as a whole, the manifest;
- :mod:`ctc.runs.plots`: the figures (Figs. 2–5).
"""
