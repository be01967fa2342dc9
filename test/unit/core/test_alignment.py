"""Pairing voltage and displacement samples: by stamps and by sequence."""

from hvi_ros.bags import Float64BagWriter
from hvi_ros.bags.identify_bag import identify_bag
from hvi_ros.core.bouc_wen import BoucWenParams, simulate_output
from hvi_ros.core.identification import align_sequence, IdentificationError
import numpy as np
import pytest

TRUTH = BoucWenParams.from_micrometres(0.266, -0.0768, 0.0180, 0.00477, 1.51)
SAMPLES = 3000


def test_sequence_pairs_voltage_k_with_displacement_k_plus_lag():
    v = np.arange(5.0)
    y = np.arange(6.0) * 10.0
    y[3] = np.nan
    t, v_pair, y_pair = align_sequence(np.arange(6) * 100, v, y)
    np.testing.assert_array_equal(v_pair, [0.0, 1.0, 3.0, 4.0])
    np.testing.assert_array_equal(y_pair, [10.0, 20.0, 40.0, 50.0])
    np.testing.assert_array_equal(t, [100, 200, 400, 500])


def test_sequence_without_any_pair_is_an_error():
    with pytest.raises(IdentificationError, match='later'):
        align_sequence([0], [1.0], [2.0])


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory):
    """Write a lockstep-like record whose displacement stamps lag, as under load."""
    path = tmp_path_factory.mktemp('bags') / 'lockstep'
    k = np.arange(SAMPLES)
    v = 66.0 - 64.0 * np.cos(2.0 * np.pi * 10.0 * k * 1e-4)
    # Sample k + 1 of the output answers the voltage of sample k.
    y = np.concatenate([[TRUTH.k_v * v[0]], simulate_output(v, TRUTH, v0=v[0])])
    t_v = k.astype(np.int64) * 100_000
    # The recorder's clock ran up to 40 samples late for the displacement.
    lag = np.random.default_rng(1).integers(0, 40, SAMPLES + 1)
    t_y = np.maximum.accumulate(np.maximum(np.arange(SAMPLES + 1) - lag, 0)) * 100_000
    with Float64BagWriter(path, ['drive_voltage', 'measured_displacement']) as writer:
        writer.write_many('drive_voltage', t_v, v)
        writer.write_many('measured_displacement', t_y.astype(np.int64), y)
    return path


def test_sequence_alignment_recovers_a_lockstep_record(lockstep_bag):
    found = identify_bag(lockstep_bag, align='sequence')
    assert found.report.result.rms_error_m < 1e-10
    by_stamps = identify_bag(lockstep_bag, align='stamps')
    assert by_stamps.report.result.rms_error_m > 100 * found.report.result.rms_error_m


def test_unknown_alignment_is_refused(lockstep_bag):
    with pytest.raises(ValueError, match='align'):
        identify_bag(lockstep_bag, align='nearest')
