"""
Identify the Bouc-Wen parameters from a bag: the one path ``hvi-identify`` and the node share.

Read, drop non-finite samples, pair, identify, judge, and format the parameter
file and the JSON report (docs/identification_report.md).
"""

from dataclasses import dataclass
import os

from hvi_ros.bags.reader import read_float64_topics
from hvi_ros.core.choices import require_choice
from hvi_ros.core.identification import (
    align_sequence, align_zero_order_hold, data_refusals, describe_excitation,
    IdentificationError, identify, judge, noise_reason,
)
import numpy as np

__all__ = [
    'ALIGNMENTS', 'BagIdentification', 'DEFAULT_DISPLACEMENT_TOPIC', 'DEFAULT_VOLTAGE_TOPIC',
    'INITIAL_STATE_KEY', 'INPUT_DELAY_KEY', 'INPUT_DELAY_NOTE', 'PARAM_UNITS', 'identify_bag',
    'params_file', 'params_yaml',
]

ALIGNMENTS = ('stamps', 'sequence')
"""Ways of pairing voltage and displacement samples, see :func:`identify_bag`."""

DEFAULT_VOLTAGE_TOPIC = 'drive_voltage'
"""Topic of the voltage applied to the stack [V]."""

DEFAULT_DISPLACEMENT_TOPIC = 'measured_displacement'
"""Topic of the measured displacement [m]."""

PARAM_UNITS = {
    'k_v': 'm/V', 'A': 'm/V', 'beta': 'm^(1-n)/V', 'gamma': 'm^(1-n)/V', 'n': '1', 'y0': 'm',
    'z0': 'm', 'v_start': 'V', 'rms_error_m': 'm', 'max_error_m': 'm',
}
"""Units of the reported quantities (SI)."""

INITIAL_STATE_KEY = 'z0'
"""Key of the model's initial hysteretic state in the parameter file [m]."""

INPUT_DELAY_KEY = 'input_delay_samples'
"""Key of an identified input delay in the parameter file [samples]."""

INPUT_DELAY_NOTE = ('no node applies it: it is part of the delay from a drive to the output, '
                    "which the compensator's prediction horizon (prediction_samples, "
                    'prediction_horizon_s) should cover')
"""What becomes of an identified input delay, said wherever it is reported."""


@dataclass(frozen=True)
class BagIdentification:
    """
    An identification made from a bag, with where its data came from.

    Parameters
    ----------
    report, verdict
        The IdentificationReport and its Verdict.
    source, voltage_topic, displacement_topic : str
        The bag's path and the topics read, as named in the bag.
    n_samples, dropped_voltage, dropped_displacement : int
        Displacement samples used; non-finite samples dropped from each topic.
    time_span_s : float
        Time from the first to the last sample used [s].

    """

    report: object
    verdict: object
    source: str
    voltage_topic: str
    displacement_topic: str
    n_samples: int
    time_span_s: float
    dropped_voltage: int
    dropped_displacement: int

    def to_dict(self):
        """Return the JSON report of the identification."""
        report, verdict = self.report, self.verdict
        return {
            'source': self.source,
            'topics': {'voltage': self.voltage_topic, 'displacement': self.displacement_topic},
            'n_samples': self.n_samples,
            'time_span_s': self.time_span_s,
            'nonfinite_dropped': {'voltage': self.dropped_voltage,
                                  'displacement': self.dropped_displacement},
            'method': report.chosen,
            'reason': report.reason,
            'verdict': verdict.to_dict(),
            'params': verdict.params.to_dict(),
            'z0': verdict.z0,
            'v_start': verdict.v_start,
            'results': {'paper': report.paper.to_dict(),
                        'nls': None if report.nls is None else report.nls.to_dict()},
            'units': dict(PARAM_UNITS),
        }


def _require_finite(series, keep, role):
    if not np.any(keep):
        raise IdentificationError(
            f'all {len(series)} {role} samples on {series.topic} are non-finite (NaN or '
            f'inf): there is nothing to identify from')


def _finite(array, keep):
    """Return the kept samples, without a copy when all are kept."""
    return array if keep.all() else array[keep]


def _check_sequence_counts(voltage, displacement):
    """Refuse pairing by sequence when the topics do not have one message per sample."""
    extra = len(displacement) - len(voltage)
    if extra not in (0, 1):
        raise IdentificationError(
            f'pairing by sequence needs one displacement message per voltage message (or '
            f'one more, the output before the first drive), but {voltage.topic} has '
            f'{len(voltage)} and {displacement.topic} has {len(displacement)}: pair by stamps '
            f'(align stamps), or record both topics over the whole run')


def _overlap(t_voltage, t_displacement):
    """Return the fraction of the record's time in which both topics have samples."""
    first = min(t_voltage[0], t_displacement[0])
    last = max(t_voltage[-1], t_displacement[-1])
    common = min(t_voltage[-1], t_displacement[-1]) - max(t_voltage[0], t_displacement[0])
    return 1.0 if last == first else max(0.0, float(common)) / float(last - first)


