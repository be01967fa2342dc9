"""
Every command in the shell blocks of the README and of docs/ names what exists.

A line of a ``bash``, ``sh``, ``shell`` or ``console`` block is checked
against the package itself: executables against its console scripts, node
options and ``-p name:=value`` against the node's declared parameters
(:func:`hvi_ros.ros.registry.declarations`; a value against choices), the tools' options against
their argparse parsers, launch files and their ``name:=value`` arguments
against the launch files' declarations, ``ros2 lifecycle``, ``ros2
service``, ``ros2 param`` and ``ros2 topic`` lines against the nodes' names,
declared topics and parameters, and ``make`` lines against the
Makefile. A line no check knows fails, unless its command is in
:data:`EXTERNAL` with the reason it is not checked. Self-tests show that a
wrong name fails each check.
"""

import argparse
import ast
import functools
import importlib
from importlib.metadata import entry_points
import importlib.util
from pathlib import Path
import re
import shlex

from hvi_ros.ros.registry import declarations, LOOP_NODES
import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = (ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md')))
SHELL_LANGUAGES = ('bash', 'sh', 'shell', 'console')

EXTERNAL = {
    'cd': "the shell moving between folders of the reader's workspace",
    'mkdir': "creates the reader's colcon workspace",
    'git clone': "the repository's address is the reader's",
    'source': 'sets up the ROS installation or the colcon workspace, outside this package',
    'rosdep install': 'installs what package.xml declares; rosdep reads it, not this test',
    'pip install rosbags': 'rosbags has no rosdep key on every distribution (requirements.txt)',
    'colcon': "colcon's own commands; test/integration/test_install_layout.py builds with it",
}
"""Commands of other tools, by their first words, and why they are not checked."""

GENERIC_PARAMETERS = ('use_sim_time',)
"""Parameters rclpy declares on every node."""

TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')
NODE_OPTIONS = ('-h', '--help', '--executor')
NODE_OPTIONS_WITH_VALUE = ('--executor',)
ROS_ARGUMENTS_WITH_VALUE = ('-p', '--param', '-r', '--remap', '--params-file', '--log-level',
                            '-e', '--enclave')
PARAMETER_SERVICES = ('~/describe_parameters', '~/get_parameter_types', '~/get_parameters',
                      '~/list_parameters', '~/set_parameters', '~/set_parameters_atomically')
TOPIC_OPTIONS_WITH_VALUE = ('-r', '--rate', '-t', '--times', '-w', '--wait-matching-subscriptions',
                            '-p', '--print', '--qos-profile', '--qos-depth', '--qos-history',
                            '--qos-reliability', '--qos-durability', '--keep-alive', '-n',
                            '--node-name', '--field', '--filter', '-l', '--truncate-length',
                            '--window', '-w')


class _ParserFound(BaseException):
    """Stops a tool's ``main`` at its ``parse_args``, carrying the parser."""

    def __init__(self, parser):
        super().__init__(parser.prog)
        self.parser = parser


def _grab_parser(main):
    """Return the argparse parser that ``main`` parses its arguments with."""
    original = argparse.ArgumentParser.parse_args

    def grab(self, *args, **kwargs):
        raise _ParserFound(self)

    argparse.ArgumentParser.parse_args = grab
    try:
        main([])
    except _ParserFound as found:
        return found.parser
    finally:
        argparse.ArgumentParser.parse_args = original
    raise AssertionError(f'{main.__module__}.main parsed no arguments')


def _launch_arguments(path):
    """Return the launch arguments a launch file declares, with their choices (read with ast)."""
    names = {}
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            callee = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(
                node.func, 'id', '')
            if callee == 'DeclareLaunchArgument' and node.args and isinstance(
                    node.args[0], ast.Constant):
                names[node.args[0].value] = None
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(
                node.targets[0], ast.Name):
            target = node.targets[0].id
            try:
                value = ast.literal_eval(node.value)
            except ValueError:
                continue
            entries = ((value,) if target.endswith('_ARGUMENT')
                       else value if target.endswith('ARGUMENTS') else ())
            for entry in entries:
                if isinstance(entry, tuple) and entry and isinstance(entry[0], str):
                    names[entry[0]] = entry[3] if len(entry) > 3 else None
    return names


class Package:
    """What the package has that a command can name."""

    def __init__(self):
        scripts = {entry.name: entry.value for entry in entry_points(group='console_scripts')
                   if entry.value.startswith('hvi_ros.')}
        assert scripts, 'the package is not installed: no hvi_ros console scripts'
        self.tools = {name: value for name, value in scripts.items()
                      if not value.startswith('hvi_ros.nodes.')}
        self.nodes = sorted(set(scripts) - set(self.tools))
        self.parameters = {}  # executable -> {name: ParamSpec}
        self.node_names = {}  # node name -> executables
        self.topics = {}  # topic name without namespace -> interfaces
        self.services = {}  # node name -> {service: interface}
        for exe in self.nodes:
            specs, topics = (list(rows) for rows in declarations(exe))
            if exe == 'one_process':
                for name in LOOP_NODES:
                    specs += declarations(name)[0]
            self.parameters[exe] = {spec.name: spec for spec in specs}
            if exe == 'one_process':
                continue
            node = exe
            self.node_names.setdefault(node, set()).add(exe)
            served = self.services.setdefault(node, {})
            for spec in topics:
                for name in (part.strip() for part in spec.name.split(',')):
                    if spec.direction == 'serves':
                        served[name] = spec.interface
                    elif spec.direction in ('publishes', 'subscribes'):
                        self.topics.setdefault(name.lstrip('/'), set()).add(spec.interface)
        self.tool_options = {}
        for name, value in self.tools.items():
            module, function = value.split(':')
            parser = _grab_parser(getattr(importlib.import_module(module), function))
            self.tool_options[name] = set(parser._option_string_actions)
        self.launch = {path.name: _launch_arguments(path)
                       for path in sorted((ROOT / 'launch').glob('*.launch.py'))}
        makefile = (ROOT / 'Makefile').read_text()
        self.make_targets = set(re.findall(r'^([A-Za-z][\w.-]*)\s*:(?!=)', makefile, re.M))
        self.make_variables = set(re.findall(r'^([A-Z_]+)\s*[?:]?=', makefile, re.M))
        self.declared = {name for specs in self.parameters.values() for name in specs}

    def parameters_of(self, node_name):
        """Return the parameter names of every executable that runs that node."""
        names = set(GENERIC_PARAMETERS)
        for exe in self.node_names.get(node_name, ()):
            names.update(self.parameters[exe])
        return names

    def is_lifecycle(self, node_name):
        """Return whether the node serves the lifecycle services (or starts by autostart)."""
        return ('~/change_state' in self.services.get(node_name, {})
                or 'autostart' in self.parameters_of(node_name))


@functools.lru_cache(maxsize=None)
def package():
    """Return the :class:`Package`, read once."""
    return Package()


def shell_commands(text):
    """
    Yield the commands of the shell blocks of a Markdown text.

    Parameters
    ----------
    text : str
        The Markdown.

    Yields
    ------
    tuple of (int, str)
        Line number of the command's first line, and the command with its
        continuation lines joined.

    """
    language, pending, start = None, '', 0
    for number, line in enumerate(text.splitlines(), 1):
        fence = re.match(r'^\s*```\s*(\S*)', line)
        if fence:
            language = None if language is not None else fence.group(1)
            continue
        if language not in SHELL_LANGUAGES:
            continue
        if not pending:
            start = number
        if line.rstrip().endswith('\\'):
            pending += line.rstrip()[:-1] + ' '
            continue
        command = (pending + line).strip()
        pending = ''
        if command and not command.startswith('#'):
            yield start, command


def _split(command):
    """Split a command line into simple commands (at ``&&``, ``||``, ``;``, ``|``)."""
    lexer = shlex.shlex(command, posix=True, punctuation_chars=';&|')
    lexer.whitespace_split = True
    lexer.commenters = '#'
    words, commands = [], []
    for token in lexer:
        if token in (';', '&&', '||', '|', '&'):
            commands.append(words)
            words = []
        else:
            words.append(token)
    commands.append(words)
    return [words for words in commands if words]


def check_command(command, pkg=None):
    """
    Return what a documented command names that does not exist.

    Parameters
    ----------
    command : str
        One command line of a shell block.
    pkg : Package, optional
        What exists; defaults to this package.

    Returns
    -------
    list of str
        The problems; empty if every name exists or the command is exempt.

    """
    pkg = pkg or package()
    problems = []
    for words in _split(command):
        while words and re.match(r'^[A-Z_][A-Z0-9_]*=', words[0]):
            words = words[1:]
        if words:
            problems += _check_words(words, pkg)
    return problems


def _external(words):
    for prefix in EXTERNAL:
        if words[:len(prefix.split())] == prefix.split():
            return True
    return False


def _check_words(words, pkg):
    head = words[0]
    if _external(words):
        return []
    if head == 'make':
        return _check_make(words[1:], pkg)
    if head == 'cp':
        return _check_figure_copy(words[1:])
    if words[:3] == ['ros2', 'run', 'hvi_ros'] and len(words) > 3:
        return _check_run(words[3], words[4:], pkg)
    if words[:3] == ['ros2', 'launch', 'hvi_ros'] and len(words) > 3:
        return _check_launch(words[3], words[4:], pkg)
    if head == 'ros2' and len(words) > 1 and words[1] in _ROS2:
        return _ROS2[words[1]](words[2:], pkg)
    if head.startswith('.venv/bin/'):
        head = head[len('.venv/bin/'):]
    if head in ('python', 'python3'):
        return _check_python(words[1:])
    if head in pkg.nodes or head in pkg.tools:
        return _check_run(head, words[1:], pkg)
    return [f'no check knows the command {" ".join(words)!r}: check it here or list it in '
            'EXTERNAL with the reason']


def _check_make(args, pkg):
    problems = []
    for arg in args:
        if '=' in arg:
            if arg.split('=', 1)[0] not in pkg.make_variables:
                problems.append(f'make: the Makefile has no variable {arg.split("=")[0]}')
        elif arg not in pkg.make_targets:
            problems.append(f'make: the Makefile has no target {arg}')
    return problems


def _check_figure_copy(args):
    # The only copy the docs show: a figure of make demo into docs/figures/.
    from hvi_ros.experiment.design import EXPERIMENT_ROWS
    figures = {'identification', *EXPERIMENT_ROWS}
    if len(args) != 2 or not args[0].startswith('results/figures/'):
        return [f'cp: no check knows {" ".join(args)!r}']
    source, target = Path(args[0]), ROOT / args[1] / Path(args[0]).name
    problems = [] if source.stem in figures else [f'make demo draws no figure {source.name}']
    return problems + ([] if target.exists() else [f'cp: {target.relative_to(ROOT)} is not '
                                                   'committed'])


def _check_python(args):
    if args[:1] == ['-m'] and len(args) > 1:
        if args[1] == 'pytest':
            return [f'pytest: no such path {path}' for path in args[2:]
                    if not path.startswith('-') and not (ROOT / path.split('::')[0]).exists()]
        if importlib.util.find_spec(args[1]) is None:
            return [f'python -m: no module {args[1]}']
        return []
    if args and args[0].endswith('.py'):
        return [] if (ROOT / args[0]).exists() else [f'python: no script {args[0]}']
    return [f'python: no check knows {" ".join(args)!r}']


def _check_run(exe, args, pkg):
    if exe in pkg.tools:
        problems = []
        for arg in args:
            option = arg.split('=', 1)[0]
            if option.startswith('-') and option not in pkg.tool_options[exe]:
                problems.append(f'{exe} has no option {option}')
        return problems
    if exe not in pkg.nodes:
        return [f'the package has no executable {exe}']
    problems, ros, index = [], False, 0
    specs = pkg.parameters[exe]
    while index < len(args):
        arg = args[index]
        if arg == '--ros-args':
            ros = True
        elif not ros:
            allowed = NODE_OPTIONS + (('--nodes',) if exe == 'one_process' else ())
            if arg not in allowed:
                problems.append(f'{exe} takes no option {arg} before --ros-args')
            elif arg == '--executor':
                index += 1
                from hvi_ros.ros.executors import EXECUTORS
                if index >= len(args) or args[index] not in EXECUTORS:
                    problems.append(f'{exe}: --executor takes one of {", ".join(EXECUTORS)}')
            elif arg == '--nodes':
                index += 1
                problems += [f'one_process --nodes: no node {name}'
                             for name in args[index].split(',') if name not in LOOP_NODES]
        elif arg in ('-p', '--param'):
            index += 1
            name, _, value = args[index].partition(':=')
            problems += _check_parameter(exe, name, value, specs, pkg)
        elif arg in ROS_ARGUMENTS_WITH_VALUE:
            index += 1
        elif arg.startswith('-'):
            problems.append(f'{exe}: unknown ROS argument {arg}')
        index += 1
    return problems


def _check_parameter(where, name, value, specs, pkg):
    if name in GENERIC_PARAMETERS:
        return []
    if name not in specs:
        return [f'{where} has no parameter {name}']
    choices = getattr(specs[name], 'choices', None)
    if choices and value and value not in choices:
        return [f'{where}: {name} is one of {", ".join(choices)}, not {value}']
    return []


def _check_launch(file, args, pkg):
    if file not in pkg.launch:
        return [f'the package has no launch file {file}']
    problems = []
    for arg in args:
        if arg in ('--show-args', '-s', '--show-arguments'):
            continue
        name, _, value = arg.partition(':=')
        if ':=' not in arg or name not in pkg.launch[file]:
            problems.append(f'{file} declares no argument {name}')
        elif pkg.launch[file][name] is not None and value not in pkg.launch[file][name]:
            problems.append(f'{file}: {name} is one of {pkg.launch[file][name]}, not {value}')
    return problems


def _node(path, pkg):
    """Return the node name of a fully qualified name, or None if no node has it."""
    name = path.rstrip('/').rsplit('/', 1)[-1]
    return name if name in pkg.node_names else None


def _check_lifecycle(args, pkg):
    if not args or args[0] not in ('set', 'get', 'list', 'nodes'):
        return [f'ros2 lifecycle: no check knows {" ".join(args)!r}']
    if args[0] == 'nodes':
        return []
    node = _node(args[1], pkg) if len(args) > 1 else None
    if node is None or not pkg.is_lifecycle(node):
        return [f'ros2 lifecycle: {args[1:2]} is no lifecycle node of the package']
    if args[0] == 'set' and (len(args) < 3 or args[2] not in TRANSITIONS):
        return [f'ros2 lifecycle set: {args[2:3]} is none of {", ".join(TRANSITIONS)}']
    return []


def _check_service(args, pkg):
    if len(args) < 2 or args[0] not in ('call', 'type', 'info', 'find'):
        return [f'ros2 service: no check knows {" ".join(args)!r}']
    if args[0] == 'find':
        return []
    node_path, _, service = args[1].rpartition('/')
    node = _node(node_path, pkg)
    served = {**pkg.services.get(node, {}),
              **dict.fromkeys(PARAMETER_SERVICES, 'rcl_interfaces/srv/')}
    if node is None or f'~/{service}' not in served:
        return [f'ros2 service: no node of the package serves {args[1]}']
    interface = served[f'~/{service}']
    if args[0] == 'call' and (len(args) < 3 or not args[2].startswith(interface)):
        return [f'ros2 service call {args[1]}: its type is {interface}, not {args[2:3]}']
    return []


def _positionals(args, with_value):
    words, index = [], 0
    while index < len(args):
        if args[index].startswith('-'):
            index += 1 if args[index] in with_value else 0
        else:
            words.append(args[index])
        index += 1
    return words


def _check_topic(args, pkg):
    verbs = ('pub', 'echo', 'hz', 'info', 'bw', 'type', 'delay')
    if not args or args[0] not in verbs:
        return [f'ros2 topic: no check knows {" ".join(args)!r}']
    words = _positionals(args[1:], TOPIC_OPTIONS_WITH_VALUE)
    if not words:
        return [f'ros2 topic {args[0]}: no topic named']
    name = words[0].lstrip('/')
    known = pkg.topics.get(name) or pkg.topics.get(name.rsplit('/', 1)[-1])
    if not known:
        return [f'ros2 topic {args[0]}: no node of the package has the topic {words[0]}']
    wants_type = args[0] == 'pub' or (args[0] == 'echo' and len(words) > 1)
    if wants_type and (len(words) < 2 or words[1] not in known):
        return [f'ros2 topic {args[0]} {words[0]}: its type is {", ".join(sorted(known))}, '
                f'not {words[1:2]}']
    return []


def _check_param(args, pkg):
    if not args or args[0] not in ('set', 'get', 'describe', 'list', 'dump'):
        return [f'ros2 param: no check knows {" ".join(args)!r}']
    node = _node(args[1], pkg) if len(args) > 1 else None
    if node is None:
        return [f'ros2 param: {args[1:2]} is no node of the package']
    if args[0] in ('list', 'dump'):
        return []
    if len(args) < 3:
        return [f'ros2 param {args[0]}: no parameter named']
    specs = {}
    for exe in pkg.node_names[node]:
        specs.update(pkg.parameters[exe])
    value = args[3] if args[0] == 'set' and len(args) > 3 else ''
    return _check_parameter(args[1], args[2], value, specs, pkg)


_ROS2 = {'lifecycle': _check_lifecycle, 'service': _check_service, 'topic': _check_topic,
         'param': _check_param}


def _documented_commands():
    for path in DOCS:
        for number, command in shell_commands(path.read_text()):
            yield pytest.param(command, id=f'{path.relative_to(ROOT)}:{number}')


@pytest.mark.parametrize('command', list(_documented_commands()))
def test_a_documented_command_names_what_exists(command):
    assert check_command(command) == []


def test_every_exemption_is_still_used():
    commands = [command for path in DOCS for _, command in shell_commands(path.read_text())]
    words = [w for command in commands for w in _split(command)]
    unused = [prefix for prefix in EXTERNAL
              if not any(w[:len(prefix.split())] == prefix.split() for w in words)]
    assert unused == []


@pytest.mark.parametrize('path', [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))],
                         ids=lambda path: path.name)
