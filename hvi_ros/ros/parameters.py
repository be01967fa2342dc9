"""
Parameters of the nodes: one table of specs, declared, checked and applied.

A node's ``build(values)`` makes the candidate core objects or raises
``ValueError`` with the reason; its ``apply(candidate, changed)`` hands an
accepted change to the running node: a change is refused whole or applied live.
"""

from dataclasses import dataclass, replace
import math
import numbers
import re

from hvi_ros.core.choices import require_choice
from hvi_ros.core.prediction import MAX_PREDICTION_HORIZON
from hvi_ros.core.presets import PAPER_TEST
from hvi_ros.core.quantities import quantities
from hvi_ros.ros.scheduling import MAX_PRIORITY, parse_cpu_list
from hvi_ros.ros.timing import TIME_MODES
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult,
)
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.parameter import Parameter

__all__ = [
    'DIAGNOSTICS_PERIOD_S', 'INITIAL_VOLTAGE', 'NodeParameters', 'ParamSpec', 'ParameterError',
    'REALTIME_ONLY', 'REALTIME_SAMPLE_RATE_HZ', 'SAMPLE_RATE_HZ',
    'bouc_wen_specs', 'check_initial_voltage', 'check_voltage_limits', 'derived_defaults',
    'horizon_samples', 'horizon_specs', 'initial_state_spec', 'initial_voltage_spec',
    'loop_specs', 'quantity_specs', 'voltage_limit_specs', 'within_voltage_limits',
]

SAMPLE_RATE_HZ = 10000.0
"""Default sample rate of the loop in lockstep [Hz], that of the core presets."""

REALTIME_SAMPLE_RATE_HZ = 1000.0
"""Default sample rate of the loop in real time [Hz], what two cores hold (docs/safety.md)."""

INITIAL_VOLTAGE = PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude']
"""Default rest voltage [V]: where the paper's test drive starts, 15 V."""

DIAGNOSTICS_PERIOD_S = 1.0
"""Default period of the health reports on ``/diagnostics`` [s]."""


class ParameterError(Exception):
    """Start-up parameters that a node refuses: ``reason`` in one line, for ``logger_name``."""

    def __init__(self, reason, logger_name='hvi_ros'):
        super().__init__(' '.join(str(reason).split()))
        self.logger_name = logger_name


_UNIT = re.compile(r'\[([^\[\]]*)\]')


def _kind(default):
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'integer'
    if isinstance(default, float):
        return 'double'
    if isinstance(default, str):
        return 'string'
    if isinstance(default, tuple) and all(isinstance(value, str) for value in default):
        # The empty tuple too: every double array of the package has a default.
        return 'string_array'
    if isinstance(default, tuple) and all(isinstance(value, float) for value in default):
        return 'double_array'
    raise TypeError(f'unsupported parameter default {default!r}')


