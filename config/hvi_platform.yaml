# A simulated isolation platform with three piezo legs (a model: see docs/ros.md,
# "Several actuators", and docs/experiment.md, "An outer isolation loop"). Read by
# launch/hvi_platform.launch.py and hvi_ros.ros.platform_description.load_platform.
#
# Each leg runs its own chain in its own namespace, in real time: plant_simulator
# and displacement_sensor (the simulated hardware: on a real platform, the leg's
# amplifier and sensor drivers), feedforward_compensator and hybrid_controller
# (started with autostart false and brought to active by the launch file,
# compensator first), and a reference_generator when the legs run without the outer loop.
# Every node of a leg gets params_file below, then the leg's own params_file
# (its stack and the model identified from it). The platform namespace holds the
# outer loop (payload_simulator, isolation_controller) and one bag_recorder for
# every leg. Paths are relative to this file.

platform:
  namespace: /platform
  params_file: platform/common.yaml
  legs:
    - name: leg_a
      namespace: /leg_a
      params_file: platform/leg_a.yaml
    - name: leg_b
      namespace: /leg_b
      params_file: platform/leg_b.yaml
    - name: leg_c
      namespace: /leg_c
      params_file: platform/leg_c.yaml
  outer_loop:
    params_file: platform/outer_loop.yaml
