"""Expression synthesis, paper §3.2: correlations -> mix -> em -> g(em) -> au -> 0-1 intensity.

All functions are pure and work on vectors in :data:`streamer.vocab.EMOTIONS` order.

eq. (8)  ``mix_i = cn_i / sum_j cn_j * 100`` -- the emotion mix in percent. An all-zero input
         (no word correlates with anything) gives an all-zero mix, never NaN.
eq. (9)  ``em_i = mix_i if mix_i >= eps else 0`` -- weak emotions are dropped.
eq. (10) the threshold. As printed, (10) averages the *raw* ``cn_j`` while (9) compares the
         *percentages*; raw correlations are ~0.1 and percentages ~17, so the printed rule
         would drop nothing. The paper's own argument (Case-1 vs Case-2: keep what is above
         average) needs the mean of the normalised values, which is ``100/6`` whenever any
         correlation is non-zero. ``removal="mean"`` implements that reading; ``"none"``
         keeps everything (the paper's Experiment A baseline); ``"fixed"`` uses ``epsilon``
         (percent) as the paper allows ("ε is not limited to eq. 10").
eq. (17) ``g(x)_j = k * log_alpha(x_j) + 1`` for ``x_j > 0``, else 0 (Fechner's law).
         For ``0 < x < alpha**(-1/k)`` (0.749 % at k=10, alpha=18) the formula goes negative:
         the stimulus is below Fechner's threshold ``b`` and produces no sensation, so g is
         clamped at 0 there. Wherever the formula is >= 0, g is exactly eq. (17).
eq. (13) ``au = T . g(em)``.
scaling  ``intensity = clip(au / g_max, 0, 1)`` with ``g_max = k * log_alpha(100) + 1``, the
         sensation of one pure emotion at 100 %: a pure emotion drives its prototype AUs
         (T cell 1.0) to exactly 1.0. Blends that stack several emotions on one AU can exceed
         g_max and are clipped. ``facs = 5 * intensity`` (FACS 0-5), lettered A-E by
         :func:`facs_letter`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from streamer import checks
from streamer.errors import ConfigError
from streamer.expression.paramspec import BY_KEY, PARAM_KEYS, REMOVAL_RULES, ParamSpec
from streamer.expression.table import AUTable, default_table
from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = [
    "FACS_LETTERS",
    "FACS_MAX",
    "REMOVAL_RULES",
    "Synthesis",
    "SynthesisParams",
    "facs_letter",
    "g_max",
    "normalise",
    "remove_weak",
    "sensation",
    "synthesise",
    "threshold",
]

Vector = npt.NDArray[np.float64]

#: FACS intensity letters A (trace) .. E (maximum) for the steps 1..5 of the 0-5 scale.
FACS_LETTERS: Final[str] = "ABCDE"
FACS_MAX: Final[float] = 5.0
_TOLERANCE: Final[float] = 1e-9


@dataclass(frozen=True, slots=True)
class SynthesisParams:
    """The free parameters of §3.2: sensation volume ``k``, log base ``alpha`` (the paper's
    panel chose k=10, alpha=18) and the weak-emotion removal rule (``epsilon`` in percent,
    only for ``removal="fixed"``)."""

    k: float = 10.0
    alpha: float = 18.0
    removal: str = "mean"
    epsilon: float | None = None

    def __post_init__(self) -> None:
        _check_number(BY_KEY["k"], self.k)
        _check_number(BY_KEY["alpha"], self.alpha)
        if self.removal not in REMOVAL_RULES:
            raise ConfigError(
                f"unknown removal rule {self.removal!r}; choose one of {', '.join(REMOVAL_RULES)}"
            )
        if self.removal == "fixed":
            eps = self.epsilon
            if eps is None:
                raise ConfigError("removal 'fixed' needs epsilon (a threshold in percent)")
            _check_number(BY_KEY["epsilon"], eps)
        elif self.epsilon is not None:
            raise ConfigError(
                f"epsilon only applies to removal 'fixed' (removal is {self.removal!r})"
            )
        # JSON and TOML hand over ints ("k": 12); keep one type on the wire and in repr.
        object.__setattr__(self, "k", float(self.k))
        object.__setattr__(self, "alpha", float(self.alpha))
        if self.epsilon is not None:
            object.__setattr__(self, "epsilon", float(self.epsilon))

    def with_changes(self, **changes: Any) -> SynthesisParams:
        """A copy with ``changes``; switching away from ``fixed`` drops ``epsilon``, and an
        ``epsilon`` given without ``removal`` implies ``fixed``. The one place of that rule:
        the command line (``--epsilon`` alone), the wire and the config reload all come here."""
        if changes.get("epsilon") is not None and "removal" not in changes:
            changes["removal"] = "fixed"
        if changes.get("removal", "fixed") != "fixed" and "epsilon" not in changes:
            changes["epsilon"] = None
        unknown = sorted(set(changes) - set(PARAM_KEYS))
        if unknown:
            raise ConfigError(f"unknown synthesis parameter {unknown[0]!r}")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return {key: getattr(self, key) for key in PARAM_KEYS}


def _check_number(spec: ParamSpec, value: Any) -> None:
    """:class:`ConfigError` unless ``value`` is a finite number inside ``spec``'s range."""
    name = f"{spec.key} ({spec.label})"
    if not checks.is_numeric(value):
        raise ConfigError(f"{name} must be a number, not {value!r}")
    finite = checks.is_number(value)  # also False for an int beyond float range
    number = float(value) if finite else math.inf
    low, high = spec.minimum, spec.maximum
    below = low is not None and (number <= low if spec.exclusive_minimum else number < low)
    if not finite or below or (high is not None and number > high):
        bound = "(" if spec.exclusive_minimum else "["
        shown = repr(value) if len(repr(value)) <= 24 else f"{number:.6g}"
        raise ConfigError(f"{name} must be a finite number in {bound}{low:g}, {high:g}], "
                          f"not {shown}")