def _is_number(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class ParamSpec:
    """
    One parameter of a node; the Python type of its default sets the ROS type.

    Parameters
    ----------
    name : str
        Parameter name.
    default : float or int or bool or str or tuple of float or tuple of str
        A tuple of strings, or ``()``, is a string array.
    description : str
        What it is, with the unit in brackets, e.g. ``'[V]'``.
    low, high : float or int, optional
        Inclusive range; None leaves that side open.
    read_only : bool, optional
        True if it cannot change while the node runs.
    choices : tuple of str, optional
        Accepted values of a string parameter.
    finite : bool, optional
        False if a double may be infinite.
    parse : callable, optional
        Further check of a string; raises ``ValueError`` with the reason.
    derive : tuple, optional
        ``(function, names)``: the default is ``function(values)`` of the parameters
        ``names``, as the node starts with them; ``default`` is its value in lockstep at
        10 kHz, for the docs.

    """

    name: str
    default: object
    description: str
    low: object = None
    high: object = None
    read_only: bool = False
    choices: tuple = ()
    finite: bool = True
    parse: object = None
    derive: tuple = ()

    @property
    def kind(self):
        """ROS type: ``'double'``, ``'integer'``, ``'bool'``, ``'string'`` or an array kind."""
        return _kind(self.default)

    @property
    def unit(self):
        """Return the unit: what the description has in brackets, e.g. ``'V'``."""
        match = _UNIT.search(self.description)
        return match.group(1) if match else ''

    @property
    def declared_default(self):
        """Return the default in the form ``declare_parameter`` takes."""
        if self.kind == 'string_array' and not self.default:
            # rclpy cannot infer a type from an empty list: declare by type.
            return Parameter.Type.STRING_ARRAY
        return list(self.default) if self.kind.endswith('_array') else self.default

    def descriptor(self):
        """Return the ROS descriptor; doubles are dynamically typed, so YAML may say ``p: 1``."""
        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         read_only=self.read_only)
        kind = self.kind
        if kind in ('double', 'double_array'):
            descriptor.dynamic_typing = True
        if kind == 'double' and (self.low is not None or self.high is not None):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=-math.inf if self.low is None else float(self.low),
                to_value=math.inf if self.high is None else float(self.high), step=0.0)]
        if kind == 'integer' and (self.low is not None or self.high is not None):
            # IntegerRange needs finite bounds: the int64 limits stand for none.
            descriptor.integer_range = [IntegerRange(
                from_value=-2 ** 63 if self.low is None else int(self.low),
                to_value=2 ** 63 - 1 if self.high is None else int(self.high), step=1)]
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(self.choices)
        return descriptor

    def check(self, value):
        """
        Return a value in its Python type (float for a double, tuple for an array).

        Raises ``ValueError`` with the reason if the type, range or choice is wrong.
        """
        kind = self.kind
        if kind == 'double':
            return self._in_range(self._double(self.name, value))
        if kind == 'double_array':
            if not isinstance(value, (list, tuple)) and not hasattr(value, 'tolist'):
                raise ValueError(f'{self.name} must be an array of numbers, got {value!r}')
            return tuple(self._double(f'{self.name}[{k}]', item)
                         for k, item in enumerate(list(value)))
        if kind == 'string_array':
            if value is None:
                return ()
            if not isinstance(value, (list, tuple)) or not all(
                    isinstance(item, str) for item in value):
                raise ValueError(f'{self.name} must be an array of strings, got {value!r}')
            return tuple(value)
        if kind == 'integer':
            if not isinstance(value, int) or isinstance(value, bool):
                raise ValueError(f'{self.name} must be an integer, got {value!r}')
            return self._in_range(value)
        if kind == 'bool':
            if not isinstance(value, bool):
                raise ValueError(f'{self.name} must be true or false, got {value!r}')
            return value
        if not isinstance(value, str):
            raise ValueError(f'{self.name} must be a string, got {value!r}')
        if self.choices:
            require_choice(self.name, value, self.choices)
        if self.parse is not None:
            self.parse(value)
        return value

    def _double(self, name, value):
        if not _is_number(value):
            raise ValueError(f'{name} must be a number, got {value!r}')
        value = float(value)
        if math.isnan(value) or (self.finite and math.isinf(value)):
            raise ValueError(f'{name} must be a finite number, got {value!r}')
        return value

    def _in_range(self, value):
        if self.low is not None and value < self.low:
            raise ValueError(f'{self.name} must be >= {self.low}, got {value!r}')
        if self.high is not None and value > self.high:
            raise ValueError(f'{self.name} must be <= {self.high}, got {value!r}')
        return value


def derived_defaults(specs, time_mode):
    """Return the default of every spec for a node started in ``time_mode`` with no override."""
    values = {spec.name: spec.default for spec in specs if not spec.derive}
    values['time_mode'] = time_mode
    pending = [spec for spec in specs if spec.derive]
    while pending:
        ready = [spec for spec in pending if all(name in values for name in spec.derive[1])]
        if not ready:
            raise TypeError(f'{pending[0].name} derives from an undeclared parameter')
        for spec in ready:
            function, names = spec.derive
            values[spec.name] = function({name: values[name] for name in names})
            pending.remove(spec)
    return values


