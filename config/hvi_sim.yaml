# Parameters of the hvi_ros simulation nodes, SI units (REP 103).
/**:
  ros__parameters: {}
