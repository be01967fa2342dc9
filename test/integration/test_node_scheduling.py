"""
A node process pinned to a CPU by its ``cpu_affinity`` parameter.

The controller runs in real time in a ROS domain of its own; it logs the
pinning, every thread of the process then has that CPU alone, and SIGINT
still ends it cleanly.
"""

import os
import time

from hvi_ros.ros.graph_processes import NodeProcess, ros_environment
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)


def _allowed_cpus(pid):
    lists = set()
    for tid in os.listdir(f'/proc/{pid}/task'):
        with open(f'/proc/{pid}/task/{tid}/status') as status:
            lists.update(line.split()[1] for line in status
                         if line.startswith('Cpus_allowed_list'))
    return lists


def test_cpu_affinity_pins_every_thread_of_the_node():
    cpu = min(os.sched_getaffinity(0))
    process = NodeProcess('hybrid_controller', ros_environment(DOMAIN_ID), parameters={
        'time_mode': 'realtime', 'sample_rate_hz': 100.0, 'cpu_affinity': str(cpu)})
    try:
        deadline = time.monotonic() + TIMEOUT
        while 'pinned to CPUs' not in process.stderr() and process.returncode is None:
            assert time.monotonic() < deadline, process.stderr()
            time.sleep(0.05)
        assert f'real time: pinned to CPUs {cpu} (' in process.stderr()
        assert _allowed_cpus(process.pid) == {str(cpu)}
        assert process.stop() == 0, process.stderr()
        assert 'Traceback' not in process.stderr()
    finally:
        process.close()
