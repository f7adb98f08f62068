"""Meshcat visualisation (the ``viz`` extra), imported only when used.

- :mod:`ctc.viz.viewer`: scenes, the offline HTML export, the live viewer, the notebook viewer;
- :mod:`ctc.viz.record`: the record shown (t, q, q_des checked at the viewer's entry) and its frames;
- :mod:`ctc.viz.geometry`: what is drawn of the robot (``--geometry``: visual, collision, or the skeleton);
- :mod:`ctc.viz.skeleton`: the kinematic skeleton of a robot without geometry to show;
- :mod:`ctc.viz.camera`: the end-effector path and a camera that frames the motion;
- :mod:`ctc.viz.server`: where scenes go, in memory or to a loopback-only meshcat server;
- :mod:`ctc.viz.bridge`: the program of that server's process (run as a script, not imported).
"""