class NodeParameters:
    """
    Declare a node's parameters and keep its core objects in step with them.

    Until :meth:`load` (for ``deferred``, a managed node, at configure) a change
    is checked against its own spec only, then by ``build`` too. Raises
    :class:`ParameterError` if a start-up value is refused.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    specs : sequence of ParamSpec
        Its parameters.
    build : callable
        ``build(values) -> candidate``; raises ``ValueError`` with the reason.
    apply : callable
        ``apply(candidate, changed)``, called after a change has been stored.
    check_start : callable, optional
        ``check_start(values)``, run on the start-up values only.
    deferred : bool, optional
        True to declare only.

    """

    def __init__(self, node, specs, build, apply, check_start=None, deferred=False):
        self._node = node
        self._specs = {spec.name: spec for spec in specs}
        self._build = build
        self._apply = apply
        self._check_start = check_start
        self._logger_name = node.get_logger().name
        self.values, self.candidate, self.loaded = {}, None, False
        try:
            declared = node.declare_parameters('', [
                (spec.name, spec.declared_default, spec.descriptor())
                for spec in specs if not spec.derive])
            declared += self._declare_derived([spec for spec in specs if spec.derive])
            unset = [Parameter(parameter.name, Parameter.Type.STRING_ARRAY, [])
                     for parameter in declared
                     if parameter.value is None and not self._specs[parameter.name].read_only]
            if unset:
                # An empty string array declared by type has no value yet; one
                # that can change is given [] so that `ros2 param get` shows it.
                node.set_parameters(unset)
        except ParameterException as error:
            raise ParameterError(error, self._logger_name) from None
        if not deferred:
            self.load()
        node.add_pre_set_parameters_callback(self._as_declared_types)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._update)

    def _declare_derived(self, specs):
        """Declare each derived parameter once those it follows are declared."""
        declared, node = [], self._node
        while specs:
            ready = [spec for spec in specs
                     if all(node.has_parameter(name) for name in spec.derive[1])]
            if not ready:
                raise TypeError(f'{specs[0].name} derives from an undeclared parameter')
            for spec in ready:
                function, names = spec.derive
                try:
                    default = function({name: self._value(name) for name in names})
                except (ArithmeticError, TypeError, ValueError):
                    default = spec.default  # the start refuses the bad value it came from
                declared.append(node.declare_parameter(spec.name, default, spec.descriptor()))
                specs.remove(spec)
        return declared

    def load(self):
        """
        Check the current values, build the core objects and return the candidate.

        Raises :class:`ParameterError` with the reason if a value is refused.
        """
        try:
            values = {name: spec.check(self._value(name))
                      for name, spec in self._specs.items()}
            candidate = self._build(dict(values))
            if self._check_start is not None:
                self._check_start(values)
        except ValueError as error:
            raise ParameterError(error, self._logger_name) from None
        self.values, self.candidate, self.loaded = values, candidate, True
        return candidate

    def _value(self, name):
        try:
            return self._node.get_parameter(name).value
        except ParameterUninitializedException:
            # A read-only empty string array, declared by type, has no value.
            return None

    def current(self, name):
        """
        Return the checked current value of parameter ``name``, loaded or not.

        Raises :class:`ParameterError` with the reason if the value is refused.
        """
        try:
            return self._specs[name].check(self._value(name))
        except ValueError as error:
            raise ParameterError(error, self._logger_name) from None

    def unload(self):
        """Forget the checked values: changes are checked by their specs only until loaded."""
        self.values, self.candidate, self.loaded = {}, None, False

    def _as_declared_types(self, parameters):
        converted = []
        for parameter in parameters:
            spec = self._specs.get(parameter.name)
            kind = None if spec is None else spec.kind
            if kind == 'double' and parameter.type_ == Parameter.Type.INTEGER:
                parameter = Parameter(parameter.name, Parameter.Type.DOUBLE,
                                      float(parameter.value))
            elif kind == 'double_array' and parameter.type_ == Parameter.Type.INTEGER_ARRAY:
                parameter = Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY,
                                      [float(value) for value in parameter.value])
            converted.append(parameter)
        return converted

    def _candidate_values(self, parameters):
        values = dict(self.values)
        for parameter in parameters:
            spec = self._specs.get(parameter.name)
            if spec is not None:
                values[parameter.name] = spec.check(parameter.value)
        return values

    def _validate(self, parameters):
        if not any(parameter.name in self._specs for parameter in parameters):
            return SetParametersResult(successful=True)
        try:
            values = self._candidate_values(parameters)
            if self.loaded:
                self._build(values)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _update(self, parameters):
        changed = frozenset(parameter.name for parameter in parameters
                            if parameter.name in self._specs)
        if not changed or not self.loaded:
            return
        self.values = self._candidate_values(parameters)
        self._apply(self._build(dict(self.values)), changed)
        self._node.get_logger().info('parameters changed: ' + ', '.join(
            f'{name}={self.values[name]!r}' for name in sorted(changed)))