_DEFAULT_PARAMS: Final = SynthesisParams()


def _vector(values: Sequence[float] | Vector, what: str) -> Vector:
    vec = np.asarray(values, dtype=np.float64)
    if vec.shape != (len(EMOTIONS),):
        raise ValueError(f"{what} needs {len(EMOTIONS)} values, got shape {vec.shape}")
    # Plain-Python checks: for six values they cost a fraction of numpy's reductions.
    if not all(math.isfinite(v) and v >= 0 for v in vec.tolist()):
        raise ValueError(f"{what} must be finite and non-negative: {vec.tolist()}")
    return vec


def _normalised(vec: Vector) -> Vector:
    total = float(vec.sum())
    if total <= 0.0:
        return np.zeros(len(EMOTIONS), dtype=np.float64)
    return vec * (100.0 / total)


def _threshold(mix: Vector, params: SynthesisParams) -> float:
    if params.removal == "none":
        return 0.0
    if params.removal == "fixed":
        assert params.epsilon is not None  # guaranteed by SynthesisParams
        return float(params.epsilon)
    return float(mix.sum()) / len(EMOTIONS)


def _removed(mix: Vector, params: SynthesisParams) -> Vector:
    if params.removal == "none":
        return mix.copy()
    # The tolerance keeps a value that *is* the mean (all six equal) from losing to rounding.
    eps = _threshold(mix, params)
    return np.where(mix >= eps - _TOLERANCE * max(eps, 1.0), mix, 0.0)


def _sensation(vec: Vector, k: float, alpha: float) -> Vector:
    out = np.zeros_like(vec)
    positive = vec > 0
    out[positive] = k * np.log(vec[positive]) / math.log(alpha) + 1.0
    return np.maximum(out, 0.0)


