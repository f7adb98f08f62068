"""Closed-form dynamics from the URDF with sympy (``ctc derive``; needs the ``symbolic`` extra).

- :mod:`ctc.symbolic.derive`: the entry point, :func:`~ctc.symbolic.derive.derive` -> ``Derivation``;
- :mod:`ctc.symbolic.trigpoly`: the canonical form everything is computed in;
- :mod:`ctc.symbolic.kinematics`: the URDF's tree, exact, and the motion of each body frame;
- :mod:`ctc.symbolic.dynamics`: energies, M, Christoffel C, G, τ and the regressor Y;
- :mod:`ctc.symbolic.base_parameters`: the grouping of the standard parameters;
- :mod:`ctc.symbolic.model`: the result (symbols, exact form, sympy matrices), without the outputs;
- :mod:`ctc.symbolic.paper`: the paper's arm in Table 1's symbols, and its Sec. 4 equations;
- :mod:`ctc.symbolic.expressions`: sympy expressions in the shape of the paper's;
- :mod:`ctc.symbolic.render`, :mod:`ctc.symbolic.codegen`: Markdown/LaTeX, Python/C;
- :mod:`ctc.symbolic.deadline`: the time limit;
- :mod:`ctc.symbolic.check`: the ``ctc check --symbolic`` rows.
"""
