"""Install hvi_ros as an ament_python package."""

from glob import glob
from runpy import run_path

from setuptools import find_packages, setup

PACKAGE_NAME = 'hvi_ros'

# The node executables, listed once in the package (a module that imports nothing).
NODES = run_path('hvi_ros/ros/registry.py')['NODE_EXECUTABLES']

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('share/' + PACKAGE_NAME + '/launch', glob('launch/*.launch.py')),
        ('share/' + PACKAGE_NAME + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE_NAME + '/config/platform', glob('config/platform/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hvi_ros maintainers',
    maintainer_email='hvi-ros@example.com',
    description='Hysteresis linearization of a piezoelectric hybrid vibration isolator.',
    license='Apache-2.0',
    # colcon test runs the suite with pytest only if pytest is a test
    # dependency; setuptools 72 and later ignore tests_require, so colcon
    # would fall back to unittest and run nothing.
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            f'{node} = {PACKAGE_NAME}.nodes.entry_points:{node}' for node in NODES
        ] + [
            f'hvi-identify = {PACKAGE_NAME}.cli.identify:main',
            f'hvi-experiment = {PACKAGE_NAME}.experiment.cli:main',
            f'hvi-isolation = {PACKAGE_NAME}.experiment.isolation_cli:main',
        ],
    },
)
