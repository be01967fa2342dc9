"""
Identification node: identify the Bouc-Wen parameters from a bag and hand them out.

At start (``identify_on_start``) and on ``~/identify`` (std_srvs/Trigger) it
runs :func:`hvi_ros.bags.identify_bag` as ``hvi-identify`` does, writes the
same files, serves the offered model as its own parameters and sets it on
``target_nodes`` atomically; a refused model sets nothing. See README.

Exit status 1 if the start identification fails or is refused; with
``exit_when_done``, 0 once it and every target succeeded, else 1.
"""

from functools import partial
import json
import sys
import threading
import time

from hvi_ros.bags import BagError
from hvi_ros.bags.identification_summary import format_summary
from hvi_ros.bags.identify_bag import (
    ALIGNMENTS, DEFAULT_DISPLACEMENT_TOPIC, DEFAULT_VOLTAGE_TOPIC, identify_bag,
    INITIAL_STATE_KEY, PARAM_UNITS, params_file,
)
from hvi_ros.core.identification import IdentificationError
from hvi_ros.files import unwritable_reason, write_files_atomically
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import ParameterError, ParamSpec
from hvi_ros.ros.shutdown import STOP
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import steady_clock
from hvi_ros.ros.usage import TopicSpec
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rcl_interfaces.srv import ListParameters, SetParametersAtomically
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

__all__ = [
    'BagIdentifier', 'IDENTIFIED_PARAMETERS', 'NODE_NAME', 'PARAMETERS', 'SERVED_PARAMETERS',
    'TOPICS', 'main',
]

NODE_NAME = 'identification'

IDENTIFIED_PARAMETERS = ('k_v', 'A', 'beta', 'gamma', 'n', 'y0')
"""The parameters the node identifies, serves and sets on its targets."""

SERVED_PARAMETERS = IDENTIFIED_PARAMETERS + (INITIAL_STATE_KEY,)
"""The results the node serves as its own parameters: the model and its initial state."""

PARAMETERS = (
    ParamSpec('bag_path', '', 'Bag of the identification run: rosbag2 directory, .mcap, '
              '.db3 or ROS 1 .bag [-]'),
    ParamSpec('voltage_topic', DEFAULT_VOLTAGE_TOPIC,
              'Float64 topic of the voltage applied to the stack [V]'),
    ParamSpec('displacement_topic', DEFAULT_DISPLACEMENT_TOPIC,
              'Float64 topic of the measured displacement [m]'),
    ParamSpec('method', 'nls', 'nls: output fit started from the paper method, which it '
              'falls back to if the fit fails; paper: the analytical method only [-]',
              choices=('nls', 'paper')),
    ParamSpec('align', 'stamps', 'Pairing of the samples: stamps = each displacement with '
              'the latest voltage recorded strictly before it (hardware); sequence = voltage k '
              'with displacement k + 1 (bags of a lockstep simulation) [-]',
              choices=ALIGNMENTS),
    ParamSpec('output_params', '', 'ROS 2 parameter file to write with the identified '
              'values; empty = none [-]'),
    ParamSpec('output_report', '', "JSON report to write with both methods' results; "
              'empty = none [-]'),
    ParamSpec('identify_on_start', True, 'Identify from bag_path when the node starts [-]',
              read_only=True),
    ParamSpec('exit_when_done', False, 'Exit after the start identification instead of '
              'serving its results [-]', read_only=True),
    ParamSpec('target_nodes', (), 'Nodes to set the identified values on, e.g. '
              '/feedforward_compensator [-]'),
    ParamSpec('target_timeout_s', 5.0, "Longest wait for each target node's parameter "
              'services and answers [s], > 0', low=0.0),
)
"""Parameters of the node."""

TOPICS = (
    TopicSpec('serves', '~/identify', 'std_srvs/srv/Trigger',
              'Identify again from the current parameters; the answer says whether it and '
              'every target succeeded [-]'),
    TopicSpec('calls', '<target>/list_parameters, <target>/set_parameters_atomically',
              'rcl_interfaces/srv', 'For each of target_nodes: set the identified values '
              'it declares, all at once [-]'),
)
"""Services of the node, for its help text."""

