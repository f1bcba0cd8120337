"""bench/harness.py's round robin: every key once per pass, in order or alternating, the warm-up
pass kept apart; and its median of the finite figures."""

import math

from ...bench import harness


def _calls(**options):
    calls, passes = [], []
    warm, timed = harness.round_robin("abc", 3, lambda key, rep: calls.append((rep, key)) or f"{key}{rep}",
                                      after_pass=passes.append, **options)
    return calls, passes, warm, timed


def test_round_robin_in_order_after_a_warm_up_pass():
    calls, passes, warm, timed = _calls()
    assert calls == [(rep, key) for rep in range(4) for key in "abc"]
    assert passes == [0, 1, 2, 3]
    assert warm == {"a": "a0", "b": "b0", "c": "c0"}
    assert timed == {k: [f"{k}1", f"{k}2", f"{k}3"] for k in "abc"}


def test_round_robin_alternating_reverses_every_odd_pass():
    calls, _passes, _warm, timed = _calls(alternate=True)
    assert "".join(key for _rep, key in calls) == "abc" + "cba" + "abc" + "cba"
    assert timed["a"] == ["a1", "a2", "a3"]  # each key's figures in pass order


def test_round_robin_without_a_warm_up():
    calls, passes, warm, timed = _calls(warm_up=False)
    assert calls[0] == (1, "a") and len(calls) == 9 and passes == [1, 2, 3]
    assert warm == {} and timed["c"] == ["c1", "c2", "c3"]


def test_median_of_the_finite_figures():
    assert harness.median([3.0, None, 1.0, math.nan, 2.0]) == 2.0
    assert harness.median([None, math.nan]) is None
    assert harness.pass_name(0, 4) == "warm-up" and harness.pass_name(2, 4, timed_as="render") == "render 2/4"
