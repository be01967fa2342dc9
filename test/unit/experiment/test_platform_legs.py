"""Tests of the example platform's legs: each its own stack, each the model identified from it."""

from pathlib import Path

from hvi_ros.core.bouc_wen import BoucWenParams, monotonicity
from hvi_ros.experiment.platform_legs import (
    leg_file, leg_model, leg_stack, LEG_STACKS, outer_loop_file, REST_VOLTAGE,
)
import pytest
import yaml

FOLDER = Path(__file__).resolve().parents[3] / 'config' / 'platform'


def _sections(text):
    return {key.rsplit('/', 1)[-1]: section['ros__parameters']
            for key, section in yaml.safe_load(text).items()}


@pytest.fixture(scope='module')
def generated():
    return {name: _sections(leg_file(name)) for name in LEG_STACKS}


@pytest.mark.parametrize('name', LEG_STACKS)
def test_leg_files_are_the_generated_ones(generated, name):
    committed = _sections((FOLDER / f'{name}.yaml').read_text())
    assert committed.keys() == generated[name].keys()
    for node, values in generated[name].items():
        # Numbers to 1e-5: the fit's last digits follow the CPU's BLAS kernels (about
        # 1e-7 between machines), a change of the identification moves them by more.
        numbers = {key for key, value in values.items() if isinstance(value, float)}
        assert {key: committed[node][key] for key in numbers} == pytest.approx(
            {key: values[key] for key in numbers}, rel=1e-5), (
            f'regenerate: python -m hvi_ros.experiment.platform_legs {FOLDER}')
        assert {key: value for key, value in committed[node].items() if key not in numbers} == {
            key: value for key, value in values.items() if key not in numbers}


@pytest.mark.parametrize('name', LEG_STACKS)
def test_each_leg_runs_its_own_stack_and_a_model_identified_from_it(generated, name):
    sections = generated[name]
    truth = leg_stack(name).hysteresis
    assert BoucWenParams.from_dict(sections['plant_simulator']) == truth
    model = BoucWenParams.from_dict(sections['feedforward_compensator'])
    # Identified, not copied: close to the truth in gain, but not equal to it.
    assert model.k_v == pytest.approx(truth.k_v, rel=0.02) and model != truth
    assert monotonicity(model, 0.0, 150.0).is_monotone
    assert sections['hybrid_controller'] == {'k_v': model.k_v, 'y0': model.y0}
    assert sections['reference_generator']['offset_m'] == pytest.approx(
        model.k_v * REST_VOLTAGE + model.y0)


def test_the_legs_differ():
    stacks = [leg_stack(name).hysteresis for name in LEG_STACKS]
    assert len({stack.k_v for stack in stacks}) == len(stacks)
    assert len({stack.y0 for stack in stacks}) == len(stacks)


def test_the_outer_loop_file_holds_every_legs_rest(generated):
    committed = _sections((FOLDER / 'outer_loop.yaml').read_text())
    expected = _sections(outer_loop_file({name: leg_model(name).result.params
                                          for name in LEG_STACKS}))
    assert committed['payload_simulator'] == expected['payload_simulator']
    controller = committed['isolation_controller']
    assert controller['legs'] == [f'/{name}' for name in LEG_STACKS]
    assert controller['leg_rest_setpoints_m'] == pytest.approx(
        [generated[name]['reference_generator']['offset_m'] for name in LEG_STACKS], rel=1e-9)
