"""
Tests of the real-time sample clock: grid and timing with given times, loop on each executor.

The loop test runs a node in a ROS context of its own (this module's domain,
on this host only); it checks how the samples relate to their deadlines,
never how long anything took.
"""

import gc
import math
import time

from hvi_ros.ros.executors import EXECUTORS, make_executor
from hvi_ros.ros.sample_loop import (
    collect_at_idle, GC_THRESHOLDS, LoopTiming, SampleGrid, SampleLoop, settle_garbage,
)
from hvi_ros.ros.topic_capture import spin_until
import numpy as np
import pytest
from rclpy.node import Node
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
MS = 1_000_000


def test_on_time_wake_ups_run_each_sample_once():
    grid = SampleGrid(1000.0, start_ns=5 * MS)
    # Sample k is due at 6 ms + k ms; wake-ups a little after each deadline.
    assert [grid.due(5 * MS + k * MS + 10_000) for k in range(1, 5)] == [0, 1, 2, 3]
    assert (grid.samples, grid.missed, grid.late) == (4, 0, 0)
    assert grid.max_lateness_ns == 10_000


def test_early_and_repeated_wake_ups_run_nothing():
    grid = SampleGrid(1000.0, start_ns=0)
    assert grid.due(MS - 1) is None
    assert grid.due(MS) == 0
    assert grid.due(MS + MS // 2) is None
    assert grid.due(2 * MS - 1) is None
    assert grid.due(2 * MS) == 1
    assert grid.samples == 2


def test_a_late_wake_up_runs_the_latest_sample_and_counts_the_missed_ones():
    grid = SampleGrid(1000.0, start_ns=0)
    assert grid.due(MS) == 0
    # 3.6 periods after sample 0's deadline: samples 1 and 2 are lost,
    # sample 3 runs 0.6 of a period late.
    assert grid.due(MS + 3 * MS + 600_000) == 3
    assert (grid.missed, grid.late, grid.max_lateness_ns) == (2, 1, 600_000)
    # The grid keeps its phase: sample 4 is due at its own deadline.
    assert grid.due(5 * MS - 1) is None
    assert grid.due(5 * MS) == 4
    assert grid.items() == {'missed deadlines': 2, 'late samples': 1,
                            'longest lateness [s]': 0.0006}


def test_the_first_wake_up_is_sample_0_on_the_grid_of_the_start():
    grid = SampleGrid(1000.0, start_ns=0)
    # Spinning began 3.2 periods after the start: no deadline counts as missed.
    assert grid.due(4 * MS + 200_000) == 0
    assert (grid.missed, grid.max_lateness_ns) == (0, 200_000)
    assert grid.deadline_ns(0) == 4 * MS
    assert grid.due(5 * MS + 10) == 1


def test_deadlines_are_whole_periods_from_the_start():
    grid = SampleGrid(3000.0, start_ns=7)
    assert grid.period_ns == 333_333
    # No accumulated rounding: deadline k is computed, not summed.
    assert grid.deadline_ns(2_999_999) == 7 + 3_000_000 * 333_333


def test_each_window_gives_the_share_of_deadlines_missed_or_late_and_the_rate_run():
    grid = SampleGrid(1000.0, start_ns=0)
    for k in range(10):
        grid.due((k + 1) * MS)
    assert grid.window() == (0.0, 0.0, 1000.0)
    # Ten periods after sample 9: 9 deadlines lost, sample 19 runs on time.
    assert grid.due(20 * MS) == 19
    # Then sample 20 runs 0.7 of a period late: 9 of 11 deadlines lost, 1 late, 2 run.
    assert grid.due(21 * MS + 700_000) == 20
    missed, late, achieved = grid.window()
    assert missed == pytest.approx(9 / 11) and late == pytest.approx(1 / 11)
    assert achieved == pytest.approx(2 / 11 * 1000.0)
    assert grid.window() == (0.0, 0.0, 1000.0)


@pytest.mark.parametrize('name', EXECUTORS)
def test_the_loop_runs_the_node_on_the_grid(context, name):
    node = Node('sampled', context=context)
    executor = make_executor(name, context)
    executor.add_node(node)
    runs = []
    loop = SampleLoop(node, 200.0, lambda index, now_ns: runs.append((index, now_ns)))
    try:
        assert spin_until(executor, lambda: len(runs) >= 20, scaled(30.0)), runs
    finally:
        loop.destroy()
        executor.shutdown()
        node.destroy_node()
    indices = [index for index, _ in runs]
    assert indices == sorted(set(indices))
    for index, now_ns in runs:
        # Each sample runs after its deadline and before the next one.
        assert loop.grid.deadline_ns(index) <= now_ns < loop.grid.deadline_ns(index + 1)
    assert loop.grid.samples + loop.grid.missed == indices[-1] + 1
    assert runs[-1][1] <= time.monotonic_ns()


def test_loop_timing_reports_rate_jitter_and_latency_of_its_window():
    timing = LoopTiming(start_ns=0)
    # Outputs at 10, 20, 40 and 50 ms; the trigger of the first two received 1 and 3 ms
    # before them, the last two on a trigger already counted.
    times, receipts = [10, 20, 40, 50], [9, 17, 17, 17]
    for now, receipt in zip(times, receipts):
        timing.sample(now * MS, receipt * MS)
    items = timing.items(100 * MS)
    intervals = [0.01, 0.02, 0.01]
    assert items['achieved rate [Hz]'] == pytest.approx(4 / 0.1)
    assert items['jitter [s]'] == pytest.approx(float(np.std(intervals)), rel=1e-9)
    assert items['longest interval [s]'] == pytest.approx(0.02)
    assert items['latency mean [s]'] == pytest.approx(0.002)
    assert items['latency max [s]'] == pytest.approx(0.003)
    # The next window starts at the report; its one interval is from the output before it.
    timing.sample(110 * MS)
    items = timing.items(200 * MS)
    assert items['achieved rate [Hz]'] == pytest.approx(10.0)
    assert items['longest interval [s]'] == pytest.approx(0.06)
    assert math.isnan(items['latency mean [s]'])


@pytest.fixture
def collections():
    """Yield the generations collected while the test runs, automatic collection off."""
    seen = []

    def on_gc(phase, info):
        if phase == 'start':
            seen.append(info['generation'])

    enabled, threshold = gc.isenabled(), gc.get_threshold()
    gc.collect()
    gc.disable()
    gc.callbacks.append(on_gc)
    try:
        yield seen
    finally:
        gc.callbacks.remove(on_gc)
        gc.unfreeze()
        gc.set_threshold(*threshold)
        if enabled:
            gc.enable()


def test_a_samples_end_collects_only_the_generation_past_its_threshold(collections):
    kept = [[] for _ in range(GC_THRESHOLDS[0] - 50)]
    collect_at_idle()
    assert collections == []  # below the threshold: nothing
    kept += [[] for _ in range(100)]
    assert gc.get_count()[0] >= GC_THRESHOLDS[0]
    collect_at_idle()
    assert collections == [0]
    assert gc.get_count()[0] < GC_THRESHOLDS[0]
    for _ in range(GC_THRESHOLDS[1]):  # each young collection counts one for generation 1
        gc.collect(0)
    collections.clear()
    collect_at_idle()
    assert collections == [1]
    assert kept


def test_settling_freezes_the_start_up_and_raises_the_automatic_threshold(collections):
    kept = [[] for _ in range(1000)]
    settle_garbage()
    assert collections == [2]  # one full collection, then the objects are frozen
    assert gc.get_freeze_count() >= len(kept)
    assert gc.get_threshold() == (GC_THRESHOLDS[0] * 20, *GC_THRESHOLDS[1:])
