"""Dynamic parameter identification (eq. 1.a, τ = Y(q, q̇, q̈) Φ) and excitation motions.

One concept per module (the regressor Y itself, with its friction columns, is a core dynamics module,
:mod:`ctc.regressor`, which the adaptive controller uses too):

- :mod:`~ctc.identification.base_parameters`: the identifiable combinations Φ_b = K Φ, by name;
- :mod:`~ctc.identification.least_squares`: OLS / WLS, standard errors, intervals;
- :mod:`~ctc.identification.consistent`: the physically consistent fit (log-Cholesky);
- :mod:`~ctc.identification.data`: run folders, any CSV, arrays;
- :mod:`~ctc.identification.filtering`: the low-pass of logs without derivatives (cut-off,
  derivatives, parallel filtering of the regressor and torques, decimation, torque timing);
- :mod:`~ctc.identification.identify`: :func:`identify` → :class:`Identification`;
- :mod:`~ctc.identification.payload`: a payload's mass and centre of mass;
- :mod:`~ctc.identification.urdf_export`: the identified URDF;
- :mod:`~ctc.identification.output`, :mod:`~ctc.identification.figures`: what ``ctc identify`` (and
  ``ctc identify --payload``) writes;
- :mod:`~ctc.identification.excitation`: Fourier excitation optimised for cond(W).

The entry functions are ``ctc.identify`` (:func:`ctc.identification.identify.identify`) and
``ctc.excitation`` (:func:`ctc.identification.excitation.excitation`); they are not re-exported
here, where their names are the modules'. scipy (the ``identify`` extra) is imported only when a
function needs it.
"""

from ctc.identification.base_parameters import BaseParameters, base_parameters
from ctc.identification.consistent import ConsistentFit
from ctc.identification.data import IdentificationData, read_data
from ctc.identification.excitation import Excitation
from ctc.identification.identify import Identification, Validation
from ctc.identification.least_squares import LeastSquaresFit
from ctc.identification.output import (
    excitation_summary_text,
    excite_to_folder,
    identify_to_folder,
    payload_summary_text,
    payload_to_folder,
    summary_text,
    write_excitation,
    write_identification,
)
from ctc.identification.payload import PayloadEstimate, identify_payload

__all__ = [
    "BaseParameters",
    "ConsistentFit",
    "Excitation",
    "Identification",
    "IdentificationData",
    "LeastSquaresFit",
    "PayloadEstimate",
    "Validation",
    "base_parameters",
    "excitation_summary_text",
    "excite_to_folder",
    "identify_payload",
    "identify_to_folder",
    "payload_summary_text",
    "payload_to_folder",
    "read_data",
    "summary_text",
    "write_excitation",
    "write_identification",
]