def _default_rate(values):
    return SAMPLE_RATE_HZ if values['time_mode'] == 'lockstep' else REALTIME_SAMPLE_RATE_HZ


_SAMPLE_RATE = ParamSpec('sample_rate_hz', SAMPLE_RATE_HZ,
                         'Sample rate of the loop; the same on every node; default '
                         f'{SAMPLE_RATE_HZ:g} in lockstep, {REALTIME_SAMPLE_RATE_HZ:g} in real '
                         'time [Hz]', low=1.0, high=1e6, read_only=True,
                         derive=(_default_rate, ('time_mode',)))

# A node started on its own serves a real stage and takes ordinary
# (volatile) publishers; the simulation's params file and launch file choose
# lockstep.
_TIME_MODE = ParamSpec('time_mode', 'realtime',
                       'realtime: a sample per deadline of the steady clock, as on a real stage; '
                       'triggered: a sample per message of the trigger input (a clock where there '
                       'is none); lockstep: one sample per message, /clock from plant_simulator, '
                       "as the simulation's params file and launch file set it [-]",
                       read_only=True, choices=TIME_MODES)

REALTIME_ONLY = ParamSpec('time_mode', 'realtime',
                          'The node runs in real time only: timers on the node clock [-]',
                          read_only=True, choices=('realtime',))
"""``time_mode`` of a node that runs in real time only."""

_FOLLOW_CLOCK = ParamSpec('follow_clock', True,
                          'Lockstep: set use_sim_time, so that the node clock follows /clock; '
                          'false saves a /clock callback per sample [-]', read_only=True)

_DIAGNOSTICS_PERIOD = ParamSpec(
    'diagnostics_period_s', DIAGNOSTICS_PERIOD_S,
    'Period of the health reports on /diagnostics, steady time; 0 = none [s]',
    low=0.0, read_only=True)

_CPU_AFFINITY = ParamSpec('cpu_affinity', '',
                          "CPUs the process runs on, e.g. '1' or '0,2-3'; empty = all [-]",
                          read_only=True, parse=parse_cpu_list)

_REALTIME_PRIORITY = ParamSpec(
    'realtime_priority', 0, 'SCHED_FIFO priority of the process, 1-99; 0 = normal scheduler [-]',
    low=0, high=MAX_PRIORITY, read_only=True)


def loop_specs(time_mode=_TIME_MODE, follow_clock=True):
    """
    Return the specs every node of the loop ends its table with.

    ``sample_rate_hz``, ``time_mode`` (:data:`REALTIME_ONLY` for a node without
    lockstep, or a timing name: the node's default timing), ``follow_clock`` (unless
    ``follow_clock`` is False), ``diagnostics_period_s``, ``cpu_affinity`` and
    ``realtime_priority``.
    """
    if isinstance(time_mode, str):
        time_mode = replace(_TIME_MODE, default=time_mode)
    return (_SAMPLE_RATE, time_mode, *((_FOLLOW_CLOCK,) if follow_clock else ()),
            _DIAGNOSTICS_PERIOD, _CPU_AFFINITY, _REALTIME_PRIORITY)


def horizon_specs(prefix, what, default_samples=1.0):
    """
    Return the specs ``<prefix>_samples`` and ``<prefix>_horizon_s`` of a look-ahead.

    Lockstep counts the loop's delay in samples, real time as a latency; ``what``
    names it in the descriptions, ``default_samples`` is the default.
    """
    return (
        ParamSpec(f'{prefix}_samples', float(default_samples),
                  f'Lockstep: {what}; 0 = none [samples]', low=0.0, high=MAX_PREDICTION_HORIZON),
        ParamSpec(f'{prefix}_horizon_s', default_samples / SAMPLE_RATE_HZ,
                  f'Real time: {what}, as a time (at most {MAX_PREDICTION_HORIZON:g} samples '
                  'at sample_rate_hz); 0 = none [s]', low=0.0),
    )


