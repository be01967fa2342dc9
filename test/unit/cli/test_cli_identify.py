"""Tests of the ``hvi-identify`` command on simulated bags."""

from dataclasses import replace
import json
import os
from pathlib import Path
import re
import subprocess
import sys

from hvi_ros.bags import Float64BagWriter
from hvi_ros.bags.identify_bag import params_yaml
from hvi_ros.cli.identify import main
from hvi_ros.core.bouc_wen import BoucWenParams, simulate_output
from hvi_ros.core.plant import PiezoPlant
from hvi_ros.core.presets import CALIBRATED_PLANT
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


PRINTED = BoucWenParams.from_micrometres(k_v=0.148, A=-0.774, beta=0.1583, gamma=0.042, n=1.51)
"""The paper's printed parameters: a loop that is not monotone."""


def stamps(count=SAMPLES):
    """Return the voltage stamps of a 10 kHz recording [ns]."""
    return 1_700_000_000_000_000_000 + np.arange(count, dtype=np.int64) * 100_000


def drive(count=SAMPLES):
    """Return the 60 Hz, 0-90 V test drive at 10 kHz [V]."""
    return 45.0 - 45.0 * np.cos(2.0 * np.pi * 60.0 * np.arange(count) * 1e-4)


def noise(count=SAMPLES, seed=0):
    """Return white noise of RMS ``NOISE``."""
    return NOISE * np.random.default_rng(seed).standard_normal(count)


def write_bag(path, voltage, displacement, storage='mcap'):
    """Write ``(stamps, values)`` of the voltage and the displacement topics."""
    with Float64BagWriter(path, ['drive_voltage', 'measured_displacement'],
                          storage=storage) as writer:
        writer.write_many('drive_voltage', *voltage)
        writer.write_many('measured_displacement', *displacement)
    return path


def write_response(path, voltage, displacement):
    """Write a drive and a displacement sampled 50 us after each of its samples."""
    t_ns = stamps(voltage.size)
    return write_bag(path, (t_ns, voltage), (t_ns[:displacement.size] + 50_000, displacement))


def write_recording(path, voltage=None, storage='mcap'):
    """Write a simulated drive and its noisy response; NaN at two samples."""
    voltage = drive() if voltage is None else voltage
    displacement = simulate_output(voltage, TRUTH) + noise()
    displacement[[100, 2000]] = np.nan
    # The sensor's sample of an instant follows the command by 50 us.
    write_bag(path, (stamps(), voltage), (stamps() + 50_000, displacement), storage)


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
    assert list(values) == ['k_v', 'A', 'beta', 'gamma', 'n', 'y0', 'z0']
    assert all(isinstance(value, float) for value in values.values())
    assert_near_truth(values)
    # The goal on simulated bags: k_v within 1 %.
    assert values['k_v'] == pytest.approx(TRUTH.k_v, rel=0.01)
    # The record starts from z = 0; the fitted state is within the noise.
    assert abs(values['z0']) < 3 * NOISE

    report = json.loads(report_file.read_text())
    assert report['method'] == 'nls'
    assert {**report['params'], 'z0': report['z0']} == values
    assert report['verdict']['status'] == 'accepted'
    assert report['verdict']['reasons'] == [] and report['verdict']['warnings'] == []
    assert report['verdict']['fit']['rms_over_noise'] == pytest.approx(1.0, abs=0.1)
    assert report['verdict']['excitation']['overlap_fraction'] == pytest.approx(1.0, abs=1e-3)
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
    assert 'verdict: accepted (fit RMS 0.0' in out.out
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


def _write_mistyped_bag(path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9) as writer:
        for topic, msgtype, data in (('/drive_voltage', 'std_msgs/msg/String', '1'),
                                     ('/measured_displacement', 'std_msgs/msg/Int32', 1)):
            connection = writer.add_connection(topic, msgtype, typestore=typestore)
            message = typestore.types[msgtype](data=data)
            writer.write(connection, 1, typestore.serialize_cdr(message, msgtype))


