"""
Helpers shared by the benchmark scripts of bench/.

The scripts are run as ``python bench/<name>.py``, which puts bench/ on the
import path, so this package is importable as ``benchlib`` without being
installed. It is not part of the hvi_ros package.
"""
