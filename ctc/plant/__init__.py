r"""The true robot of eq. (1): what the simulator integrates, apart from what the controller believes.

.. math::

    M(q)\,\ddot q + C(q, \dot q)\,\dot q + F(\dot q) + G(q) + \tau_d = \tau \qquad (1)

- :mod:`ctc.plant.friction`: F(q̇) = F_v q̇ + F_c tanh(q̇/ε) (2.4), from the URDF or given;
- :mod:`ctc.plant.disturbance`: τ_d(t) (2.6): constant, step, sine, filtered noise, on the step grid;
- :mod:`ctc.plant.payload`: rigid bodies added to links (the model is copied, never written over);
- :mod:`ctc.plant.perturb`: seeded, physically consistent perturbations of every link's inertia;
- :mod:`ctc.plant.sensor`: what the controller measures: noise, encoder quantisation, velocity estimate.
"""
