"""
Identify the Bouc-Wen parameters from a bag of drive voltage and displacement.

This is the one place that turns a recording into an identification, shared
by the ``hvi-identify`` command and the identification node: read the two
Float64 topics, drop non-finite samples, pair each displacement sample with
the voltage held when it was measured (``align_zero_order_hold``), identify,
and format the results (a ROS 2 parameter file and a JSON report); the
callers write them with :func:`hvi_ros.files.write_files_atomically`.
"""

from dataclasses import dataclass
import os

from hvi_ros.bags.reader import read_float64_topics
from hvi_ros.core.identification import align_sequence, align_zero_order_hold, identify
import numpy as np

__all__ = [
    'ALIGNMENTS', 'BagIdentification', 'DEFAULT_DISPLACEMENT_TOPIC', 'DEFAULT_VOLTAGE_TOPIC',
    'PARAM_UNITS',
    'identify_bag', 'params_yaml',
]

ALIGNMENTS = ('stamps', 'sequence')
"""Ways of pairing voltage and displacement samples, see :func:`identify_bag`."""

DEFAULT_VOLTAGE_TOPIC = 'drive_voltage'
"""Topic of the voltage applied to the stack [V]."""

DEFAULT_DISPLACEMENT_TOPIC = 'measured_displacement'
"""Topic of the measured displacement [m]."""

PARAM_UNITS = {
    'k_v': 'm/V', 'A': 'm/V', 'beta': 'm^(1-n)/V', 'gamma': 'm^(1-n)/V', 'n': '1', 'y0': 'm',
    'z0': 'm', 'rms_error_m': 'm', 'max_error_m': 'm',
}
"""Units of the reported quantities (SI)."""


@dataclass(frozen=True)
class BagIdentification:
    """
    An identification made from a bag, with where its data came from.

    Parameters
    ----------
    report : IdentificationReport
        Results of both methods and the choice.
    source : str
        The bag's path.
    voltage_topic, displacement_topic : str
        The topics read, as named in the bag.
    n_samples : int
        Displacement samples used (after dropping and alignment).
    time_span_s : float
        Time from the first to the last sample used [s].
    dropped_voltage, dropped_displacement : int
        Non-finite samples dropped from each topic.

    """

    report: object
    source: str
    voltage_topic: str
    displacement_topic: str
    n_samples: int
    time_span_s: float
    dropped_voltage: int
    dropped_displacement: int

    def to_dict(self):
        """
        Return the JSON report of the identification.

        Returns
        -------
        dict
            Source and topics, sample count, time span, dropped samples,
            chosen method and why, the chosen parameters, both methods'
            results (SI) and the units.

        """
        report = self.report
        return {
            'source': self.source,
            'topics': {'voltage': self.voltage_topic, 'displacement': self.displacement_topic},
            'n_samples': self.n_samples,
            'time_span_s': self.time_span_s,
            'nonfinite_dropped': {'voltage': self.dropped_voltage,
                                  'displacement': self.dropped_displacement},
            'method': report.chosen,
            'reason': report.reason,
            'params': report.result.params.to_dict(),
            'results': {'paper': report.paper.to_dict(),
                        'nls': None if report.nls is None else report.nls.to_dict()},
            'units': dict(PARAM_UNITS),
        }


def identify_bag(path, voltage_topic=DEFAULT_VOLTAGE_TOPIC,
                 displacement_topic=DEFAULT_DISPLACEMENT_TOPIC, method='nls', progress=None,
                 align='stamps'):
    """
    Read a bag and identify the Bouc-Wen parameters of its drive.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory or storage file.
    voltage_topic, displacement_topic : str
        Float64 topics of the voltage [V] and the displacement [m].
    method : {'nls', 'paper'}, optional
        Preferred identification method (see ``identify``).
    progress : callable, optional
        Called with a line of text at each stage and while reading.
    align : {'stamps', 'sequence'}, optional
        How samples are paired. ``'stamps'``: each displacement with the
        latest voltage recorded strictly before it (recordings of hardware,
        and bags stamped with exact simulated time).
        ``'sequence'``: the k-th voltage with the (k+1)-th displacement, for
        bags of a lockstep simulation, where every sample has one message on
        each topic but receipt stamps across topics are not reliable.

    Returns
    -------
    BagIdentification
        The identification and its provenance.

    Raises
    ------
    BagError
        If the bag or a topic cannot be read.
    IdentificationError
        If the data cannot support an identification.
    ValueError
        If the method or the alignment is unknown.

    """
    if align not in ALIGNMENTS:
        raise ValueError(f'align must be one of {", ".join(ALIGNMENTS)}, got {align!r}')

    def say(text):
        if progress is not None:
            progress(text)

    def reading(done, total):
        say(f'reading {path}: {done}/{total} messages ({100 * done // max(total, 1)} %)')

    series = read_float64_topics(path, [voltage_topic, displacement_topic], reading)
    voltage, displacement = series[voltage_topic], series[displacement_topic]
    keep_v = np.isfinite(voltage.values)
    keep_y = np.isfinite(displacement.values)
    if align == 'stamps':
        t, v, y = align_zero_order_hold(voltage.t_ns[keep_v], voltage.values[keep_v],
                                        displacement.t_ns[keep_y],
                                        displacement.values[keep_y])
    else:
        t, v, y = align_sequence(displacement.t_ns, voltage.values, displacement.values)
    say(f'identifying from {t.size} samples ({method})')
    report = identify(v, y, method=method)
    return BagIdentification(
        report=report, source=os.path.abspath(path), voltage_topic=voltage.topic,
        displacement_topic=displacement.topic, n_samples=int(t.size),
        time_span_s=float(t[-1] - t[0]) * 1e-9,
        dropped_voltage=int(np.count_nonzero(~keep_v)),
        dropped_displacement=int(np.count_nonzero(~keep_y)))


def _yaml_float(value):
    """Return a float's shortest exact text, always readable as a YAML float."""
    text = repr(float(value))
    mantissa, _, exponent = text.partition('e')
    if '.' not in mantissa:
        # YAML 1.1 (PyYAML) reads 1e-07 as a string; 1.0e-07 is a float.
        text = f'{mantissa}.0' + (f'e{exponent}' if exponent else '')
    return text


def params_yaml(params, node='/**'):
    """
    Return a ROS 2 parameter file that sets the Bouc-Wen parameters.

    Parameters
    ----------
    params : BoucWenParams
        Parameters (SI).
    node : str, optional
        Node name the file applies to; ``/**`` is every node.

    Returns
    -------
    str
        ``--params-file`` text with ``k_v``, ``A``, ``beta``, ``gamma``,
        ``n`` and ``y0`` at full precision.

    """
    lines = [f'{node}:', '  ros__parameters:']
    lines += [f'    {name}: {_yaml_float(value)}' for name, value in params.to_dict().items()]
    return '\n'.join(lines) + '\n'
