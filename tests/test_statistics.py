"""Wilson intervals and the exact McNemar test against textbook values and independent arithmetic."""

from __future__ import annotations

import math

import pytest

from collabot.report.statistics import mcnemar_exact, paired_comparison, wilson_interval

Z95 = 1.959963984540054


def quadratic_wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The interval as the roots of (p̂ − p)² = z² p (1 − p) / n, solved with the quadratic formula."""
    p_hat = k / n
    a = 1 + z * z / n
    b = -(2 * p_hat + z * z / n)
    c = p_hat * p_hat
    root = math.sqrt(b * b - 4 * a * c)
    return (-b - root) / (2 * a), (-b + root) / (2 * a)


@pytest.mark.parametrize(("k", "n", "low", "high"), [
    # Newcombe (1998), "Two-sided confidence intervals for the single proportion", Table II (method 3)
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_matches_newcombe(k, n, low, high):
    rate = wilson_interval(k, n)
    assert rate.low == pytest.approx(low, abs=6e-5)
    assert rate.high == pytest.approx(high, abs=6e-5)


@pytest.mark.parametrize(("k", "n"), [(34, 50), (5, 10), (9, 10), (1, 6), (6, 6), (0, 1)])
def test_wilson_solves_the_score_equation(k, n):
    rate = wilson_interval(k, n)
    low, high = quadratic_wilson(k, n)
    assert (rate.low, rate.high) == pytest.approx((max(low, 0.0), min(high, 1.0)), abs=1e-12)
    assert rate.low <= rate.value <= rate.high


def test_wilson_of_table3_is_wide():
    """The issue's example: 34/50 spans roughly 54–79 %."""
    rate = wilson_interval(34, 50)
    assert round(100 * rate.low) == 54 and round(100 * rate.high) == 79
    assert rate.text() == "34/50 · 68 % [54, 79]"


def test_wilson_refuses_impossible_counts():
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(11, 10)
    assert math.isnan(wilson_interval(0, 0).low)


def binomial_two_sided(b: int, c: int) -> float:
    n = b + c
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


@pytest.mark.parametrize(("b", "c", "expected"), [
    (1, 6, 16 / 128),  # 2 · (C(7,0) + C(7,1)) / 2^7 = 0.125
    (0, 5, 2 / 32),
    (2, 8, 2 * (1 + 10 + 45) / 1024),
    (3, 3, 1.0),
    (0, 0, 1.0),
])
def test_mcnemar_exact_known_values(b, c, expected):
    assert mcnemar_exact(b, c) == pytest.approx(expected, abs=1e-12)
    assert mcnemar_exact(c, b) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("b", "c"), [(4, 11), (10, 25), (0, 12), (7, 9)])
def test_mcnemar_exact_equals_the_binomial_sum(b, c):
    assert mcnemar_exact(b, c) == pytest.approx(binomial_two_sided(b, c), rel=1e-10)


def test_paired_comparison_counts_only_shared_episodes():
    base = {("tbl", 0): True, ("tbl", 1): True, ("tbl", 2): False, ("tbl", 3): False, ("chr", 0): True}
    variant = {("tbl", 0): False, ("tbl", 1): True, ("tbl", 2): True, ("tbl", 3): True}
    comparison = paired_comparison(base, variant)
    assert (comparison.pairs, comparison.only_base, comparison.only_variant) == (4, 1, 2)
    assert comparison.difference == pytest.approx(0.25)
    assert comparison.p_value == pytest.approx(binomial_two_sided(1, 2))
