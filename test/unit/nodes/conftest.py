"""Fixtures of the in-process node tests."""

from hvi_ros.core import _jit
import pytest


@pytest.fixture(autouse=True)
def python_kernels(monkeypatch):
    """Run the nodes' kernels as Python, as their processes do (``run_nodes``)."""
    monkeypatch.setattr(_jit, '_compile', False)
