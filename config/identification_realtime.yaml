# The identification drive in real time (docs/identification.md): the stack
# driven open loop through the controller, with the datasheet gain
# (0.25 um/V), by a 0.5 Hz sine from 2 V to 130 V; the plant and the reference
# clocked at 100 Hz, the sensor triggered by the displacement and the
# controller by the measurement, as a stage's sensor driver triggers its
# controller; all five in one process (one_process:=true). Each drive then
# reaches the plant before its next sample, also on a loaded machine, so
# that a measurement is paired with the drive that made it. It replaces the
# launch file's params file (the declared defaults stand for everything
# else); record it with record:=true.

/**/plant_simulator:
  ros__parameters:
    time_mode: realtime
    sample_rate_hz: 100.0
    initial_voltage: 2.0

/**/displacement_sensor:
  ros__parameters:
    time_mode: triggered
    sample_rate_hz: 100.0

/**/reference_generator:
  ros__parameters:
    time_mode: realtime
    sample_rate_hz: 100.0
    kind: sine
    amplitude_m: 1.6e-05
    offset_m: 1.65e-05
    frequency_hz: 0.5
    phase_rad: -1.5707963267948966

/**/feedforward_compensator:
  ros__parameters:
    time_mode: realtime
    sample_rate_hz: 100.0

/**/hybrid_controller:
  ros__parameters:
    time_mode: triggered
    sample_rate_hz: 100.0
    mode: open_loop
    k_v: 2.5e-07
    y0: 0.0
    initial_voltage: 2.0