_POLL_S = 0.01


def _check(values):
    if not values['target_timeout_s'] > 0.0:
        raise ValueError(f'target_timeout_s must be > 0 s, got {values["target_timeout_s"]!r}')
    return values


def _one_line(error):
    return ' '.join(str(error).split())


class BagIdentifier(ParameterNode):
    """The identification node; each identification reads the current parameter values."""

    def __init__(self):
        super().__init__(NODE_NAME, PARAMETERS, _check)
        values = self._node_parameters.values
        if values['identify_on_start'] and not values['bag_path']:
            raise ParameterError('bag_path is empty: give the bag to identify from, or set '
                                 'identify_on_start to false', self.get_logger().name)
        self._serving = False
        self._updating = False
        self.add_on_set_parameters_callback(self._guard_results)
        self._busy = threading.Lock()
        self._calls = ReentrantCallbackGroup()
        self.create_service(Trigger, '~/identify', self._on_identify, callback_group=self._calls)
        if values['identify_on_start']:
            self._start_timer = self.create_timer(
                0.0, self._on_start, callback_group=MutuallyExclusiveCallbackGroup(),
                clock=steady_clock())

    def _guard_results(self, parameters):
        if self._updating:
            return SetParametersResult(successful=True)
        for parameter in parameters:
            if parameter.name in SERVED_PARAMETERS:
                return SetParametersResult(
                    successful=False, reason=f'{parameter.name} is an identification result; '
                    'call ~/identify to identify it again')
        return SetParametersResult(successful=True)

    def _on_start(self):
        self._start_timer.cancel()
        identified = succeeded = False
        try:
            identified, succeeded, _ = self.identify()
        finally:
            # Also on an unexpected error, which the executor would swallow.
            if not identified:
                self._finish(1)
            elif self._node_parameters.values['exit_when_done']:
                self._finish(0 if succeeded else 1)

    def _finish(self, exit_code):
        self.exit_code = exit_code
        STOP.request(f'{self.get_name()} is done')

    def _on_identify(self, request, response):
        _, response.success, response.message = self.identify()
        return response

    def identify(self):
        """
        Identify from the bag, write the files, serve the values and set the targets.

        Returns
        -------
        identified : bool
            Whether a model that is not refused was identified (and the files written).
        succeeded : bool
            Whether, in addition, every target node took the values.
        message : str
            What happened, in one line.

        """
        if not self._busy.acquire(blocking=False):
            return False, False, 'an identification is running already'
        try:
            values = dict(self._node_parameters.values)
            unwritable = [reason for reason in (
                unwritable_reason(values[name]) for name in ('output_params', 'output_report')
                if values[name]) if reason]
            if unwritable:
                return self._failure(f'cannot write the results: {"; ".join(unwritable)}')
            try:
                identification = self._identify(values)
            except (BagError, IdentificationError, ValueError) as error:
                return self._failure(f'identification failed: {_one_line(error)}')
            verdict = identification.verdict
            try:
                written = self._write(identification, values)
            except OSError as error:
                return self._failure(f'cannot write the results: {_one_line(error)}')
            for line in format_summary(identification, written).splitlines():
                self.get_logger().info(line)
            if not verdict.accepted:
                return self._failure(
                    f'model refused: {_one_line("; ".join(verdict.reasons))}; nothing was set'
                    + (' and no parameter file written' if values['output_params'] else ''))
            params = verdict.params
            self._serve(params, verdict.z0)
            targets = values['target_nodes']
            failures = [f'{target}: {reason}' for target, reason in
                        ((target, self._set_on(target, params, values['target_timeout_s']))
                         for target in targets) if reason]
            if failures:
                return True, False, 'identified; not set on ' + '; '.join(failures)
            return True, True, 'identified' + (f'; set on {", ".join(targets)}' if targets
                                               else '')
        finally:
            self._busy.release()

    def _failure(self, message):
        self.get_logger().error(message)
        return False, False, message

    def _identify(self, values):
        if not values['bag_path']:
            raise ValueError('bag_path is empty')
        self.get_logger().info(f'identifying from {values["bag_path"]} ({values["method"]}, '
                               f'samples paired by {values["align"]})')
        return identify_bag(values['bag_path'], values['voltage_topic'],
                            values['displacement_topic'], values['method'],
                            progress=self.get_logger().debug, align=values['align'])

    def _write(self, identification, values):
        """Write the parameter file (not of a refused model) and the report; return the paths."""
        contents = {}
        verdict = identification.verdict
        if values['output_params'] and verdict.accepted:
            contents[values['output_params']] = params_file(verdict)
        if values['output_report']:
            contents[values['output_report']] = json.dumps(identification.to_dict(),
                                                           indent=2) + '\n'
        write_files_atomically(contents)
        return list(contents)

    def _serve(self, params, z0):
        # Not read_only: rclpy would then refuse the node itself the next update.
        values = {**params.to_dict(), INITIAL_STATE_KEY: z0}
        self._updating = True
        try:
            if self._serving:
                self.set_parameters([Parameter(name, Parameter.Type.DOUBLE, float(values[name]))
                                     for name in SERVED_PARAMETERS])
            else:
                self.declare_parameters('', [
                    (name, float(values[name]), ParameterDescriptor(
                        description=f'Identified {name} [{PARAM_UNITS[name]}]; a result, '
                        'set only by the identification'))
                    for name in SERVED_PARAMETERS])
                self._serving = True
        finally:
            self._updating = False

    def _set_on(self, target, params, timeout):
        """Set the values on one node; return None, or why they were not set."""
        # One group per target: while it is busy, a thread is still handling an answer.
        group = MutuallyExclusiveCallbackGroup()
        lister = self.create_client(ListParameters, f'{target}/list_parameters',
                                    callback_group=group)
        setter = self.create_client(SetParametersAtomically,
                                    f'{target}/set_parameters_atomically',
                                    callback_group=group)
        try:
            reason = self._request_set(target, lister, setter, params, timeout)
        finally:
            self.destroy_client(lister)
            self.destroy_client(setter)
        if reason:
            self.get_logger().error(f'{target} did not take the identified values: {reason}')
        return reason

    def _request_set(self, target, lister, setter, params, timeout):
        if not (lister.wait_for_service(timeout) and setter.wait_for_service(timeout)):
            return f'no parameter services within {timeout:g} s'
        listed = self._answer(lister, lister.call_async(ListParameters.Request()), timeout)
        if listed is None:
            return f'no answer to list_parameters within {timeout:g} s'
        names = [name for name in IDENTIFIED_PARAMETERS if name in listed.result.names]
        if not names:
            return f'it has none of {", ".join(IDENTIFIED_PARAMETERS)}'
        values = params.to_dict()
        request = SetParametersAtomically.Request(parameters=[
            Parameter(name, Parameter.Type.DOUBLE, float(values[name])).to_parameter_msg()
            for name in names])
        answer = self._answer(setter, setter.call_async(request), timeout)
        if answer is None:
            return f'no answer to set_parameters_atomically within {timeout:g} s'
        if not answer.result.successful:
            return f'refused: {answer.result.reason}'
        self.get_logger().info(f'set {", ".join(names)} on {target}')
        return None

    def _answer(self, client, future, timeout):
        """
        Wait for a service answer that another executor thread takes, and for that thread.

        It schedules the future's callbacks after the answer shows: left running, it
        would meet an executor shut down after exit_when_done. It is done once the
        client's callback group is free again.
        """
        deadline = time.monotonic() + timeout
        while not (future.done() and client.callback_group.can_execute(client)):
            if time.monotonic() > deadline or STOP.requested:
                future.cancel()
                return None
            time.sleep(_POLL_S)
        return future.result()


# Several threads: an identification waits for the answers of its
# targets, which another thread receives.
main = node_main(BagIdentifier, NODE_NAME, __doc__, PARAMETERS, TOPICS,
                 executor_factory=partial(MultiThreadedExecutor, num_threads=3))


if __name__ == '__main__':
    sys.exit(main())
