"""How sure a success rate is: Wilson score intervals, and the exact McNemar test for paired runs.

Fifty episodes leave a rate uncertain by about ±13 points, so every rate the reports print comes
with its 95 % interval. The Wilson interval (Wilson 1927) keeps its coverage near the nominal level
at the small counts and the rates near 0 or 1 that episode tables have, where the normal
approximation does not. Two methods run on the *same* episodes are compared by the exact McNemar
test: only the episodes where they disagree carry information, and under "no difference" each of
those goes either way with probability ½, a binomial test on the discordant counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.stats import binom, norm

CONFIDENCE = 0.95


@dataclass(frozen=True)
class Rate:
    """``successes`` of ``trials`` with its Wilson interval [low, high] at ``confidence``."""

    successes: int
    trials: int
    low: float
    high: float
    confidence: float = CONFIDENCE

    @property
    def value(self) -> float:
        return self.successes / self.trials if self.trials else math.nan

    def text(self) -> str:
        """``34/50 · 68 % [54, 79]``: the count, the rate and its interval in percent."""
        return f"{self.successes}/{self.trials} · {self.percent_text()}" if self.trials else "–"

    def percent_text(self) -> str:
        """``68 % [54, 79]``: the rate and its interval in percent."""
        return f"{100 * self.value:.0f} % {self.bracket()}" if self.trials else "–"

    def count_text(self) -> str:
        """``9/10 [60, 98]``: the count and the interval in percent."""
        return f"{self.successes}/{self.trials} {self.bracket()}" if self.trials else "–"

    def bracket(self) -> str:
        return f"[{100 * self.low:.0f}, {100 * self.high:.0f}]"


def wilson_interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> Rate:
    """The Wilson score interval of a binomial proportion (NaN bounds for no trials).

    Raises:
        ValueError: for counts outside 0 ≤ successes ≤ trials.
    """
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise ValueError(f"successes must lie in [0, trials], got {successes} of {trials}")
    if trials == 0:
        return Rate(0, 0, math.nan, math.nan, confidence)
    z = float(norm.ppf(0.5 + confidence / 2))
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z / (1 + z * z / trials) * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    # at 0 or n successes the bound is exactly 0 or 1 (rounding could leave it a hair inside)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return Rate(successes, trials, low, high, confidence)


@dataclass(frozen=True)
class PairedComparison:
    """A variant against the base on the same episodes.

    Attributes:
        pairs: episodes both were run on.
        only_base: episodes the base solved and the variant did not (McNemar's b).
        only_variant: episodes the variant solved and the base did not (c).
        p_value: the exact two-sided McNemar p-value (1 when they never disagree).
    """

    pairs: int
    only_base: int
    only_variant: int
    p_value: float

    @property
    def difference(self) -> float:
        """The variant's rate minus the base's, on the paired episodes."""
        return (self.only_variant - self.only_base) / self.pairs if self.pairs else math.nan


def mcnemar_exact(only_base: int, only_variant: int) -> float:
    """Two-sided exact McNemar p-value: twice the smaller binomial tail of the discordant counts
    under probability ½, at most 1."""
    if only_base < 0 or only_variant < 0:
        raise ValueError(f"discordant counts must be non-negative, got {only_base} and {only_variant}")
    discordant = only_base + only_variant
    if discordant == 0:
        return 1.0
    return float(min(1.0, 2.0 * binom.cdf(min(only_base, only_variant), discordant, 0.5)))


def paired_comparison(base: dict[object, bool], variant: dict[object, bool]) -> PairedComparison:
    """McNemar's counts and p-value over the episode keys both outcome maps share."""
    keys = [key for key in base if key in variant]
    only_base = sum(1 for key in keys if base[key] and not variant[key])
    only_variant = sum(1 for key in keys if variant[key] and not base[key])
    return PairedComparison(len(keys), only_base, only_variant, mcnemar_exact(only_base, only_variant))
