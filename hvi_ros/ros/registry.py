"""
The package's node executables, listed once.

``setup.py`` (console scripts), :mod:`hvi_ros.nodes.entry_points`, ``one_process``, the
graph launcher and the params-file and node-reference generators read these tuples. Each
name is a module of :mod:`hvi_ros.nodes`; a stage's class is the name in CamelCase
(``hybrid_controller`` -> ``HybridController``). This module imports nothing of the
package at its top, so ``setup.py`` can run it.
"""

import importlib

__all__ = ['LOOP_NODES', 'NODE_EXECUTABLES', 'PLATFORM_NODES', 'TOOL_NODES', 'declarations',
           'node_module', 'stage_class']

LOOP_NODES = ('plant_simulator', 'displacement_sensor', 'reference_generator',
              'feedforward_compensator', 'hybrid_controller')
"""The simulated loop, in the graph's start order."""

PLATFORM_NODES = ('payload_simulator', 'isolation_controller')
"""The example isolation platform's outer loop."""

TOOL_NODES = ('identification', 'bag_recorder', 'bag_player', 'one_process', 'platform_supervisor')
"""Nodes that work on the loop's topics and bags, the one-process runner, the legs' supervisor."""

NODE_EXECUTABLES = LOOP_NODES + PLATFORM_NODES + TOOL_NODES
"""Every node executable."""


def _class_name(name):
    return ''.join(word.title() for word in name.split('_'))


def node_module(name):
    """
    Import the module of a node executable.

    Parameters
    ----------
    name : str
        One of :data:`NODE_EXECUTABLES`.

    Returns
    -------
    module
        ``hvi_ros.nodes.<name>``, imported by name: the nodes are a layer above this one.

    """
    if name not in NODE_EXECUTABLES:
        raise ValueError(f'{name!r} is not a node executable of hvi_ros')
    return importlib.import_module(f'hvi_ros.nodes.{name}')


def declarations(name):
    """
    Return what an executable declares: its parameters and its topics and services.

    Parameters
    ----------
    name : str
        One of :data:`NODE_EXECUTABLES`.

    Returns
    -------
    tuple
        ``(parameters, interfaces)``: ParamSpec and TopicSpec rows, from a stage's class
        declarations, or from the ``PARAMETERS`` and ``TOPICS`` of a tool's module.

    """
    stage = stage_class(name)
    if stage is not None:
        return stage.all_params(), stage.interfaces()
    from hvi_ros.ros.config_file import ALLOW_UNDECLARED  # every node declares it
    module = node_module(name)
    if name == 'one_process':  # no node of its own: its nodes declare theirs
        return module.PARAMETERS, module.TOPICS
    return (*module.PARAMETERS, ALLOW_UNDECLARED), module.TOPICS


def stage_class(name):
    """
    Return the stage class of an executable, or None for a tool that is no stage.

    Parameters
    ----------
    name : str
        One of :data:`NODE_EXECUTABLES`.

    Returns
    -------
    type or None
        Its :class:`~hvi_ros.ros.stage.Stage` subclass.

    """
    found = getattr(node_module(name), _class_name(name), None)
    return found if hasattr(found, 'all_params') else None
