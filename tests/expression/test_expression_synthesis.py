"""Paper §3.2 equations with values worked out by hand in the comments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from streamer.errors import ConfigError
from streamer.expression.synthesis import (
    SynthesisParams,
    facs_letter,
    g_max,
    normalise,
    remove_weak,
    sensation,
    synthesise,
    threshold,
)
from streamer.vocab import AU_NAMES, EMOTIONS

# cn in EMOTIONS order (happiness, surprise, fear, anger, disgust, sadness); sum = 1.0
CN = (0.3, 0.1, 0.1, 0.2, 0.2, 0.1)


def test_eq8_normalises_to_percent() -> None:
    # 0.3 / 1.0 * 100 = 30, 0.1 -> 10, 0.2 -> 20
    assert normalise(CN) == pytest.approx([30, 10, 10, 20, 20, 10])
    # six equal values -> 100/6 = 16.667 each; cn x 7 gives the same mix (scale-free)
    assert normalise([0.1] * 6)[0] == pytest.approx(100 / 6)
    assert normalise(np.array(CN) * 7) == pytest.approx([30, 10, 10, 20, 20, 10])
    assert normalise([0.4, 0.1, 0.2, 0, 0, 0]) == pytest.approx(
        [0.4 / 0.7 * 100, 0.1 / 0.7 * 100, 0.2 / 0.7 * 100, 0, 0, 0]
    )


def test_eq8_all_zero_stays_zero_without_nan() -> None:
    mix = normalise([0.0] * 6)
    assert mix.tolist() == [0.0] * 6
    assert not np.isnan(mix).any()


def test_eq8_refuses_negative_or_nan_and_wrong_length() -> None:
    with pytest.raises(ValueError, match="non-negative"):
        normalise([0.1, -0.1, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="non-negative"):
        normalise([math.nan, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="6 values"):
        normalise([0.1, 0.2])


def test_eq9_mean_rule_drops_below_100_over_6() -> None:
    mix = normalise(CN)  # 30 10 10 20 20 10, mean = 100/6 = 16.667
    params = SynthesisParams()
    assert threshold(mix, params) == pytest.approx(16.6667, abs=1e-4)
    assert remove_weak(mix, params) == pytest.approx([30, 0, 0, 20, 20, 0])


def test_eq9_mean_rule_keeps_all_when_all_equal() -> None:
    # six equal shares are all exactly the mean: eq. 9 keeps x >= eps
    mix = normalise([1 / 6] * 6)
    assert remove_weak(mix, SynthesisParams()) == pytest.approx([100 / 6] * 6)


def test_eq9_none_and_fixed_rules() -> None:
    mix = normalise(CN)
    assert remove_weak(mix, SynthesisParams(removal="none")) == pytest.approx(mix)
    assert threshold(mix, SynthesisParams(removal="none")) == 0.0
    # fixed 15 %: 30, 20, 20 stay; fixed 25 %: only 30 stays; fixed 0: all stay
    assert remove_weak(mix, SynthesisParams(removal="fixed", epsilon=15)) == pytest.approx(
        [30, 0, 0, 20, 20, 0]
    )
    assert remove_weak(mix, SynthesisParams(removal="fixed", epsilon=25)) == pytest.approx(
        [30, 0, 0, 0, 0, 0]
    )
    assert remove_weak(mix, SynthesisParams(removal="fixed", epsilon=0)) == pytest.approx(mix)


def test_eq17_values_by_hand() -> None:
    # k=10, alpha=18, x=50: log18(50) = ln50/ln18 = 3.91202/2.89037 = 1.35347 -> g = 14.5347
    # x=100: ln100/ln18 = 4.60517/2.89037 = 1.59328 -> g = 16.9328
    # x=25:  ln25/ln18  = 3.21888/2.89037 = 1.11366 -> g = 12.1366
    # x=0 -> 0 (second case of eq. 17)
    g = sensation([50, 100, 25, 0, 0, 0], 10, 18)
    assert g == pytest.approx([14.5347, 16.9328, 12.1366, 0, 0, 0], abs=1e-3)
    # k=5, alpha=2, x=8: 5 * log2(8) + 1 = 5*3 + 1 = 16
    assert sensation([8], 5, 2)[0] == pytest.approx(16.0)
    # x=1 -> log = 0 -> g = 1 for any k, alpha
    assert sensation([1], 3, 7)[0] == pytest.approx(1.0)


def test_eq17_below_fechner_threshold_is_zero_not_negative() -> None:
    # threshold b = 18^(-1/10) = exp(-0.289037) = 0.74901
    # x=0.5:  10 * ln0.5/ln18 + 1 = 10 * (-0.693147/2.890372) + 1 = -1.398 -> clamped to 0
    # x=0.75: 10 * ln0.75/ln18 + 1 = 10 * (-0.287682/2.890372) + 1 = 0.00469 (kept, eq. 17)
    g = sensation([0.5, 0.75, 0.74901], 10, 18)
    assert g[0] == 0.0
    assert g[1] == pytest.approx(0.00469, abs=1e-4)
    assert g[2] == pytest.approx(0.0, abs=5e-4)  # at b itself: log_18(b) = -1/10


def test_eq17_validates_k_and_alpha() -> None:
    for k, alpha in [(0, 18), (-1, 18), (10, 1), (10, 0.5), (math.inf, 18), (10, math.nan)]:
        with pytest.raises(ConfigError):
            sensation([50], k, alpha)


def test_params_validation() -> None:
    assert SynthesisParams() == SynthesisParams(10.0, 18.0, "mean", None)
    bad: list[dict[str, object]] = [
        {"k": 0},
        {"k": -3},
        {"k": math.nan},
        {"k": True},
        {"alpha": 1},
        {"alpha": 0.9},
        {"alpha": math.inf},
        {"alpha": "18"},
        {"removal": "median"},
        {"removal": "fixed"},
        {"removal": "fixed", "epsilon": 101},
        {"removal": "fixed", "epsilon": -1},
        {"removal": "mean", "epsilon": 10},
    ]
    for kwargs in bad:
        with pytest.raises(ConfigError):
            SynthesisParams(**kwargs)  # type: ignore[arg-type]


def test_params_with_changes_drops_epsilon_when_leaving_fixed() -> None:
    fixed = SynthesisParams(removal="fixed", epsilon=20)
    assert fixed.with_changes(removal="mean") == SynthesisParams()
    assert fixed.with_changes(k=12).epsilon == 20
    # a viewer's epsilon slider alone switches to the fixed rule
    assert SynthesisParams().with_changes(epsilon=12) == SynthesisParams(
        removal="fixed", epsilon=12
    )
    with pytest.raises(ConfigError):
        SynthesisParams().with_changes(removal="none", epsilon=12)
    with pytest.raises(ConfigError, match="unknown synthesis parameter"):
        fixed.with_changes(beta=1)
    assert fixed.to_dict() == {"k": 10.0, "alpha": 18.0, "removal": "fixed", "epsilon": 20}
    # ints from JSON/TOML are stored as floats
    assert all(type(v) is float for v in (fixed.k, fixed.alpha, fixed.epsilon))
    assert SynthesisParams(k=12, alpha=16).to_dict()["k"].__class__ is float


def test_eq13_and_scaling_by_hand() -> None:
    # mix 30 10 10 20 20 10 -> em 30 0 0 20 20 0 (mean rule)
    # g(30) = 10 * ln30/ln18 + 1 = 10 * 3.401197/2.890372 + 1 = 12.7673
    # g(20) = 10 * ln20/ln18 + 1 = 10 * 2.995732/2.890372 + 1 = 11.3645
    # au = T g(em): AU06 = AU12 = 1.0 * g(30) = 12.7673 (happiness 6+12)
    #   AU25 = 0.5 * g(30) = 6.3837 (happiness variant; surprise, fear are 0)
    #   AU04 = 1.0 * g(anger) = 11.3645; AU10 = 0.5*g(anger) + 0.5*g(disgust) = 11.3645
    #   AU09 = AU16 = g(disgust) = 11.3645; AU15 = g(disgust) + g(sadness=0) = 11.3645
    #   AU01 (surprise, fear, sadness) = 0; AU26 = 0
    # g_max = g(100) = 16.9328 -> intensity AU06 = 12.7673/16.9328 = 0.75400,
    #   AU04 = 11.3645/16.9328 = 0.67115, AU25 = 6.3837/16.9328 = 0.37700
    s = synthesise(dict(zip(EMOTIONS, CN, strict=True)))
    assert s.em["happiness"] == pytest.approx(30)
    assert s.em["surprise"] == 0
    assert s.g["happiness"] == pytest.approx(12.7673, abs=1e-3)
    assert s.g["anger"] == pytest.approx(11.3645, abs=1e-3)
    assert s.au["AU06"] == pytest.approx(12.7673, abs=1e-3)
    assert s.au["AU12"] == pytest.approx(12.7673, abs=1e-3)
    assert s.au["AU25"] == pytest.approx(6.3837, abs=1e-3)
    assert s.au["AU10"] == pytest.approx(11.3645, abs=1e-3)
    assert s.au["AU01"] == 0.0
    assert s.au["AU45"] == 0.0
    assert s.intensity["AU06"] == pytest.approx(0.75400, abs=1e-4)
    assert s.intensity["AU04"] == pytest.approx(0.67115, abs=1e-4)
    assert s.intensity["AU25"] == pytest.approx(0.37700, abs=1e-4)
    assert s.facs["AU06"] == pytest.approx(5 * 0.75400, abs=1e-3)
    assert s.epsilon == pytest.approx(100 / 6)
    assert set(s.au) == set(AU_NAMES)


def test_pure_emotion_drives_its_prototype_aus_to_one() -> None:
    # fear alone: mix fear = 100 -> g = g_max -> AU 1+2+4+5+7+20+26 at exactly 1.0,
    # the variant AU25 at 0.5, everything else 0
    s = synthesise(dict.fromkeys(EMOTIONS, 0.0) | {"fear": 0.42})
    on = {a for a, v in s.intensity.items() if v > 0}
    assert on == {"AU01", "AU02", "AU04", "AU05", "AU07", "AU20", "AU25", "AU26"}
    for au in ("AU01", "AU02", "AU04", "AU05", "AU07", "AU20", "AU26"):
        assert s.intensity[au] == pytest.approx(1.0)
    assert s.intensity["AU25"] == pytest.approx(0.5)
    # surprise alone: AU05 at 5B -> 0.4 -> FACS 2.0 -> letter B
    s = synthesise(dict.fromkeys(EMOTIONS, 0.0) | {"surprise": 1.0})
    assert s.intensity["AU05"] == pytest.approx(0.4)
    assert facs_letter(s.facs["AU05"]) == "B"


def test_blends_are_clipped_to_one() -> None:
    # fear 50 / surprise 50: AU01 = g(50) + g(50) = 29.069 > g_max 16.933 -> clipped to 1.0
    s = synthesise(dict.fromkeys(EMOTIONS, 0.0) | {"fear": 1.0, "surprise": 1.0})
    assert s.au["AU01"] == pytest.approx(2 * 14.5347, abs=1e-3)
    assert s.intensity["AU01"] == 1.0
    assert max(s.intensity.values()) <= 1.0


def test_all_zero_correlations_give_neutral_face() -> None:
    s = synthesise(dict.fromkeys(EMOTIONS, 0.0))
    assert all(v == 0.0 for v in s.intensity.values())
    assert all(v == 0.0 for v in s.g.values())


def test_g_max_follows_k_and_alpha() -> None:
    # k=14, alpha=16: 14 * ln100/ln16 + 1 = 14 * 4.60517/2.772589 + 1 = 14 * 1.660964 + 1
    #   = 24.2535
    assert g_max(SynthesisParams(k=14, alpha=16)) == pytest.approx(24.2535, abs=1e-3)
    s = synthesise(dict.fromkeys(EMOTIONS, 0.0) | {"anger": 1.0}, SynthesisParams(k=14, alpha=16))
    assert s.g["anger"] == pytest.approx(24.2535, abs=1e-3)
    assert s.intensity["AU23"] == pytest.approx(1.0)


def test_k_changes_blend_contrast() -> None:
    # k is the sensation volume: intensity of a 30 % share relative to a pure emotion,
    # g(30)/g(100) at k=10: 12.7673/16.9328 = 0.754; at k=1: (ln30/ln18 + 1)/(ln100/ln18 + 1)
    #   = 2.17673/2.59328 = 0.8394 -> small k flattens the blend toward full intensity
    cn = dict(zip(EMOTIONS, CN, strict=True))
    low = synthesise(cn, SynthesisParams(k=1)).intensity["AU06"]
    default = synthesise(cn).intensity["AU06"]
    assert low == pytest.approx(0.8394, abs=1e-3)
    assert default == pytest.approx(0.7540, abs=1e-3)


def test_facs_letters() -> None:
    assert [facs_letter(x) for x in (0, 0.49, 0.5, 1.49, 1.5, 2.0, 2.5, 3.5, 4.49, 4.5, 5)] == [
        "", "", "A", "A", "B", "B", "C", "D", "D", "E", "E",
    ]
    assert facs_letter(math.nan) == ""
