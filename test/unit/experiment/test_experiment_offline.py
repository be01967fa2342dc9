"""
The offline experiment: Table 1 at the same instant, its goals, and a pin of every row.

The pins, in ``offline_pins.json``, are what ``hvi-experiment --offline``
prints (true and measured output: max error [um], non-linearity [%], RMS
error [um]); the runs are deterministic. A row 5 % off its pin fails, so a
regression of 10 % cannot pass unseen; an improvement fails too, and then
the pins, the README's table and the claims around it are brought up to
date together.
"""

import json
from pathlib import Path

from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.plant import linear_discretization
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
)
from hvi_ros.experiment.cli import main
from hvi_ros.experiment.design import (
    DELAY_RUN, delay_run_samples, delay_run_setpoint, EXPERIMENT_ROWS, PAPER_TABLE1,
)
from hvi_ros.experiment.offline import run_offline, TEST_START_VOLTAGE
from hvi_ros.experiment.report import format_table
from hvi_ros.nodes.hybrid_controller import HybridController
import numpy as np
import pytest

PINNED = json.loads(Path(__file__).with_name('offline_pins.json').read_text())
"""The pin of every row: true and measured (max error [um], non-linearity [%], RMS [um])."""

_METRICS = ('max_error_m', 'nonlinearity_pct', 'rms_error_m')
_SCALE = (1e6, 1.0, 1e6)


@pytest.fixture(scope='module')
def table(tmp_path_factory):
    folder = tmp_path_factory.mktemp('results')
    assert main(['--offline', '--quiet', '--output', str(folder)]) == 0
    return folder, json.loads((folder / 'table1.json').read_text())


@pytest.fixture(scope='module')
def rows(table):
    return {row['control']: row for row in table[1]['rows']}


def test_every_run_has_a_row_of_true_and_measured_metrics(table):
    _, document = table
    assert [row['control'] for row in document['rows']] == list(EXPERIMENT_ROWS)
    for row in document['rows']:
        assert row['delay_removal'] == EXPERIMENT_ROWS[row['control']][2]
        for output in ('true', 'measured'):
            assert set(row[output]) == set(_METRICS)
            assert row[output]['nonlinearity_pct'] > 0


@pytest.mark.parametrize('control', list(PINNED))
def test_every_row_stays_at_its_pin(rows, control):
    for output in ('true', 'measured'):
        found = [rows[control][output][name] * scale for name, scale in zip(_METRICS, _SCALE)]
        assert found == pytest.approx(PINNED[control][output], rel=0.05), output


def test_every_row_is_pinned():
    assert list(PINNED) == list(EXPERIMENT_ROWS)


def test_goals_at_the_same_instant_on_the_true_output(rows):
    # Hybrid with prediction alone (no preview): <= 0.10 %, the paper 0.26 %.
    assert rows['hybrid_predicted']['true']['nonlinearity_pct'] <= 0.10
    assert rows['feedforward_inverse_predicted']['true']['nonlinearity_pct'] <= 1.0
    # The uncompensated row is the paper's first row, which the plant is
    # calibrated to.
    assert rows['open_loop']['true']['nonlinearity_pct'] == pytest.approx(
        PAPER_TABLE1['open_loop']['nonlinearity_pct'], rel=0.02)


def test_prediction_is_what_removes_the_loop_delay(rows):
    for without, predicted in (('feedforward_inverse', 'feedforward_inverse_predicted'),
                               ('hybrid', 'hybrid_predicted')):
        assert (rows[predicted]['true']['max_error_m']
                < 0.5 * rows[without]['true']['max_error_m'])
    # Preview of the known trajectory does no better than prediction here.
    assert rows['hybrid_previewed']['true']['max_error_m'] == pytest.approx(
        rows['hybrid_predicted']['true']['max_error_m'], rel=0.05)


def test_identified_loop_delay_is_that_of_the_plant(table):
    # Independent reference: the delay of the plant's linear part (mode,
    # hold, creep) at 60 Hz, from its discrete state space.
    _, document = table
    plant, dt = CALIBRATED_PLANT, CALIBRATED_PLANT.dt
    ad, bd = linear_discretization(plant.natural_frequency_hz, plant.damping_ratio,
                                   plant.creep_gain, plant.creep_time_constant_s, dt)
    w = 2 * np.pi * PAPER_TEST['frequency_hz'] * dt
    response = np.linalg.solve(np.exp(1j * w) * np.eye(3) - ad, bd)[1]
    assert document['loop_delay_samples']['samples'] == pytest.approx(
        -np.angle(response) / w, abs=0.01)


def test_identified_model_is_not_the_truth_but_close(table):
    _, document = table
    identified = document['identified']
    assert document['plant'] == CALIBRATED_HYSTERESIS.to_dict()
    assert identified != document['plant']
    assert identified['k_v'] == pytest.approx(CALIBRATED_HYSTERESIS.k_v, rel=0.02)


def test_markdown_table_shows_the_json_rows_and_figures_are_written(table):
    folder, document = table
    markdown = (folder / 'table1.md').read_text()
    assert markdown.endswith(format_table(document['rows']))
    assert len(markdown.splitlines()) > len(EXPERIMENT_ROWS) + 2
    names = {path.name for path in (folder / 'figures').glob('*.png')}
    assert names == {'identification.png', *(f'{row}.png' for row in EXPERIMENT_ROWS)}


def test_the_readme_shows_the_table_that_the_experiment_prints(table):
    # The lockstep graph (make demo) equals the offline loop to ~1e-14, so its
    # printed table is this one, digit for digit.
    _, document = table
    readme = (Path(__file__).resolve().parents[3] / 'README.md').read_text()
    assert format_table(document['rows']) in readme


def test_the_controllers_default_slew_limit_never_binds_in_the_experiments_runs():
    # The lockstep graph runs with the controller's defaults: a limit that bound
    # would move Table 1 away from the offline loop, which has none.
    (limit,) = [spec.default for spec in HybridController.params
                if spec.name == 'max_slew_rate']
    dt = CALIBRATED_PLANT.dt
    t = np.arange(delay_run_samples(DELAY_RUN, dt)) * dt
    nominal = CALIBRATED_HYSTERESIS.replace(k_v=DELAY_RUN['nominal_k_v'])
    loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, nominal, DEFAULT_PI, 'none',
                      'open_loop', v_start=DELAY_RUN['levels_v'][0])
    drives = {'delay run': run_closed_loop(loop, delay_run_setpoint(t), dt).v}
    for name, series in run_offline(lambda *_: None)['series'].items():
        drives[name] = np.concatenate([[TEST_START_VOLTAGE], series['v']])
    steepest = {name: np.max(np.abs(np.diff(v))) / dt for name, v in drives.items()}
    # The delay run's largest step, 30 V to 110 V in one sample, is the steepest.
    assert steepest['delay run'] == pytest.approx(80.0 / dt)
    assert max(steepest.values()) < limit, steepest
