"""The identified hydraulic-actuator model as the TCU loads and runs it (paper Sec. 3).

This module runs inside the real-time TCU process: it imports numpy, math and yaml only (no scipy,
never ``plant_sim``). The model file is written by :func:`tcu_design.identification.write_model_yaml`.

Conventions (also written into the file under ``conventions``):

* Discrete polynomials are coefficient lists in powers of the delay ``q^-1`` starting at ``q^0``:
  ``a = [1, a1, ..., a_na]`` is ``A(q) = 1 + a1 q^-1 + ... + a_na q^-na`` and ``b = [b0, b1, ..., b_nb]``
  is ``B(q) = b0 + b1 q^-1 + ...``. ``b0 = 0`` for the ARX structure of paper Eq. 2 (one-sample delay).
  The lists are ready for ``scipy.signal.lfilter(b, a, v)``.
* Input of the linear part: ``v = phi(u) (u - u_off)`` with ``u`` the PWM duty in %, ``u_off`` the
  input offset in % (about 60 %: 0 bar differential pressure) and ``phi`` the Hammerstein gain
  polynomial (paper Eq. 3); ``phi = 1`` for the linear ARX and reduced models (paper Eq. 2).
  The Hammerstein model may put a play (backlash) operator of half-width
  ``hammerstein.play_halfwidth_pct`` in front (:class:`DutyPlay`): ``u`` is then the played duty, which
  models the valve's duty hysteresis (absent or 0: no play, the paper's Eq. 3).
  ``v`` has the unit of duty (%), the output ``P`` is the differential clutch pressure in bar
  (positive engages the clutch).
* ``hammerstein.poly``: coefficients of ``phi`` in powers of ``duty_pct``, highest power first
  (``numpy.polyval`` order). ``phi`` is evaluated with the duty clipped to
  ``hammerstein.duty_range_pct`` (the range the fit saw), so a polynomial never extrapolates.
* ``continuous``: the Tustin (bilinear, ``T = sample_time_s``) transform of the 2nd-order discrete model,
  split as ``G(s) = (b1 s + b2) / (s^2 + a1 s + a2) + d``: ``num = [b1, b2]``, ``den = [1, a1, a2]``,
  ``feedthrough = d``; bar per % of ``v``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tcu_emulator.predictor_bank import BankPredictor, ModelPoint, PredictorBank

__all__ = [
    "CONVENTIONS",
    "IdentifiedActuator",
    "DutyPlay",
    "Predictor",
    "actuator_from_dict",
    "play_array",
    "load_actuator_model",
]

MODEL_KINDS = ("hammerstein", "reduced", "arx")

CONVENTIONS = {
    "polynomials": "coefficients of q^0, q^-1, ... (a[0] = 1; b[0] is the direct feedthrough, 0 for Eq. 2)",
    "input": "v = phi(duty_pct) * (duty_pct - u_offset_pct); phi = 1 for arx and reduced; P in bar",
    "hammerstein_poly": "phi coefficients in powers of duty_pct, highest first (numpy.polyval); "
    "duty clipped to duty_range_pct before evaluating phi",
    "continuous": "Tustin: G(s) = (num[0] s + num[1]) / (den[0] s^2 + den[1] s + den[2]) + feedthrough",
    "hammerstein_play": "play_halfwidth_pct h: the duty first passes a play operator, "
    "u_p(k) = min(max(u_p(k-1), u(k) - h), u(k) + h), u_p(0) = u(0); 0 or absent: none",
}


class DutyPlay:
    """Play (backlash) operator on the PWM duty, %: the elementary hysteresis operator.

    The output stays put until the input has moved ``halfwidth_pct`` away from it, then follows at that
    distance: ``u_p(k) = min(max(u_p(k-1), u(k) - h), u(k) + h)``. In front of the Hammerstein model it
    reproduces the duty hysteresis of the solenoid valve (spool friction): rising duty sees
    ``u - h``, falling duty ``u + h``, a band ``2 h`` wide. ``h = 0`` is the identity. Written here
    because neither numpy nor scipy has one; plain floats, real-time safe.
    """

    __slots__ = ("halfwidth_pct", "value_pct")

    def __init__(self, halfwidth_pct: float, initial_pct: float = 60.0) -> None:
        if not (halfwidth_pct >= 0.0 and math.isfinite(halfwidth_pct)):
            raise ValueError(f"DutyPlay: halfwidth_pct must be finite and >= 0, got {halfwidth_pct!r}")
        self.halfwidth_pct = float(halfwidth_pct)
        self.value_pct = float(initial_pct)

    def reset(self, duty_pct: float) -> None:
        """Start at ``duty_pct`` (the output equals the input: the centre of the band)."""
        self.value_pct = float(duty_pct)

    def step(self, duty_pct: float) -> float:
        """Apply this sample's duty in %; returns the played duty in %."""
        h = self.halfwidth_pct
        z = self.value_pct
        if z < duty_pct - h:
            z = duty_pct - h
        elif z > duty_pct + h:
            z = duty_pct + h
        self.value_pct = z
        return z


