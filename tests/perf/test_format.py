"""The benchmarks' shared formatting: load averages, ratios, the yardstick."""

from __future__ import annotations

from olistvrp.perf._format import in_yardsticks, load_note, ratio, yardstick_s


def test_load_note_says_before_and_after_or_that_there_is_none():
    both = load_note([1.0, 0.5, 0.25], [2.0, 1.0, 0.5])
    assert both == "load average 1.0/0.5/0.2 (1/5/15 min) before, 2.0/1.0/0.5 after"
    assert load_note([1.0, 0.5, 0.25]) == "load average 1.0/0.5/0.2 (1/5/15 min)"
    assert "not available" in load_note(None)


def test_ratio_and_yardsticks():
    assert ratio(3.0, 2.0) == "  1.50x" and ratio(1.0, 0.0).strip() == "-" and ratio(None, 1.0).strip() == "-"
    yard = yardstick_s(repeat=1)
    assert yard > 0 and in_yardsticks(10 * yard, yard) == "10.0 yd" and in_yardsticks(None, yard) == "-"
