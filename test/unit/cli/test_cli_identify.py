"""Tests of the ``hvi-identify`` command on simulated bags."""

import json
import os
from pathlib import Path
import subprocess
import sys

from hvi_ros.bags import Float64BagWriter
from hvi_ros.bags.identify_bag import params_yaml
from hvi_ros.cli.identify import main
from hvi_ros.core.bouc_wen import BoucWenParams, simulate_output
from hvi_ros.files import write_files_atomically
import numpy as np
import pytest
import yaml

PACKAGE_ROOT = Path(__file__).resolve().parents[3]

TRUTH = BoucWenParams.from_micrometres(
    k_v=0.3103, A=-0.08597, beta=0.021767, gamma=0.005768, n=1.51, y0=0.2)

NOISE = 20e-9
"""Displacement noise of the simulated recording [m RMS]."""

SAMPLES = 5000
"""Half a second at 10 kHz: 30 loops of the 60 Hz drive."""


def write_recording(path, voltage=None, storage='mcap'):
    """Write a simulated drive and its noisy response; NaN at two samples."""
    t_ns = 1_700_000_000_000_000_000 + np.arange(SAMPLES, dtype=np.int64) * 100_000
    if voltage is None:
        voltage = 45.0 - 45.0 * np.cos(2.0 * np.pi * 60.0 * np.arange(SAMPLES) * 1e-4)
    rng = np.random.default_rng(0)
    displacement = simulate_output(voltage, TRUTH) + NOISE * rng.standard_normal(SAMPLES)
    displacement[[100, 2000]] = np.nan
    with Float64BagWriter(path, ['drive_voltage', 'measured_displacement'],
                          storage=storage) as writer:
        writer.write_many('drive_voltage', t_ns, voltage)
        # The sensor's sample of an instant follows the command by 50 us.
        writer.write_many('measured_displacement', t_ns + 50_000, displacement)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """Return a simulated recording in mcap storage."""
    path = tmp_path_factory.mktemp('bags') / 'recording'
    write_recording(path)
    return path


def in_micrometres(values):
    """Return a parameter dict in the paper's units."""
    shape = 1e-6 ** (values['n'] - 1.0)
    return {'k_v': values['k_v'] * 1e6, 'A': values['A'] * 1e6, 'beta': values['beta'] * shape,
            'gamma': values['gamma'] * shape, 'n': values['n'], 'y0': values['y0'] * 1e6}


def assert_near_truth(values, rtol=0.02):
    """Compare identified parameters with the simulated truth."""
    found, truth = in_micrometres(values), in_micrometres(TRUTH.to_dict())
    for name in ('k_v', 'A', 'beta', 'gamma', 'n'):
        assert found[name] == pytest.approx(truth[name], rel=rtol), name
    assert found['y0'] == pytest.approx(truth['y0'], abs=0.05)


def test_writes_params_file_and_report(bag, tmp_path, capsys):
    """The parameter file loads as ROS 2 parameters; the report has its fields."""
    params_file, report_file = tmp_path / 'params.yaml', tmp_path / 'report.json'
    status = main([str(bag), '--output', str(params_file), '--report', str(report_file)])
    assert status == 0
    loaded = yaml.safe_load(params_file.read_text())
    assert list(loaded) == ['/**']
    values = loaded['/**']['ros__parameters']
    assert list(values) == ['k_v', 'A', 'beta', 'gamma', 'n', 'y0']
    assert all(isinstance(value, float) for value in values.values())
    assert_near_truth(values)

    report = json.loads(report_file.read_text())
    assert report['method'] == 'nls'
    assert report['params'] == values
    assert report['topics'] == {'voltage': '/drive_voltage',
                                'displacement': '/measured_displacement'}
    assert report['nonfinite_dropped'] == {'voltage': 0, 'displacement': 2}
    assert report['n_samples'] == SAMPLES - 2
    assert report['time_span_s'] == pytest.approx((SAMPLES - 1) * 1e-4)
    assert Path(report['source']) == bag.resolve()
    assert report['units']['beta'] == 'm^(1-n)/V'
    for method in ('paper', 'nls'):
        result = report['results'][method]
        assert result['method'] == method
        assert_near_truth(result['params'], rtol=0.05)
        assert 0.9 * NOISE < result['rms_error_m'] < 1.2 * NOISE
        assert result['max_error_m'] > result['rms_error_m']
    assert report['results']['nls']['rms_error_m'] <= report['results']['paper']['rms_error_m']

    out = capsys.readouterr()
    assert 'chosen: nls' in out.out and 'rms error [um]' in out.out
    assert f'wrote {params_file}' in out.out
    assert 'reading' in out.err