def play_array(duty_pct: Any, halfwidth_pct: float) -> np.ndarray:
    """:class:`DutyPlay` over a whole duty sequence (started at its first sample), for offline use."""
    u = np.asarray(duty_pct, dtype=float).ravel()
    if halfwidth_pct == 0.0 or u.size == 0:
        return u.copy()
    play = DutyPlay(halfwidth_pct, float(u[0]))
    return np.fromiter((play.step(x) for x in u.tolist()), dtype=float, count=u.size)


@dataclass(frozen=True)
class IdentifiedActuator:
    """Identified actuator models, immutable, plain floats in tuples.

    Attributes (units: duty in %, pressure in bar, time in s):
        sample_time_s: sample time of the discrete models (the data's dt; 0.01 s at 100 Hz).
        u_offset_pct: input offset ``u_off`` (duty giving 0 bar).
        arx_a, arx_b: ARX(na, nb) polynomials (paper Eq. 2), see module conventions.
        reduced_a, reduced_b: 2nd-order reduced model of the ARX (3 coefficients each).
        reduced_natural_frequency_hz, reduced_damping: of the reduced model's poles.
        reduced_continuous: ``(b1, b2, a1, a2, d)`` of the reduced model's Tustin transform.
        hammerstein_poly: ``phi`` coefficients in duty, highest power first.
        hammerstein_duty_range_pct: ``(lo, hi)`` duty clip range for evaluating ``phi``.
        hammerstein_a, hammerstein_b: 2nd-order linear part of the Hammerstein model (paper Eq. 3).
        hammerstein_continuous: ``(b1, b2, a1, a2, d)`` of its Tustin transform.
        hammerstein_play_halfwidth_pct: half-width of the play operator in front of ``phi`` (%, 0: none).
        hankel_singular_values: of the full-order ARX (discrete, standard Gramians; NaN if unstable).
        metrics: ``{"fit": {...}, "validation": {...}}`` as read from the file (informational).
        source: where the model came from (file path or ``"<memory>"``).
    """

    sample_time_s: float
    u_offset_pct: float
    arx_a: tuple[float, ...]
    arx_b: tuple[float, ...]
    reduced_a: tuple[float, ...]
    reduced_b: tuple[float, ...]
    reduced_natural_frequency_hz: float
    reduced_damping: float
    reduced_continuous: tuple[float, float, float, float, float]
    hammerstein_poly: tuple[float, ...]
    hammerstein_duty_range_pct: tuple[float, float]
    hammerstein_a: tuple[float, ...]
    hammerstein_b: tuple[float, ...]
    hammerstein_continuous: tuple[float, float, float, float, float]
    hankel_singular_values: tuple[float, ...] = ()
    hammerstein_play_halfwidth_pct: float = 0.0
    metrics: Mapping[str, Any] | None = None
    source: str = "<memory>"

    # -- nonlinearity ---------------------------------------------------------------------------
    def phi(self, duty_pct: float) -> float:
        """Hammerstein gain ``phi(duty)`` (dimensionless), duty clipped to the fitted range."""
        lo, hi = self.hammerstein_duty_range_pct
        u = lo if duty_pct < lo else (hi if duty_pct > hi else duty_pct)
        acc = 0.0
        for c in self.hammerstein_poly:
            acc = acc * u + c
        return acc

    def play_halfwidth_pct(self, model: str = "hammerstein") -> float:
        """Half-width of the duty play operator the model runs with (%; 0 unless Hammerstein with play)."""
        return self.hammerstein_play_halfwidth_pct if model == "hammerstein" else 0.0

    def nonlinearity(self, duty_pct: float, model: str = "hammerstein") -> float:
        """Static input ``v`` of the linear part, in %: ``phi(u) (u - u_off)``; ``phi = 1`` unless Hammerstein.

        ``duty_pct`` is the (played) duty: the play operator holds state and is not applied here.
        """
        if model == "hammerstein":
            return self.phi(duty_pct) * (duty_pct - self.u_offset_pct)
        if model in ("reduced", "arx"):
            return duty_pct - self.u_offset_pct
        raise ValueError(f"unknown model {model!r}; expected one of {MODEL_KINDS}")

    def nonlinearity_array(self, duty_pct: np.ndarray, model: str = "hammerstein") -> np.ndarray:
        """Vectorised :meth:`nonlinearity` for offline use."""
        u = np.asarray(duty_pct, dtype=float)
        if model == "hammerstein":
            lo, hi = self.hammerstein_duty_range_pct
            return np.polyval(self.hammerstein_poly, np.clip(u, lo, hi)) * (u - self.u_offset_pct)
        if model in ("reduced", "arx"):
            return u - self.u_offset_pct
        raise ValueError(f"unknown model {model!r}; expected one of {MODEL_KINDS}")

    # -- model access ---------------------------------------------------------------------------
    def discrete(self, model: str = "hammerstein") -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(b, a)`` of the discrete linear part (lfilter-ready, input ``v``)."""
        if model == "hammerstein":
            return self.hammerstein_b, self.hammerstein_a
        if model == "reduced":
            return self.reduced_b, self.reduced_a
        if model == "arx":
            return self.arx_b, self.arx_a
        raise ValueError(f"unknown model {model!r}; expected one of {MODEL_KINDS}")

    def continuous(self, model: str = "hammerstein") -> tuple[float, float, float, float, float]:
        """``(b1, b2, a1, a2, d)`` with ``G(s) = (b1 s + b2)/(s^2 + a1 s + a2) + d`` (bar per % of v).

        For the observer design (DESIGN.md Sec. 4): the strictly proper part goes into the observer
        canonical form, ``d`` is the direct feedthrough (``P_c = x2 + d v``).
        """
        if model == "hammerstein":
            return self.hammerstein_continuous
        if model == "reduced":
            return self.reduced_continuous
        raise ValueError(f"continuous(): unknown model {model!r}; expected 'hammerstein' or 'reduced'")

    def static_pressure_bar(self, duty_pct: float, model: str = "hammerstein") -> float:
        """Steady-state pressure in bar the model predicts for a constant duty."""
        b, a = self.discrete(model)
        return math.fsum(b) / math.fsum(a) * self.nonlinearity(duty_pct, model)


class Predictor(BankPredictor):
    """Pure predictor: the identified discrete model run open loop at the model's sample time.

    ``step(duty_pct)`` applies the duty of this cycle and returns the predicted pressure in bar of
    this cycle (with ``b0 = 0`` it depends on past duties only). The duty passes the model's play
    operator first (if it has one); ``input_v`` is the linear part's input of the last step (%), which
    the TCU's observers take so that every estimator sees the same played input. Transposed direct form
    II, a bank of one model (``predictor_bank.PredictorBank``, its arithmetic a numba kernel: nothing is
    allocated per step). Identical, sample for sample, to ``scipy.signal.lfilter(b, a, v)``.
    """

    __slots__ = ()

    def __init__(self, model: IdentifiedActuator, which: str = "hammerstein") -> None:
        super().__init__(PredictorBank([model_point(model, which)]), model.sample_time_s)
        self.reset()


def model_point(model: IdentifiedActuator, which: str = "hammerstein") -> ModelPoint:
    """Model ``which`` of ``model`` as a predictor bank runs it (its polynomials, gain, clip range and play)."""
    b, a = model.discrete(which)
    poly = tuple(model.hammerstein_poly) if which == "hammerstein" else (1.0,)
    lo, hi = model.hammerstein_duty_range_pct if which == "hammerstein" else (-math.inf, math.inf)
    return ModelPoint(a, b, poly, lo, hi, model.u_offset_pct, model.play_halfwidth_pct(which))


# ---------------------------------------------------------------------------------------------------
# Loading and validation
# ---------------------------------------------------------------------------------------------------


def _get(data: Mapping[str, Any], key: str, source: str) -> Any:
    node: Any = data
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ValueError(f"{source}: missing key '{key}'")
        node = node[part]
    return node


def _number(value: Any, key: str, source: str, *, allow_nan: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{source}: key '{key}' must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) and not (allow_nan and math.isnan(x)):
        raise ValueError(f"{source}: key '{key}' must be finite, got {value!r}")
    return x


def _vector(
    data: Mapping[str, Any], key: str, source: str, *, length: int | None = None, allow_nan: bool = False
) -> tuple[float, ...]:
    value = _get(data, key, source)
    if not isinstance(value, Sequence) or isinstance(value, (str, bytes)):
        raise ValueError(f"{source}: key '{key}' must be a list of numbers, got {value!r}")
    out = tuple(_number(x, f"{key}[{i}]", source, allow_nan=allow_nan) for i, x in enumerate(value))
    if length is not None and len(out) != length:
        raise ValueError(f"{source}: key '{key}' must have {length} entries, got {len(out)}")
    if not out:
        raise ValueError(f"{source}: key '{key}' must not be empty")
    return out


def _scalar(data: Mapping[str, Any], key: str, source: str, *, allow_nan: bool = False) -> float:
    return _number(_get(data, key, source), key, source, allow_nan=allow_nan)


def _integer(data: Mapping[str, Any], key: str, source: str) -> int:
    value = _get(data, key, source)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{source}: key '{key}' must be a positive integer, got {value!r}")
    return value


def _monic(a: tuple[float, ...], key: str, source: str) -> None:
    if abs(a[0] - 1.0) > 1e-9:
        raise ValueError(f"{source}: key '{key}' must start with 1 (monic A polynomial), got {a[0]!r}")


def _continuous(data: Mapping[str, Any], key: str, source: str) -> tuple[float, float, float, float, float]:
    num = _vector(data, f"{key}.num", source, length=2)
    den = _vector(data, f"{key}.den", source, length=3)
    _monic(den, f"{key}.den", source)
    d = _scalar(data, f"{key}.feedthrough", source)
    return (num[0], num[1], den[1], den[2], d)


def _metrics(data: Mapping[str, Any], source: str) -> dict[str, dict[str, float | None]]:
    out: dict[str, dict[str, float | None]] = {}
    for part in ("fit", "validation"):
        node = _get(data, f"metrics.{part}", source)
        if not isinstance(node, Mapping):
            raise ValueError(f"{source}: key 'metrics.{part}' must be a mapping")
        for name in ("mse_arx10", "mse_reduced", "mse_hammerstein"):
            if name not in node:
                raise ValueError(f"{source}: missing key 'metrics.{part}.{name}'")
        values: dict[str, float | None] = {}
        for name, value in node.items():
            values[str(name)] = (
                None if value is None else _number(value, f"metrics.{part}.{name}", source, allow_nan=True)
            )
        out[part] = values
    return out


EXCITATION_KEYS = ("seed", "n_samples", "n_sines", "band_hz", "offset_pct", "amplitude_pct")


def actuator_from_dict(data: Any, source: str = "<memory>") -> IdentifiedActuator:
    """Validate a parsed model file and build the :class:`IdentifiedActuator`.

    Raises ``ValueError("<source>: ...")`` naming the offending key for anything missing or malformed.
    Unknown extra keys are allowed (``write_model_yaml(extra=...)`` adds provenance).
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: model file must be a YAML mapping, got {type(data).__name__}")
    dt = _scalar(data, "sample_time_s", source)
    if dt <= 0.0:
        raise ValueError(f"{source}: key 'sample_time_s' must be > 0, got {dt!r}")
    na = _integer(data, "arx.na", source)
    nb = _integer(data, "arx.nb", source)
    u_off = _scalar(data, "arx.u_offset_pct", source)
    if not 0.0 <= u_off <= 100.0:
        raise ValueError(f"{source}: key 'arx.u_offset_pct' must be within 0..100 %, got {u_off!r}")
    arx_a = _vector(data, "arx.a", source, length=na + 1)
    _monic(arx_a, "arx.a", source)
    arx_b = _vector(data, "arx.b", source, length=nb + 1)
    red_a = _vector(data, "reduced.a", source, length=3)
    _monic(red_a, "reduced.a", source)
    red_b = _vector(data, "reduced.b", source, length=3)
    wn = _scalar(data, "reduced.natural_frequency_hz", source)
    zeta = _scalar(data, "reduced.damping", source)
    hsv = _vector(data, "reduced.hankel_singular_values", source, allow_nan=True)
    red_c = _continuous(data, "reduced.continuous", source)
    poly = _vector(data, "hammerstein.poly", source)
    ham_a = _vector(data, "hammerstein.a", source, length=3)
    _monic(ham_a, "hammerstein.a", source)
    ham_b = _vector(data, "hammerstein.b", source, length=3)
    ham_c = _continuous(data, "hammerstein.continuous", source)
    ham_section = _get(data, "hammerstein", source)
    if isinstance(ham_section, Mapping) and "duty_range_pct" in ham_section:
        rng = _vector(data, "hammerstein.duty_range_pct", source, length=2)
        if not rng[0] < rng[1]:
            raise ValueError(
                f"{source}: key 'hammerstein.duty_range_pct' must be increasing, got {list(rng)}"
            )
        duty_range = (rng[0], rng[1])
    else:
        duty_range = (0.0, 100.0)
    play = 0.0
    if isinstance(ham_section, Mapping) and ham_section.get("play_halfwidth_pct") is not None:
        play = _scalar(data, "hammerstein.play_halfwidth_pct", source)
        if not 0.0 <= play <= 20.0:
            raise ValueError(f"{source}: key 'hammerstein.play_halfwidth_pct' must be within 0..20 %, got {play!r}")
    metrics = _metrics(data, source)
    excitation = _get(data, "excitation", source)
    if not isinstance(excitation, Mapping):
        raise ValueError(f"{source}: key 'excitation' must be a mapping")
    for k in EXCITATION_KEYS:
        if k not in excitation:
            raise ValueError(f"{source}: missing key 'excitation.{k}'")
    return IdentifiedActuator(
        sample_time_s=dt,
        u_offset_pct=u_off,
        arx_a=arx_a,
        arx_b=arx_b,
        reduced_a=red_a,
        reduced_b=red_b,
        reduced_natural_frequency_hz=wn,
        reduced_damping=zeta,
        reduced_continuous=red_c,
        hammerstein_poly=poly,
        hammerstein_duty_range_pct=duty_range,
        hammerstein_a=ham_a,
        hammerstein_b=ham_b,
        hammerstein_continuous=ham_c,
        hankel_singular_values=hsv,
        hammerstein_play_halfwidth_pct=play,
        metrics=metrics,
        source=source,
    )


def load_actuator_model(path: str | Path) -> IdentifiedActuator:
    """Load ``model.yaml`` (written by ``hil identify``).

    A missing file raises ``FileNotFoundError`` (so a caller can suggest running ``hil identify``); any
    other unreadable file, invalid YAML or a missing / malformed key raises ``ValueError("<path>: ...")``
    naming the file and the key.
    """
    return actuator_from_dict(read_model_file(path), source=str(Path(path)))


def read_model_file(path: str | Path):
    """The parsed YAML of model file ``path`` (errors as ``load_actuator_model``'s): read once, it gives both the
    model (``actuator_from_dict``) and its oil-temperature schedule (``oil_temperature_schedule``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read model file: {getattr(exc, 'strerror', None) or exc}") from exc
    try:
        # libyaml's parser where installed (a model file: ~34 -> ~5 ms), the same SafeConstructor: the same objects
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))  # noqa: S506 (a safe loader)
    except yaml.YAMLError:
        pass
    try:  # the error as PyYAML's own parser words it
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "syntax error"
        raise ValueError(f"{p}: not valid YAML: {first}") from exc
