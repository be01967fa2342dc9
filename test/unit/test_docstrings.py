"""
Check the docstrings: their share of the package, and that the core's document every argument.

The share is measured on the source (module, class, function and attribute
docstrings over all lines). The arguments are checked as python-control's
docstring test does, on the imported objects: a public function's against
its numpydoc Parameters, with a Returns section where the body returns a
value, and a public class's constructor's against its docstring; a public
method needs a docstring, and one line is enough.
"""

import ast
import importlib
import importlib.util
import inspect
from pathlib import Path
import pkgutil
import textwrap

import hvi_ros.core
import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'hvi_ros'

MAX_DOCSTRING_SHARE = 0.30


def _is_string(statement):
    return (isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant)
            and isinstance(statement.value.value, str))


def docstring_lines(source):
    """
    Count the lines of a module's source that belong to docstrings.

    Module, class and function docstrings count, and attribute docstrings:
    a string expression statement right after an assignment.

    Parameters
    ----------
    source : str
        Python source.

    Returns
    -------
    docstring : int
        Lines inside docstrings, quotes included.
    total : int
        All lines.

    """
    lines = set()
    for node in ast.walk(ast.parse(source)):
        body = getattr(node, 'body', None)
        if not isinstance(body, list):
            continue
        strings = []
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) \
                and body and _is_string(body[0]):
            strings.append(body[0])
        strings += [after for before, after in zip(body, body[1:])
                    if isinstance(before, (ast.Assign, ast.AnnAssign)) and _is_string(after)]
        for string in strings:
            lines.update(range(string.lineno, string.end_lineno + 1))
    return len(lines), len(source.splitlines())


def docstring_share(paths):
    """
    Return the fraction of the lines of some files that are docstrings.

    Parameters
    ----------
    paths : iterable of pathlib.Path
        Python files.

    Returns
    -------
    float
        Docstring lines over all lines, 0 for no lines.

    """
    counts = [docstring_lines(path.read_text()) for path in paths]
    total = sum(count[1] for count in counts)
    return sum(count[0] for count in counts) / total if total else 0.0


def test_docstring_lines_counts_every_kind_of_docstring():
    source = textwrap.dedent('''\
        """
        Module.
        """

        X = 1
        """Attribute."""


        class A:
            """Class."""

            y = 2
            """Class attribute,
            on two lines."""

            def f(self):
                """
                Method.

                """
                z = 'not a docstring'
                print(z)
                'nor this, after a call'
                return z
        ''')
    assert docstring_lines(source) == (3 + 1 + 1 + 2 + 4, 24)


def test_the_package_is_at_most_30_percent_docstrings():
    share = docstring_share(sorted(PACKAGE.rglob('*.py')))
    figures = ', '.join(
        f'{folder.name} {docstring_share(sorted(folder.rglob("*.py"))):.0%}'
        for folder in sorted(PACKAGE.iterdir())
        if folder.is_dir() and folder.name != '__pycache__')
    assert share <= MAX_DOCSTRING_SHARE, f'docstrings are {share:.1%} of hvi_ros ({figures})'


def _section(doc, title):
    """Return the lines of a numpydoc section, or None if there is none."""
    lines = inspect.cleandoc(doc).splitlines()
    for start in range(len(lines) - 1):
        if lines[start].strip() == title and set(lines[start + 1].strip()) == {'-'}:
            section = []
            for index in range(start + 2, len(lines)):
                if index + 1 < len(lines) and lines[index + 1].strip() \
                        and set(lines[index + 1].strip()) == {'-'}:
                    break
                section.append(lines[index])
            return section
    return None


def _documented_names(doc):
    names = set()
    for line in _section(doc, 'Parameters') or ():
        if line and not line[0].isspace():
            names.update(name.strip() for name in line.partition(' : ')[0].split(','))
    return names


def _returns_value(function):
    """Tell whether a function's own body has a ``return <value>``."""
    try:
        source = textwrap.dedent(inspect.getsource(function))
    except (OSError, TypeError):
        return False
    definition = ast.parse(source).body[0]
    pending = list(definition.body)
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        pending.extend(ast.iter_child_nodes(node))
    return False


def _arguments(signature, skip_first):
    names = []
    for parameter in list(signature.parameters.values())[1 if skip_first else 0:]:
        prefix = {inspect.Parameter.VAR_POSITIONAL: '*',
                  inspect.Parameter.VAR_KEYWORD: '**'}.get(parameter.kind, '')
        names.append(prefix + parameter.name)
    return names


def _check(name, function, docs, skip_first, constructor=False):
    """Return what the docstrings ``docs`` of a callable miss: arguments, Returns."""
    function = getattr(function, 'py_func', function)
    docs = [doc for doc in docs if doc]
    if not docs:
        return [f'{name}: no docstring']
    try:
        arguments = _arguments(inspect.signature(function), skip_first)
    except (TypeError, ValueError):
        return []
    documented = set().union(*(_documented_names(doc) for doc in docs))
    problems = [f'{name}: argument {argument} not in Parameters'
                for argument in arguments if argument not in documented]
    if not constructor and _returns_value(function) and all(
            _section(doc, 'Returns') is None for doc in docs):
        problems.append(f'{name}: returns a value but has no Returns section')
    return problems