def test_a_doc_opens_with_a_command_block(path):
    lines = path.read_text().splitlines()[:40]
    assert any(re.match(r'^```(' + '|'.join(SHELL_LANGUAGES) + r')\s*$', line)
               for line in lines)


def _tables(text):
    """Return the Markdown tables of a text, each as one string."""
    return [block for block in re.split(r'\n(?!\|)[^\n]*', '\n' + text) if block.strip()]


def test_the_experiment_doc_shows_the_readme_table():
    # Table 1 is in both; the README's copy is checked against what the
    # experiment prints (test_experiment_offline), this one against it.
    lockstep = [table for table in _tables((ROOT / 'README.md').read_text())
                if 'preview of the trajectory' in table]
    assert len(lockstep) == 1
    assert lockstep[0] in _tables((ROOT / 'docs' / 'experiment.md').read_text())


@pytest.mark.parametrize('command, named', [
    ('ros2 run hvi_ros hybrid_controller --ros-args -p no_such_parameter:=1',
     'no parameter no_such_parameter'),
    ('ros2 run hvi_ros hybrid_controller --ros-args -p mode:=fast', 'mode is one of'),
    ('ros2 run hvi_ros no_such_node', 'no executable no_such_node'),
    ('.venv/bin/hybrid_controller --threads', 'no option --threads'),
    ('ros2 run hvi_ros hybrid_controller --executor threaded', '--executor takes'),
    ('ros2 run hvi_ros one_process --nodes plant_simulator,no_node', 'no node no_node'),
    ('ros2 run hvi_ros hvi-identify run1 --no-such-option', 'no option --no-such-option'),
    ('hvi-experiment --fast', 'no option --fast'),
    ('ros2 launch hvi_ros hvi_sim.launch.py no_such_argument:=1', 'no argument no_such'),
    ('ros2 launch hvi_ros no_such.launch.py', 'no launch file'),
    ('ros2 launch hvi_ros hvi_sim.launch.py executor:=threads', 'executor is one of'),
    ('ros2 lifecycle set /bag_recorder configure', 'no lifecycle node'),
    ('ros2 lifecycle set /hybrid_controller start', 'is none of'),
    ('ros2 service call /hybrid_controller/restart std_srvs/srv/Trigger', 'serves'),
    ('ros2 service call /hybrid_controller/reset std_srvs/srv/Empty', 'its type is'),
    ('ros2 topic pub /displacement_setpoints std_msgs/msg/Float64 "{data: 0.0}"', 'no node'),
    ('ros2 topic pub /drive_voltage std_msgs/msg/Float32 "{data: 0.0}"', 'its type is'),
    ('ros2 param set /hybrid_controller no_such_parameter 1', 'no parameter'),
    ('make no_such_target', 'no target'),
    ('make demo NO_SUCH_ARGS=--offline', 'no variable'),
    ('.venv/bin/python -m pytest -q test/no_such_folder', 'no such path'),
    ('curl https://example.com', 'no check knows'),
    ('cp results/figures/hybrid_fast.png docs/figures/', 'no figure hybrid_fast'),
    ('cd ~/ws && ros2 run hvi_ros bag_player --ros-args -p bag:=run1', 'no parameter bag'),
])
def test_the_check_fails_on_a_name_that_does_not_exist(command, named):
    problems = check_command(command)
    assert problems and named in problems[0], problems


