"""Meshcat visualisation (the ``viz`` extra), imported only when used.

- :mod:`ctc.viz.viewer`: scenes, the offline HTML export, the live viewer, the notebook viewer;
- :mod:`ctc.viz.geometry`: the robot's visual geometry, tool paths and the camera;
- :mod:`ctc.viz.server`: a loopback-only meshcat server.
"""