def horizon_samples(values, prefix):
    """
    Return the horizon ``prefix`` of the time mode of checked ``values`` in samples.

    Raises ``ValueError`` if it is longer than ``MAX_PREDICTION_HORIZON`` samples.
    """
    if values['time_mode'] == 'lockstep':
        return values[f'{prefix}_samples']
    samples = values[f'{prefix}_horizon_s'] * values['sample_rate_hz']
    if samples > MAX_PREDICTION_HORIZON:
        raise ValueError(f'{prefix}_horizon_s is {samples:g} samples at sample_rate_hz, more '
                         f'than {MAX_PREDICTION_HORIZON:g}')
    return samples


def bouc_wen_specs(params, role, names=('k_v', 'A', 'beta', 'gamma', 'n', 'y0')):
    """Return the specs of the Bouc-Wen parameters ``names`` of ``role``, defaults ``params``."""
    texts = {
        'k_v': ('Linear gain from voltage to displacement of the {} [m/V], > 0', 0.0),
        'A': ('Bouc-Wen hysteresis slope at z = 0 of the {} [m/V]', None),
        'beta': ('Bouc-Wen shape coefficient beta of the {} [m^(1-n)/V]', None),
        'gamma': ('Bouc-Wen shape coefficient gamma of the {} [m^(1-n)/V]', None),
        'n': ('Bouc-Wen exponent of the {} [-], > 0', 0.0),
        'y0': ('Displacement at zero voltage and zero hysteresis of the {} [m]', None),
    }
    return tuple(ParamSpec(name, float(getattr(params, name)), texts[name][0].format(role),
                           low=texts[name][1]) for name in names)


def quantity_specs(record, names, read_only=()):
    """
    Return the specs of the documented fields ``names`` of a core ``record``.

    A strict bound adds ``', > low'`` to the description: a ROS range is inclusive.
    """
    documented = {item.name: item.metadata for item in quantities(type(record))}

    def spec(name):
        meta = documented[name]
        strict = f', > {meta["low"]:g}' if meta['above'] else ''
        return ParamSpec(name, getattr(record, name), meta['description'] + strict,
                         low=meta['low'], finite=meta['finite'], read_only=name in read_only)

    return tuple(spec(name) for name in names)


def voltage_limit_specs(v_min, v_max, what):
    """Return the specs of ``v_min`` and ``v_max``, the limits of ``what``."""
    return (ParamSpec('v_min', float(v_min), f'Lowest {what} voltage [V], < v_max'),
            ParamSpec('v_max', float(v_max), f'Highest {what} voltage [V], > v_min'))


def initial_voltage_spec(default=INITIAL_VOLTAGE):
    """Return the spec of the read-only ``initial_voltage`` [V], ``default`` by default."""
    return ParamSpec('initial_voltage', float(default),
                     'Voltage the loop rests at before the first sample, from v_min to '
                     'v_max [V]', read_only=True)


def initial_state_spec(role):
    """Return the spec of ``z0``, the identified initial hysteretic state of ``role``."""
    return ParamSpec('z0', 0.0, f'Hysteretic displacement z of the {role} at rest at '
                     'initial_voltage: its initial state, as identified [m]', read_only=True)


def check_voltage_limits(values):
    """Raise ``ValueError`` unless ``v_min < v_max`` in checked ``values``."""
    if not values['v_min'] < values['v_max']:
        raise ValueError(f'need v_min < v_max, got {values["v_min"]!r} and '
                         f'{values["v_max"]!r} V')


def within_voltage_limits(name):
    """Return the check ``check(values)`` that parameter ``name`` lies in ``[v_min, v_max]``."""
    def check(values):
        v_min, v_max, voltage = values['v_min'], values['v_max'], values[name]
        if not v_min <= voltage <= v_max:
            raise ValueError(f'{name} {voltage!r} V is outside [v_min, v_max] = '
                             f'[{v_min!r}, {v_max!r}] V')

    return check


check_initial_voltage = within_voltage_limits('initial_voltage')
"""Check that ``initial_voltage`` lies within ``[v_min, v_max]``."""
