"""
Tests of the optional CPU affinity and SCHED_FIFO priority of a node process.

What is applied changes the process, so each case runs in a fresh
interpreter. No test gives a real SCHED_FIFO priority (this machine is
shared); the refusal is the real one of a process without CAP_SYS_NICE.
"""

import os
import shutil
import subprocess
import sys
import textwrap

from hvi_ros.ros.parameters import loop_specs
from hvi_ros.ros.scheduling import parse_cpu_list
import pytest


@pytest.mark.parametrize('text, cpus', [
    ('', set()), ('1', {1}), ('0,2-3', {0, 2, 3}), (' 4 , 1-2 ', {1, 2, 4}), ('3-3', {3}),
])
def test_cpu_lists_are_read_as_the_kernel_writes_them(text, cpus):
    assert parse_cpu_list(text) == cpus


@pytest.mark.parametrize('text', ['one', '1-', '3-1', '-2', '1;2', '0x1'])
def test_a_malformed_cpu_list_is_refused_with_the_reason(text):
    with pytest.raises(ValueError, match='cpu_affinity'):
        parse_cpu_list(text)
    (spec,) = [spec for spec in loop_specs() if spec.name == 'cpu_affinity']
    with pytest.raises(ValueError, match='cpu_affinity'):
        spec.check(text)


def _apply(cpu_affinity, priority, prefix=()):
    """Apply in a fresh process; return its log lines and its threads' CPU lists."""
    script = textwrap.dedent(f"""
        import os, threading
        from hvi_ros.ros.scheduling import apply_scheduling

        class Log:
            def info(self, text):
                print('info', text)

            def warning(self, text):
                print('warning', text)

        # A second thread, as the middleware's are.
        threading.Thread(target=threading.Event().wait, daemon=True).start()
        apply_scheduling(Log(), {cpu_affinity!r}, {priority!r})
        for tid in os.listdir('/proc/self/task'):
            with open(f'/proc/self/task/{{tid}}/status') as status:
                print('cpus', [line.split()[1] for line in status
                               if line.startswith('Cpus_allowed_list')][0])
            print('policy', os.sched_getscheduler(int(tid)))
    """)
    result = subprocess.run([*prefix, sys.executable, '-c', script], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return result.stdout.splitlines()


def test_the_process_is_pinned_on_every_thread():
    cpu = min(os.sched_getaffinity(0))
    lines = _apply(str(cpu), 0)
    threads = [line for line in lines if line.startswith('cpus')]
    assert len(threads) >= 2
    assert lines[0] == f'info real time: pinned to CPUs {cpu} ({len(threads)} threads)'
    assert threads == [f'cpus {cpu}'] * len(threads)


def test_an_unknown_cpu_is_refused_in_one_line_and_the_process_runs_on():
    everywhere = _apply('', 0)
    lines = _apply('4095', 0)
    assert lines[0].startswith('warning real time: CPU affinity 4095 refused (Invalid argument)')
    assert lines[0].endswith('running on all of them')
    assert lines[1:] == everywhere


@pytest.mark.skipif(shutil.which('setpriv') is None or os.geteuid() != 0,
                    reason='needs root and setpriv to drop CAP_SYS_NICE')
def test_a_refused_priority_says_why_and_leaves_the_normal_scheduler():
    lines = _apply('', 10, prefix=('setpriv', '--inh-caps=-sys_nice',
                                   '--bounding-set=-sys_nice', '--'))
    assert lines[0] == ('warning real time: SCHED_FIFO priority 10 refused (Operation not '
                        'permitted): it needs CAP_SYS_NICE or an rtprio limit (ulimit -r) of '
                        'at least 10; running with the normal scheduler')
    policies = [line for line in lines if line.startswith('policy')]
    assert len(policies) >= 2 and set(policies) == {f'policy {os.SCHED_OTHER}'}