def identify_bag(path, voltage_topic=DEFAULT_VOLTAGE_TOPIC,
                 displacement_topic=DEFAULT_DISPLACEMENT_TOPIC, method='nls', progress=None,
                 align='stamps'):
    """
    Read a bag, identify the Bouc-Wen parameters of its drive and judge them.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory or storage file.
    voltage_topic, displacement_topic : str
        Two different Float64 topics: voltage [V] and displacement [m].
    method, progress, align : optional
        ``'nls'`` or ``'paper'``; called with each stage's text; ``'stamps'`` or ``'sequence'``.

    Returns
    -------
    BagIdentification
        The identification, its verdict (also a refusal) and its provenance.

    Raises
    ------
    BagError
        If the bag or a topic cannot be read, or both topics are one.
    IdentificationError
        If the data cannot support an identification (noise is refused before any fit).

    """
    require_choice('align', align, ALIGNMENTS)

    def say(text):
        if progress is not None:
            progress(text)

    def reading(done, total):
        say(f'reading {path}: {done}/{total} messages ({100 * done // max(total, 1)} %)')

    series = read_float64_topics(path, [voltage_topic, displacement_topic], reading,
                                 roles=('voltage', 'displacement'))
    voltage, displacement = series.pop(voltage_topic), series.pop(displacement_topic)
    keep_v = np.isfinite(voltage.values)
    keep_y = np.isfinite(displacement.values)
    _require_finite(voltage, keep_v, 'voltage')
    _require_finite(displacement, keep_y, 'displacement')
    overlap = _overlap(_finite(voltage.t_ns, keep_v), _finite(displacement.t_ns, keep_y))
    if align == 'stamps':
        t, v, y = align_zero_order_hold(
            _finite(voltage.t_ns, keep_v), _finite(voltage.values, keep_v),
            _finite(displacement.t_ns, keep_y), _finite(displacement.values, keep_y))
    else:
        _check_sequence_counts(voltage, displacement)
        t, v, y = align_sequence(displacement.t_ns, voltage.values, displacement.values)
    provenance = {
        'source': os.path.abspath(path), 'voltage_topic': voltage.topic,
        'displacement_topic': displacement.topic, 'n_samples': int(t.size),
        'time_span_s': float(t[-1] - t[0]) * 1e-9,
        'dropped_voltage': int(np.count_nonzero(~keep_v)),
        'dropped_displacement': int(np.count_nonzero(~keep_y))}
    # The pairs are all that is needed from here on.
    del voltage, displacement, keep_v, keep_y
    # The stamps serve only the rests: describe them now and let the stamps go.
    excitation = describe_excitation(v, (t - t[0]) * 1e-9, overlap)
    del t
    # Noise holds no model, and a fit to it is the slowest there is. (A
    # constant voltage is left to identify(), which names it.)
    refusals = data_refusals(v, y, overlap) if noise_reason(y) is not None else []
    if refusals:
        raise IdentificationError('nothing to identify, no model is fitted; the data: '
                                  + '; '.join(refusals))
    say(f'identifying from {v.size} samples ({method})')
    try:
        report = identify(v, y, method=method)
    except IdentificationError as error:
        reasons = data_refusals(v, y, overlap)
        if not reasons:
            raise
        raise IdentificationError(f'{error}; and the data: {"; ".join(reasons)}') from None
    verdict = judge(v, y, report, excitation=excitation)
    return BagIdentification(report=report, verdict=verdict, **provenance)


def params_file(verdict):
    """
    Return the parameter file of a verdict's offered model.

    Parameters
    ----------
    verdict : hvi_ros.core.identification.Verdict
        The verdict, e.g. ``identify_bag(path).verdict``.

    Returns
    -------
    str
        :func:`params_yaml` of the offered model, its state and any input delay.

    """
    delay = verdict.delay.samples if verdict.delay is not None else 0
    return params_yaml(verdict.params, z0=verdict.z0, v_start=verdict.v_start,
                       input_delay_samples=delay)


def _yaml_float(value):
    """Return a float's shortest exact text, always readable as a YAML float."""
    text = repr(float(value))
    mantissa, _, exponent = text.partition('e')
    if '.' not in mantissa:
        # YAML 1.1 (PyYAML) reads 1e-07 as a string; 1.0e-07 is a float.
        text = f'{mantissa}.0' + (f'e{exponent}' if exponent else '')
    return text


def params_yaml(params, node='/**', z0=None, v_start=None, input_delay_samples=0):
    """
    Return a ROS 2 parameter file that sets the Bouc-Wen parameters, at full precision.

    Parameters
    ----------
    params : BoucWenParams
        Parameters (SI).
    node : str, optional
        Node name the file applies to; ``/**`` is every node.
    z0, v_start : float, optional
        Initial hysteretic state [m] and the voltage it was identified at [V].
    input_delay_samples : int, optional
        A fitted input delay, written with :data:`INPUT_DELAY_NOTE` when not 0.

    Returns
    -------
    str
        The ``--params-file`` text.

    """
    lines = [f'{node}:', '  ros__parameters:']
    lines += [f'    {name}: {_yaml_float(value)}' for name, value in params.to_dict().items()]
    if z0 is not None:
        if v_start is not None:
            lines.append(f'    # {INITIAL_STATE_KEY}: hysteretic state at rest at initial_voltage '
                         f'[m]; identified at {float(v_start):.6g} V, the first voltage')
        lines.append(f'    {INITIAL_STATE_KEY}: {_yaml_float(z0)}')
    if input_delay_samples:
        lines.append(f'    # {INPUT_DELAY_KEY}: the output follows the drive this many samples '
                     f'later than paired; {INPUT_DELAY_NOTE}')
        lines.append(f'    {INPUT_DELAY_KEY}: {int(input_delay_samples)}')
    return '\n'.join(lines) + '\n'