def _constructor(cls):
    """Return the ``__init__`` a class gets from the package, or None."""
    package = cls.__module__.partition('.')[0]
    for base in cls.__mro__[:-1]:
        if '__init__' in vars(base):
            init = vars(base)['__init__']
            module = getattr(init, '__module__', None) or ''
            return init if module.partition('.')[0] == package else None
    return None


def _methods(cls):
    """Return the public methods and properties of a class, with those of its private bases."""
    package = cls.__module__.partition('.')[0]
    bases = [base for base in cls.__mro__
             if base is cls or (base.__name__.startswith('_')
                                and base.__module__.partition('.')[0] == package)]
    members = {}
    for base in reversed(bases):
        members.update(vars(base))
    return {name: value for name, value in members.items() if not name.startswith('_')
            and (inspect.isfunction(value) or isinstance(value, (staticmethod, classmethod,
                                                                 property)))}


def undocumented(module):
    """
    List what the docstrings of a module's public names miss.

    A public function documents every argument under Parameters and has a
    Returns section if it returns a value; a public class documents its
    constructor's arguments, in its own docstring or its constructor's; a
    public method or property has a docstring, one line being enough.

    Parameters
    ----------
    module : module
        An imported module with ``__all__``.

    Returns
    -------
    list of str
        One line per problem; empty if nothing is missing.

    """
    problems = []
    for name in getattr(module, '__all__', ()):
        member = getattr(module, name)
        if inspect.isclass(member):
            if member.__module__ != module.__name__:
                continue
            init = _constructor(member)
            if init is not None:
                problems += _check(name, init, (member.__doc__, init.__doc__), True,
                                   constructor=True)
            for attribute, value in _methods(member).items():
                doc = (value.__func__ if isinstance(value, (staticmethod, classmethod))
                       else value).__doc__
                if not doc:
                    problems.append(f'{name}.{attribute}: no docstring')
        elif callable(member) and getattr(member, '__module__', None) == module.__name__:
            problems += _check(name, member, (member.__doc__,), False)
    return problems


def _core_modules():
    return ['hvi_ros.core'] + [info.name for info in pkgutil.walk_packages(
        hvi_ros.core.__path__, 'hvi_ros.core.')]


@pytest.mark.parametrize('module_name', _core_modules())
def test_every_public_argument_of_the_core_is_documented(module_name):
    assert undocumented(importlib.import_module(module_name)) == []


_SYNTHETIC = '''
"""A module with documentation faults."""

__all__ = ['good', 'missing_argument', 'missing_returns', 'no_docstring', 'Thing', 'Heavy',
           'Weighed']


def good(a, *args, **kwargs):
    """
    Do it.

    Parameters
    ----------
    a, *args : float
        Values.
    **kwargs
        Options.

    Returns
    -------
    float
        The value.

    """
    return a


def missing_argument(a, b):
    """
    Do it.

    Parameters
    ----------
    a : float
        A value.

    """
    print(a, b)


def missing_returns(a):
    """
    Do it.

    Parameters
    ----------
    a : float
        A value.

    """
    def inner():
        return 1
    return a + inner()


def no_docstring():
    pass


class _Base:
    """A private base whose public methods count for its public subclasses."""

    def scaled(self, unit):
        """Return the size in a ``unit``: a method needs no Parameters."""
        return self.size / unit

    def undocumented(self):
        return self.size


class Thing(_Base):
    """
    A thing.

    Parameters
    ----------
    size : float
        Its size.

    """

    def __init__(self, size, colour):
        self.size = size

    def grow(self, factor):
        """Grow by a factor."""
        self.size *= factor

    @property
    def area(self):
        return self.size ** 2


class _Weight:
    """A private base whose constructor its public subclasses inherit."""

    def __init__(self, weight):
        self.weight = weight


class Heavy(_Weight):
    """Its inherited constructor's argument is documented nowhere."""


class Weighed(_Weight):
    """
    Its inherited constructor's argument is documented here.

    Parameters
    ----------
    weight : float
        Its weight.

    """
'''


def test_the_check_finds_missing_arguments_and_returns(tmp_path):
    path = tmp_path / 'synthetic_docs.py'
    path.write_text(_SYNTHETIC)
    spec = importlib.util.spec_from_file_location('synthetic_docs', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert sorted(undocumented(module)) == [
        'Heavy: argument weight not in Parameters',
        'Thing.area: no docstring',
        'Thing.undocumented: no docstring',
        'Thing: argument colour not in Parameters',
        'missing_argument: argument b not in Parameters',
        'missing_returns: returns a value but has no Returns section',
        'no_docstring: no docstring',
    ]
