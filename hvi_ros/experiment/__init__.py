"""
The paper's experiment: identify, compensate, compare (Table 1).

:mod:`~hvi_ros.experiment.design` says what the experiment runs (drives,
rows, the paper's numbers), :mod:`~hvi_ros.experiment.offline` and
:mod:`~hvi_ros.experiment.graph` run it with the offline loop or through the
ROS graph, :mod:`~hvi_ros.experiment.report` scores the runs and writes the
table, :mod:`~hvi_ros.experiment.plots` draws the figures, and
:mod:`~hvi_ros.experiment.cli` is ``hvi-experiment``.
:mod:`~hvi_ros.experiment.calibration` calibrates the simulated plant to the
paper's first row.
"""