def _truncated_bag(path):
    write_recording(path)
    storage = path / f'{path.name}.mcap'
    storage.write_bytes(storage.read_bytes()[:storage.stat().st_size // 2])


@pytest.mark.parametrize('make, extra, status, message', [
    (None, [], 2, 'no such file'),
    (lambda path: path.write_text('not a bag'), [], 2, 'not a bag'),
    (write_recording, ['--voltage-topic', 'volts'], 2, "'volts' is not in the bag"),
    (_write_mistyped_bag, [], 2,
     "topic '/drive_voltage' has type std_msgs/msg/String and topic '/measured_displacement' "
     'has type std_msgs/msg/Int32, expected std_msgs/msg/Float64'),
    (_truncated_bag, [], 2, 'truncated'),
    (write_recording, ['--method', 'magic'], 2, "invalid choice: 'magic'"),
    (lambda path: write_recording(path, voltage=np.full(SAMPLES, 10.0)), [], 1,
     'voltage is constant'),
    (lambda path: write_response(path, drive(), np.full(SAMPLES, np.nan)), [], 1,
     'all 5000 displacement samples on /measured_displacement are non-finite (NaN or inf)'),
    (lambda path: write_response(path, drive(), np.zeros(100)), ['--align', 'sequence'], 1,
     'pairing by sequence needs one displacement message per voltage message (or one more, '
     'the output before the first drive), but /drive_voltage has 5000 and '
     '/measured_displacement has 100'),
    (write_recording, ['--voltage-topic', 'measured_displacement'], 2,
     "the voltage topic 'measured_displacement' and the displacement topic "
     "'measured_displacement' are the same topic, /measured_displacement"),
    (write_recording, ['--voltage-topic', 'volts', '--displacement-topic', 'disp'], 2,
     "the voltage topic 'volts' and the displacement topic 'disp' are not in the bag; it has "
     '/drive_voltage, /measured_displacement'),
    # Noise holds no model: refused before any fit, with what the data show.
    (lambda path: write_response(path, drive(), noise(seed=6)), [], 1,
     'nothing to identify, no model is fitted; the data: the displacement does not follow '
     'the voltage: its spread'),
], ids=['missing', 'not-a-bag', 'missing-topic', 'wrong-type', 'truncated', 'bad-option',
        'constant-voltage', 'all-nan', 'sequence-counts', 'same-topic', 'two-missing-topics',
        'noise'])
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


def test_noise_is_refused_before_the_fit(tmp_path, capsys):
    """The progress ends at the reading: no identification is started on noise."""
    write_response(tmp_path / 'bag', drive(), noise(seed=6))
    assert main([str(tmp_path / 'bag'), '--report', str(tmp_path / 'r.json')]) == 1
    err = capsys.readouterr().err
    assert 'hvi-identify: reading ' in err and 'identifying' not in err
    assert not (tmp_path / 'r.json').exists()


def _micrometres(path):
    write_response(path, drive(), 1e6 * (simulate_output(drive(), TRUTH) + noise()))


def _kilovolts(path):
    write_response(path, 1e-3 * drive(), simulate_output(drive(), TRUTH) + noise())


def _too_small(path):
    write_response(path, drive(), 1e-6 * (simulate_output(drive(), TRUTH) + noise()))


def _tenth(path):
    write_response(path, drive(), (simulate_output(drive(), TRUTH) + noise())[:SAMPLES // 10])


def _printed(path):
    write_response(path, drive(), simulate_output(drive(), PRINTED) + noise())


def _undetermined(path):
    # Two loops under 0.3 um of noise: too little to pin the loop's shape down.
    voltage = drive(334)
    write_response(path, voltage, simulate_output(voltage, TRUTH) + 15.0 * noise(voltage.size))


@pytest.mark.parametrize('make, message', [
    (_micrometres, 'the displacement spans 25.2 m, above 1 mm and k_v = 0.31 m/V is outside '
     '1e-10 to 1e-05 m/V, almost certainly a unit mistake: the displacement looks like '
     'micrometres (k_v would be 0.31 um/V)'),
    (_kilovolts, 'k_v = 0.00031 m/V is outside 1e-10 to 1e-05 m/V, almost certainly a unit '
     'mistake: the voltage looks like kilovolts (k_v would be 0.31 um/V)'),
    (_too_small, 'the displacement looks 1e6 times too small'),
    (_tenth, 'the voltage and the displacement both exist over only 10% of the record'),
    (_printed, 'the model is not monotone over the recorded 0 to 90 V'),
    (_undetermined, 'beta, gamma, n are not determined by the data (95 % intervals too wide; '
     'Jacobian condition '),
], ids=['micrometres', 'kilovolts', 'too-small', 'tenth-covered', 'not-monotone',
        'undetermined'])
def test_refused_model_keeps_the_existing_output(tmp_path, capsys, make, message):
    """
    Exit 1 with the reason; the report says why; a good parameter file stays.

    Each bag is one of the ways a recording misleads: units, a displacement
    over a tenth of the drive, a loop with no
    inverse, a record too short and noisy to determine the loop's shape.
    """
    make(tmp_path / 'bag')
    params_file, report_file = tmp_path / 'params.yaml', tmp_path / 'report.json'
    params_file.write_text('good: 1\n')
    argv = [str(tmp_path / 'bag'), '--output', str(params_file), '--report', str(report_file)]
    assert main(argv) == 1
    out = capsys.readouterr()
    error = out.err.splitlines()[-1]
    assert error.startswith('hvi-identify: error: model refused: ')
    assert message in error
    assert error.endswith('; no parameter file written (--force writes a refused model)')
    assert f'verdict: refused: {error.partition("model refused: ")[2]}'.startswith(
        [line for line in out.out.splitlines() if line.startswith('verdict:')][0])
    assert params_file.read_text() == 'good: 1\n'
    verdict = json.loads(report_file.read_text())['verdict']
    assert verdict['status'] == 'refused' and not verdict['accepted']
    assert message in verdict['reasons'][0]
    # --force does not overwrite either.
    assert main(argv + ['--force', '--quiet']) == 1
    assert 'exists and is not overwritten with a refused model' in capsys.readouterr().err
    assert params_file.read_text() == 'good: 1\n'


def test_force_writes_a_refused_model_to_a_new_file(tmp_path, capsys):
    """--force: the refused model is written where no file was; the status stays 1."""
    _printed(tmp_path / 'bag')
    params_file = tmp_path / 'params.yaml'
    assert main([str(tmp_path / 'bag'), '--output', str(params_file), '--force',
                 '--quiet']) == 1
    assert f'the refused model was written to {params_file} (--force)' in (
        capsys.readouterr().err)
    values = yaml.safe_load(params_file.read_text())['/**']['ros__parameters']
    assert values['k_v'] == pytest.approx(PRINTED.k_v, rel=0.01)


def test_linear_stack_writes_k_v_and_y0_with_z_zero(tmp_path, capsys):
    """No hysteresis: exit 0, the line's k_v within 1 %, and z = 0."""
    params_file = tmp_path / 'params.yaml'
    write_response(tmp_path / 'bag', drive(), TRUTH.k_v * drive() + TRUTH.y0 + noise())
    assert main([str(tmp_path / 'bag'), '--output', str(params_file)]) == 0
    values = yaml.safe_load(params_file.read_text())['/**']['ros__parameters']
    assert values['k_v'] == pytest.approx(TRUTH.k_v, rel=0.01)
    assert values['y0'] == pytest.approx(TRUTH.y0, abs=0.05e-6)
    assert (values['A'], values['beta'], values['gamma'], values['n'], values['z0']) == (
        0.0, 0.0, 0.0, 1.0, 0.0)
    verdict = [line for line in capsys.readouterr().out.splitlines()
               if line.startswith('verdict:')]
    assert verdict[0].startswith('verdict: linear: no hysteresis is resolved: a straight line '
                                 'fits as well')
    assert 'offered: k_v = 0.310' in verdict[0] and verdict[0].endswith(', z = 0')


def test_lead_in_is_reported_and_the_initial_state_written(tmp_path, capsys):
    """0.3 s of zero drive before the test drive, from z = -1 um: both come out."""
    voltage = np.concatenate([np.zeros(3000), drive()])
    displacement = simulate_output(voltage, TRUTH, z0=-1e-6) + noise(voltage.size)
    write_response(tmp_path / 'bag', voltage, displacement)
    params_file = tmp_path / 'params.yaml'
    assert main([str(tmp_path / 'bag'), '--output', str(params_file)]) == 0
    out = capsys.readouterr().out
    assert '  rests: 0.300 s at 0 V from 0.000 s (a lead-in of 0.300 s)' in out
    printed = re.search(r'^  initial state: z0 = (\S+) um at 0 V$', out, re.MULTILINE)
    assert float(printed.group(1)) == pytest.approx(-1.0, abs=0.02)
    text = params_file.read_text()
    assert '    # z0: hysteretic state at rest at initial_voltage [m]; identified at 0 V' in text
    values = yaml.safe_load(text)['/**']['ros__parameters']
    assert values['z0'] == pytest.approx(-1e-6, abs=0.02e-6)
    assert values['k_v'] == pytest.approx(TRUTH.k_v, rel=0.01)


def test_input_delay_that_pays_is_written(tmp_path, capsys):
    """An output 3 samples late: exit 0, the refit offered, its delay in the file."""
    voltage = drive(SAMPLES + 3)
    displacement = simulate_output(voltage, TRUTH) + noise(SAMPLES + 3)
    write_response(tmp_path / 'bag', voltage[3:], displacement[:-3])
    params_file = tmp_path / 'params.yaml'
    assert main([str(tmp_path / 'bag'), '--output', str(params_file)]) == 0
    out = capsys.readouterr().out
    assert '; with an input delay of 3 samples)' in out
    reported = [line for line in out.splitlines() if line.startswith('  input delay: ')]
    assert reported[0].startswith('  input delay: 3 samples, fitted and offered: fit RMS ')
    # No node applies the delay: where it is reported, the user is told what covers it.
    note = ('no node applies it: it is part of the delay from a drive to the output, which '
            "the compensator's prediction horizon (prediction_samples, prediction_horizon_s) "
            'should cover')
    assert reported[0].endswith(f' nm); {note}')
    comment = ('    # input_delay_samples: the output follows the drive this many samples later '
               f'than paired; {note}\n')
    text = params_file.read_text()
    assert comment in text
    values = yaml.safe_load(text)['/**']['ros__parameters']
    assert values['input_delay_samples'] == 3
    assert_near_truth(values)


def test_delay_scan_of_a_plant_record_is_the_fit_it_reports(tmp_path, capsys):
    """
    The simulated plant's output read 3 samples late: the scan picks 3 samples.

    Its error at 3 samples is that of the fit reported, its error at none
    that of the chosen result, and its line prints the numbers it chose by.
    """
    delay, count = 3, SAMPLES
    # Without creep, which the model lacks too.
    plant = PiezoPlant(replace(CALIBRATED_PLANT, creep_gain=0.0))
    voltage = drive(count) + 15.0
    plant.reset(voltage[0])
    displacement = np.array([plant.step(v) for v in voltage]) + noise(count)
    # The output of drive sample k is that at the end of its interval, read 3 samples late.
    t_ns = stamps(count)
    write_bag(tmp_path / 'bag', (t_ns, voltage), (t_ns + (1 + delay) * 100_000, displacement))
    report_file = tmp_path / 'report.json'
    assert main([str(tmp_path / 'bag'), '--report', str(report_file)]) == 0
    out = capsys.readouterr().out
    report = json.loads(report_file.read_text())
    scan, fit = report['verdict']['delay'], report['verdict']['fit']
    rms = scan['rms_by_delay_m']
    assert scan['samples'] == delay == int(np.argmin(rms))
    assert rms[delay] == fit['rms_error_m'] == scan['refined']['rms_error_m']
    assert rms[0] == report['results'][report['method']]['rms_error_m']
    assert rms[delay] <= 0.98 * rms[0]
    # What is left is the plant's mode, a fraction of a sample late: near the noise.
    assert fit['rms_over_noise'] < 1.5
    printed = re.search(r'^  input delay: 3 samples, fitted and offered: fit RMS (\S+) um -> '
                        r'(\S+) um, \d+% below no delay \(for 0 to \d+ samples: ([^)]*) nm\); ',
                        out, re.MULTILINE)
    assert printed, out
    assert f'  fit: RMS {printed.group(2)} um ' in out
    assert [float(value) for value in printed.group(1, 2)] == pytest.approx(
        [rms[0] * 1e6, rms[delay] * 1e6], rel=1e-3)
    assert [float(value) for value in printed.group(3).split(', ')] == pytest.approx(
        [value * 1e9 for value in rms], rel=1e-3)


def test_record_without_delay_reports_that_none_pays(tmp_path, capsys):
    """
    A slow vibration the model lacks: the delays are scanned, and none pays.

    The fit leaves several noise floors, so the scan runs; its error is
    smallest at no delay, so none is offered and the file has no delay.
    """
    vibration = 1e-7 * np.sin(2.0 * np.pi * 5.0 * np.arange(SAMPLES) / SAMPLES)
    write_response(tmp_path / 'bag', drive(), simulate_output(drive(), TRUTH) + vibration
                   + noise())
    params_file, report_file = tmp_path / 'params.yaml', tmp_path / 'report.json'
    assert main([str(tmp_path / 'bag'), '--output', str(params_file), '--report',
                 str(report_file)]) == 0
    out = capsys.readouterr().out
    assert 'with an input delay' not in out and 'no node applies it' not in out
    verdict = json.loads(report_file.read_text())['verdict']
    delay = verdict['delay']
    assert delay['samples'] == 0 and delay['refined'] is None
    assert int(np.argmin(delay['rms_by_delay_m'])) == 0
    # No delay is the fit reported, and the line prints the numbers it decided on.
    assert delay['rms_by_delay_m'][0] == verdict['fit']['rms_error_m']
    errors = ', '.join(f'{rms * 1e9:.4g}' for rms in delay['rms_by_delay_m'])
    assert (f'  input delay: none pays: the fit is best with no delay (for 0 to '
            f'{len(delay["rms_by_delay_m"]) - 1} samples: {errors} nm)\n') in out
    assert 'input_delay_samples' not in params_file.read_text()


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
