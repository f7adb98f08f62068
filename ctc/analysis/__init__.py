"""The sampled, delayed computed-torque loop, exactly: stability, margins, region, design and plots.

- :mod:`.loop`: one joint's error loop as a linear discrete-time system (:class:`~.loop.JointLoop`), and all
  joints coupled by gravity (:class:`~.loop.CoupledLoop`);
- :mod:`.linearise`: a run's loop, linearised at its desired start (the pre-run warning of ``ctc simulate``);
- :mod:`.response`: its step-response specs (overshoot, rise, settling) as the simulator starts it;
- :mod:`.margins`: its loop gain, gain/phase/delay margins and bandwidth (python-control);
- :mod:`.region`: the stability region in the (K_p, K_d) plane and the K_p limit;
- :mod:`.design`: gains meeting overshoot and settling specs on the sampled loop;
- :mod:`.report`: all of it for a run (``ctc analyze``), with what the linear analysis leaves out;
- :mod:`.plots`: Bode, Nyquist and region figures (matplotlib, python-control).

Only :mod:`.loop` and :mod:`.linearise` are needed for a stability verdict (numpy, scipy, Pinocchio);
python-control is imported when a margin or a figure is asked for (``pip install 'ctc[analysis]'``).
"""