@pytest.mark.parametrize('command', [
    'ros2 run hvi_ros hybrid_controller --ros-args -p mode:=pi -r __ns:=/a --params-file x.yaml',
    'ros2 launch hvi_ros hvi_platform.launch.py outer_loop:=true',
    'ros2 lifecycle set /leg_b/hybrid_controller deactivate',
    'ros2 topic echo --no-lost-messages --once /drive_voltage',
    'HVI_BENCH_DOMAIN_ID=111 make bench',
    'cp results/figures/hybrid_predicted.png docs/figures/',
])
def test_the_check_passes_what_exists(command):
    assert check_command(command) == []


def test_shell_blocks_join_continuations_and_skip_other_languages():
    text = ('```bash\nros2 run hvi_ros bag_player \\\n  --ros-args\n# a comment\n```\n'
            '```text\nnot a command\n```\n```yaml\na: 1\n```\n')
    assert list(shell_commands(text)) == [(2, 'ros2 run hvi_ros bag_player    --ros-args')]


def _anchor(heading):
    """Return the anchor GitHub gives a Markdown heading."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower())
    return text.replace(' ', '-')


@pytest.mark.parametrize('path', DOCS, ids=lambda path: path.name)
def test_a_relative_link_names_a_file_and_heading_that_exist(path):
    text = path.read_text()
    problems = []
    for target in re.findall(r'\]\(([^)\s]+)\)', text):
        if re.match(r'^[a-z]+:', target):
            continue
        file, _, anchor = target.partition('#')
        linked = (path.parent / file).resolve() if file else path
        if not linked.exists():
            problems.append(f'{target}: no file {file}')
        elif anchor and linked.suffix == '.md':
            headings = re.findall(r'^#+ (.+)$', linked.read_text(), re.M)
            if anchor not in {_anchor(heading) for heading in headings}:
                problems.append(f'{target}: {file or path.name} has no heading #{anchor}')
    assert problems == []