def test_paper_method_and_quiet(bag, tmp_path, capsys):
    """--method paper writes the analytical estimate; --quiet prints nothing."""
    params_file = tmp_path / 'params.yaml'
    assert main([str(bag), '--method', 'paper', '--output', str(params_file), '--quiet']) == 0
    assert_near_truth(yaml.safe_load(params_file.read_text())['/**']['ros__parameters'],
                      rtol=0.05)
    assert capsys.readouterr() == ('', '')


def test_runs_as_a_module(bag, tmp_path):
    """Run as ``python -m hvi_ros.cli.identify`` in a separate process."""
    params_file = tmp_path / 'params.yaml'
    env = dict(os.environ, PYTHONPATH=str(PACKAGE_ROOT))
    done = subprocess.run(
        [sys.executable, '-m', 'hvi_ros.cli.identify', str(bag), '--output', str(params_file),
         '--voltage-topic', '/drive_voltage'],
        capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_near_truth(yaml.safe_load(params_file.read_text())['/**']['ros__parameters'])
    assert 'chosen: nls' in done.stdout


def _write_string_topic_bag(path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    string = typestore.types['std_msgs/msg/String']
    with Writer(path, version=9) as writer:
        for topic in ('/drive_voltage', '/measured_displacement'):
            connection = writer.add_connection(topic, 'std_msgs/msg/String',
                                               typestore=typestore)
            writer.write(connection, 1, typestore.serialize_cdr(string(data='1'),
                                                                'std_msgs/msg/String'))


def _truncated_bag(path):
    write_recording(path)
    storage = path / f'{path.name}.mcap'
    storage.write_bytes(storage.read_bytes()[:storage.stat().st_size // 2])


@pytest.mark.parametrize('make, extra, status, message', [
    (None, [], 2, 'no such file'),
    (lambda path: path.write_text('not a bag'), [], 2, 'not a bag'),
    (write_recording, ['--voltage-topic', 'volts'], 2, "'volts' is not in the bag"),
    (_write_string_topic_bag, [], 2, 'std_msgs/msg/String, expected'),
    (_truncated_bag, [], 2, 'truncated'),
    (write_recording, ['--method', 'magic'], 2, "invalid choice: 'magic'"),
    (lambda path: write_recording(path, voltage=np.full(SAMPLES, 10.0)), [], 1,
     'voltage is constant'),
], ids=['missing', 'not-a-bag', 'missing-topic', 'wrong-type', 'truncated', 'bad-option',
        'constant-voltage'])
def test_errors_are_one_line_and_write_nothing(tmp_path, capsys, make, extra, status,
                                               message):
    """Each failure: its status, one error line on stderr, and no output files."""
    target = tmp_path / 'input' / 'recording'
    target.parent.mkdir()
    if make is not None:
        make(target)
    out = tmp_path / 'out'
    out.mkdir()
    argv = [str(target), '--output', str(out / 'p.yaml'), '--report', str(out / 'r.json')]
    assert main(argv + extra) == status
    lines = capsys.readouterr().err.splitlines()
    # Progress lines may come first; the error is the last line, and the only one.
    assert lines[-1].startswith('hvi-identify: error: ')
    assert message in lines[-1]
    assert all(line.startswith(('hvi-identify: reading ', 'hvi-identify: identifying '))
               for line in lines[:-1])
    assert list(out.iterdir()) == []


def test_unwritable_output_is_refused_before_reading(bag, tmp_path, capsys):
    """An output in a missing folder fails at once, with nothing written."""
    report_file = tmp_path / 'r.json'
    status = main([str(bag), '--output', str(tmp_path / 'missing' / 'p.yaml'),
                   '--report', str(report_file)])
    assert status == 2
    assert 'is not a directory' in capsys.readouterr().err
    assert not report_file.exists()


def test_params_yaml_round_trips_every_float():
    """Full precision, and round values still read back as floats."""
    params = BoucWenParams(k_v=1e-07, A=-2e-08, beta=21.305804419757646, gamma=5.0, n=1.0,
                           y0=0.0)
    values = yaml.safe_load(params_yaml(params))['/**']['ros__parameters']
    assert values == params.to_dict()
    assert all(isinstance(value, float) for value in values.values())


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    """If any file cannot be written, no file appears and no temporary is left."""
    with pytest.raises(OSError):
        write_files_atomically({tmp_path / 'a.yaml': 'a: 1\n',
                                tmp_path / 'missing' / 'b.json': '{}'})
    assert list(tmp_path.iterdir()) == []
    write_files_atomically({tmp_path / 'a.yaml': 'a: 1\n'})
    assert [p.name for p in tmp_path.iterdir()] == ['a.yaml']
    assert (tmp_path / 'a.yaml').read_text() == 'a: 1\n'