def normalise(cn: Sequence[float] | Vector) -> Vector:
    """eq. (8): correlations -> percentages summing to 100 (all zero stays all zero)."""
    return _normalised(_vector(cn, "correlations"))


def threshold(mix: Sequence[float] | Vector, params: SynthesisParams) -> float:
    """The ε of eq. (9) for this mix under ``params.removal`` (0 for ``none``)."""
    return _threshold(_vector(mix, "mix"), params)


def remove_weak(mix: Sequence[float] | Vector, params: SynthesisParams) -> Vector:
    """eq. (9)-(10): keep the emotions at or above the threshold, zero the rest."""
    return _removed(_vector(mix, "mix"), params)


def sensation(x: Sequence[float] | Vector, k: float, alpha: float) -> Vector:
    """eq. (17), Fechner's sensation operator, clamped at 0 below the threshold."""
    if not (math.isfinite(k) and k > 0):
        raise ConfigError(f"k (sensation volume) must be a finite number > 0, not {k}")
    if not (math.isfinite(alpha) and alpha > 1):
        raise ConfigError(f"alpha (log base) must be a finite number > 1, not {alpha}")
    return _sensation(np.asarray(x, dtype=np.float64), k, alpha)


def g_max(params: SynthesisParams) -> float:
    """Sensation of a single emotion at 100 %: ``k * log_alpha(100) + 1``."""
    return params.k * math.log(100.0) / math.log(params.alpha) + 1.0


def facs_letter(facs: float) -> str:
    """FACS intensity letter for a value on the 0-5 scale.

    The bands are centred on the steps: [0.5, 1.5) A, [1.5, 2.5) B, [2.5, 3.5) C,
    [3.5, 4.5) D, [4.5, 5] E; below 0.5 the AU is not scored ("").
    """
    if not math.isfinite(facs) or facs < 0.5:
        return ""
    step = min(math.floor(facs + 0.5), len(FACS_LETTERS))
    return FACS_LETTERS[step - 1]


def _by(names: Sequence[str], values: Vector) -> Mapping[str, float]:
    return MappingProxyType(dict(zip(names, values.tolist(), strict=True)))


@dataclass(frozen=True, eq=False)
class Synthesis:
    """Every intermediate of §3.2 for one set of correlations, keyed by name."""

    correlations: Mapping[str, float]
    mix: Mapping[str, float]
    em: Mapping[str, float]
    g: Mapping[str, float]
    au: Mapping[str, float]
    intensity: Mapping[str, float]
    epsilon: float
    params: SynthesisParams = field(default_factory=SynthesisParams)

    @property
    def facs(self) -> Mapping[str, float]:
        return MappingProxyType({n: FACS_MAX * v for n, v in self.intensity.items()})


def synthesise(
    correlations: Mapping[str, float] | Sequence[float] | Vector,
    params: SynthesisParams | None = None,
    table: AUTable | None = None,
) -> Synthesis:
    """Run eq. (8), (9)-(10), (17), (13) and the 0-1 scaling."""
    params = params or _DEFAULT_PARAMS
    table = table or default_table()
    if isinstance(correlations, Mapping):
        missing = [e for e in EMOTIONS if e not in correlations]
        if missing:
            raise ValueError(f"correlations lack {', '.join(missing)}")
        cn = _vector([correlations[e] for e in EMOTIONS], "correlations")
    else:
        cn = _vector(correlations, "correlations")
    mix = _normalised(cn)
    eps = _threshold(mix, params)
    em = _removed(mix, params)
    g = _sensation(em, params.k, params.alpha)
    au = table.matrix @ g
    intensity = np.clip(au / g_max(params), 0.0, 1.0)
    return Synthesis(
        correlations=_by(EMOTIONS, cn),
        mix=_by(EMOTIONS, mix),
        em=_by(EMOTIONS, em),
        g=_by(EMOTIONS, g),
        au=_by(AU_NAMES, au),
        intensity=_by(AU_NAMES, intensity),
        epsilon=eps,
        params=params,
    )
