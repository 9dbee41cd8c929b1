"""--rate: the pacing source wrapper holds inputs back to R x stream time (a fake clock here:
no test asserts on real timings) and never changes the result."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion import load_config
from victimfusion.errors import ConfigError
from victimfusion.runtime import Input, JsonlSource, run
from victimfusion.runtime.pacing import input_stamp, paced
from victimfusion.world import WorldModel


class FakeClock:
    """A clock that moves only when the pacer sleeps (or when the test says work took time)."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds > 0
        self.sleeps.append(seconds)
        self.now += seconds


def _items(stamps):
    return [Input(f"#{i}", message={"stamp": s}) for i, s in enumerate(stamps)]


def test_inputs_wait_for_their_stream_time_at_the_rate():
    clock = FakeClock()
    released = []
    for _item in paced(_items([10.0, 10.5, 12.0, 12.0]), 2.0, clock, clock.sleep):
        released.append(clock.now - 100.0)
    # stream seconds after the first stamp / rate 2
    assert released == [0.0, 0.25, 1.0, 1.0]
    assert clock.sleeps == [0.25, 0.75]


def test_time_spent_working_is_not_waited_again():
    clock = FakeClock()
    gen = paced(_items([0.0, 1.0, 2.0]), 1.0, clock, clock.sleep)
    next(gen)
    clock.now += 1.5  # the loop took 1.5 s on the first input: the second is late
    next(gen)
    assert clock.sleeps == []
    next(gen)
    assert clock.sleeps == [pytest.approx(0.5)]


def test_inputs_without_a_stamp_and_stamps_going_back_pass_at_once():
    clock = FakeClock()
    items = [Input("map", events=(object(),)), *_items([5.0, 4.0]), Input("x", stamp=6)]
    assert [input_stamp(i) for i in items] == [None, 5.0, 4.0, 6.0]
    assert len(list(paced(items, 1.0, clock, clock.sleep))) == 4
    assert clock.sleeps == [1.0]


@pytest.mark.parametrize("rate", [0, -1.0, float("nan"), float("inf"), "2", True])
def test_a_bad_rate_is_a_config_error(rate):
    with pytest.raises(ConfigError, match="rate"):
        paced([], rate)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1e4, allow_nan=False), max_size=30), st.floats(0.01, 100))
def test_pacing_yields_every_input_in_order(stamps, rate):
    clock = FakeClock()
    items = _items(stamps)
    assert list(paced(items, rate, clock, clock.sleep)) == items


def test_a_paced_run_gives_the_same_result():
    clock = FakeClock()
    results = []
    for pace in (False, True):
        world = WorldModel(load_config())
        with JsonlSource(None) as source:
            src = paced(source, 50.0, clock, clock.sleep) if pace else source
            run(src, world)
        results.append((world.objects_document(), world.tracks_document()))
    assert results[0] == results[1]
    assert clock.sleeps  # the paced run did wait (on the fake clock)
