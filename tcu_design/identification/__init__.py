"""Identification of the hydraulic actuator from excitation data (paper Sec. 3; DESIGN.md Sec. 3).

Offline numerics (scipy; the real-time side is :mod:`tcu_emulator.actuator_model`), one module a step:

* :mod:`.excitation` - :func:`multisine` (sines on the DFT grid inside a band), :func:`staircase`.
* :mod:`.data` - :func:`read_identification_csv`, offline data (``t_s, duty_pct, pressure_bar``).
* :mod:`.structures` - :class:`ArxModel` (paper Eq. 2), :class:`HammersteinModel` (paper Eq. 3); the
  units and polynomial conventions of every module here.
* :mod:`.fits` - :func:`fit_arx` (least squares with input offset), :func:`fit_hammerstein`,
  :func:`fit_hammerstein_static` (Steiglitz-McBride iterations).
* :mod:`.selection` - :func:`select_hammerstein` (degree by validation), :func:`select_play` (the same
  with a play operator, duty hysteresis, in front; width by validation).
* :mod:`.reduction` - :func:`reduce_arx`: balanced truncation to order 2 with band-limited Gramians.
* :mod:`.conversion` - :func:`tustin_d2c` / :func:`tustin_c2d`, bilinear transform both ways.
* :mod:`.responses` - prediction, simulation, frequency response, static gain.
* :mod:`.pipeline` - :func:`identify`, everything at once; :func:`metrics_on`, its figures on other data
  (the truth behind a sensor's reading); :func:`write_model_yaml`, the model file the TCU loads.

The names below are re-exported so that ``from tcu_design import identification as idf; idf.multisine(...)``
reaches every step.
"""

from tcu_design.identification.conversion import continuous_second_order, split_feedthrough, tustin_c2d, tustin_d2c
from tcu_design.identification.data import min_csv_samples, read_identification_csv
from tcu_design.identification.excitation import multisine, multisine_bins, staircase, staircase_levels, staircase_means
from tcu_design.identification.fits import (
    fit_arx,
    fit_hammerstein,
    fit_hammerstein_static,
    fit_static_nonlinearity,
    static_cv_rms,
)
from tcu_design.identification.pipeline import (
    IdentificationResult,
    actuator_from_result,
    identify,
    metrics_on,
    result_to_dict,
    steady_state_comparison,
    write_model_yaml,
    write_scheduled_model_yaml,
)
from tcu_design.identification.reduction import (
    ReducedModel,
    balanced_truncation,
    band_limited_gramians,
    discrete_gramians,
    hankel_singular_values,
    reduce_arx,
    second_order_characteristics,
    ss_from_tf,
)
from tcu_design.identification.responses import (
    frequency_response,
    max_relative_response_error,
    one_step_prediction,
    prediction_mse,
    simulate,
    simulation_mse,
    static_gain,
    static_prediction,
)
from tcu_design.identification.selection import select_hammerstein, select_play
from tcu_design.identification.structures import ArxModel, HammersteinModel

__all__ = [
    "ArxModel",
    "HammersteinModel",
    "ReducedModel",
    "IdentificationResult",
    "multisine",
    "multisine_bins",
    "read_identification_csv",
    "min_csv_samples",
    "fit_arx",
    "fit_hammerstein",
    "select_hammerstein",
    "select_play",
    "fit_static_nonlinearity",
    "fit_hammerstein_static",
    "static_cv_rms",
    "staircase",
    "staircase_levels",
    "staircase_means",
    "one_step_prediction",
    "prediction_mse",
    "simulate",
    "simulation_mse",
    "ss_from_tf",
    "discrete_gramians",
    "band_limited_gramians",
    "hankel_singular_values",
    "balanced_truncation",
    "reduce_arx",
    "second_order_characteristics",
    "tustin_d2c",
    "tustin_c2d",
    "split_feedthrough",
    "continuous_second_order",
    "frequency_response",
    "max_relative_response_error",
    "static_gain",
    "static_prediction",
    "steady_state_comparison",
    "identify",
    "metrics_on",
    "result_to_dict",
    "write_model_yaml",
    "write_scheduled_model_yaml",
    "actuator_from_result",
]
