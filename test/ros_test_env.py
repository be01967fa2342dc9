"""
ROS domains and timeouts of the tests that start ROS participants.

Every test module that talks DDS takes its own domain from
:func:`module_domain_id`, so that no two modules of one run ever share one
(a node left over by one module cannot answer another's), and a second run
on the same host keeps apart by starting from another base:
``HVI_TEST_DOMAIN_BASE`` (default 20). Waits are on conditions; their
timeouts only bound a failure, and ``HVI_TEST_TIMEOUT_SCALE`` (default 1)
stretches them on a slow or loaded machine.
"""

import os
from pathlib import Path

__all__ = ['DOMAIN_BASE', 'TIMEOUT_SCALE', 'module_domain_id', 'scaled']

DOMAIN_BASE = int(os.environ.get('HVI_TEST_DOMAIN_BASE', '20'))
"""Domain of the first module that asks for one."""

TIMEOUT_SCALE = float(os.environ.get('HVI_TEST_TIMEOUT_SCALE', '1'))
"""Factor on every timeout of a wait for ROS processes."""

_TEST_ROOT = Path(__file__).resolve().parent
_MARKER = 'module_domain_id(__file__)'
# Domains above 232 have no valid DDS port range with the default port mapping.
_LAST_DOMAIN = 232


def _modules_with_domains():
    return sorted(str(path.relative_to(_TEST_ROOT)) for path in _TEST_ROOT.rglob('test_*.py')
                  if _MARKER in path.read_text())


def module_domain_id(path):
    """
    Return the ROS domain of one test module, different for every module.

    Parameters
    ----------
    path : str
        The module's ``__file__``.

    Returns
    -------
    int
        ``DOMAIN_BASE`` plus the module's place among the test modules that
        ask for a domain, in path order.

    Raises
    ------
    RuntimeError
        If the domain would leave the range DDS supports.

    """
    name = str(Path(path).resolve().relative_to(_TEST_ROOT))
    domain = DOMAIN_BASE + _modules_with_domains().index(name)
    if not 0 <= domain <= _LAST_DOMAIN:
        raise RuntimeError(f'ROS domain {domain} of {name} is outside 0-{_LAST_DOMAIN}: '
                           'lower HVI_TEST_DOMAIN_BASE')
    return domain


def scaled(seconds):
    """
    Return a timeout stretched by ``HVI_TEST_TIMEOUT_SCALE``.

    Parameters
    ----------
    seconds : float
        The timeout on an unloaded machine [s].

    Returns
    -------
    float
        The timeout to use [s].

    """
    return seconds * TIMEOUT_SCALE
