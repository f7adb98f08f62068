"""The paper's two-link arm (Sec. 4).

- :mod:`ctc.two_link.params`: Table 1 as data;
- :mod:`ctc.two_link.closed_form`: the paper's M, C, G and inverse dynamics (errata applied);
- :mod:`ctc.two_link.urdf`: the generator of ``robots/two_link.urdf`` (needs the ``urdf`` extra: yourdfpy).
"""
