"""Sums and means of a few plain floats in numpy's order: the cores compute per sample on lists
(numpy's per-call cost dominates on three values) and give the same floats numpy did."""

from __future__ import annotations

from collections.abc import Sequence


def ordered_sum(values: Sequence[float]) -> float:
    """The sum of ``values`` in order, as numpy sums a few floats (−0.0 + x is x, so the first
    term is exactly numpy's first term, −0.0 included)."""
    return sum(values, -0.0)


def ordered_mean(values: Sequence[float]) -> float:
    """`ordered_sum` over the count: numpy's mean of a few floats. Raises ZeroDivisionError
    when ``values`` is empty."""
    return ordered_sum(values) / len(values)
