"""The offline experiment writes Table 1 with the paper's ordering."""

import json

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.experiment.cli import main
from hvi_ros.experiment.design import EXPERIMENT_ROWS, PAPER_TABLE1
from hvi_ros.experiment.report import format_table
import pytest


@pytest.fixture(scope='module')
def table(tmp_path_factory):
    folder = tmp_path_factory.mktemp('results')
    assert main(['--offline', '--quiet', '--output', str(folder)]) == 0
    return folder, json.loads((folder / 'table1.json').read_text())


def test_every_run_has_a_row_with_the_paper_metrics(table):
    _, document = table
    assert [row['control'] for row in document['rows']] == list(EXPERIMENT_ROWS)
    for row in document['rows']:
        assert set(row) >= {'control', 'max_error_m', 'nonlinearity_pct', 'rms_error_m'}
        assert row['nonlinearity_pct'] > 0


def test_targets_of_the_paper_are_met(table):
    _, document = table
    rows = {row['control']: row for row in document['rows']}
    assert rows['open_loop']['nonlinearity_pct'] == pytest.approx(
        PAPER_TABLE1['open_loop']['nonlinearity_pct'], rel=0.05)
    assert rows['feedforward_inverse']['nonlinearity_pct'] <= (
        PAPER_TABLE1['feedforward']['nonlinearity_pct'])
    assert rows['hybrid']['nonlinearity_pct'] <= PAPER_TABLE1['hybrid']['nonlinearity_pct']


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
