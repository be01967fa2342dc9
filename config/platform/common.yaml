# Parameters every node of the example platform gets before its leg's file, SI units.
#
# Real time at 100 Hz: a leg is four rclpy processes, and on a 2-core machine
# twelve of them (three legs) plus the outer loop use about a core and a half at
# that rate (rclpy spends a few tenths of a millisecond of CPU per callback).
# The PI gains are set for that rate (the defaults are for 10 kHz). Every leg
# rests at 75 V, mid-stroke, and its supervised nodes park there.
#
# The values every node shares are repeated under each node's key: with a
# /** key, the -p rules of a command line would join that key and lose to
# every /**/<node> key after it (see hvi_ros.ros.config_file).

/**/plant_simulator:
  ros__parameters:
    # The platform runs in real time (the supervised legs park at 75 V) [-]
    time_mode: realtime
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Voltage the legs rest at before the first sample [V]
    initial_voltage: 75.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0

/**/displacement_sensor:
  ros__parameters:
    # The platform runs in real time (the supervised legs park at 75 V) [-]
    time_mode: realtime
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0

/**/reference_generator:
  ros__parameters:
    # The platform runs in real time (the supervised legs park at 75 V) [-]
    time_mode: realtime
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0

/**/feedforward_compensator:
  ros__parameters:
    # In real time, one feedforward per setpoint (triggered) [-]
    time_mode: triggered
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Voltage the legs rest at before the first sample [V]
    initial_voltage: 75.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0
    # No setpoint prediction: in real time here the plant shows a drive within
    # a sample, and predicting from jittered setpoints adds more error than it
    # removes [s]
    prediction_horizon_s: 0.0
    # Rate of the parking ramp [V/s]
    max_slew_rate: 1000.0
    # Voltage of the parking ramp and while inactive [V]
    rest_voltage: 75.0

/**/hybrid_controller:
  ros__parameters:
    # The platform runs in real time (the supervised legs park at 75 V) [-]
    time_mode: realtime
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Voltage the legs rest at before the first sample [V]
    initial_voltage: 75.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0
    # Proportional gain on the error in volts [-]
    p: 0.2
    # Integral gain [1/s]: 0.2 per sample at 100 Hz
    i: 20.0
    # Age of the measurement against the newest setpoint: about a sample in
    # real time here [s]
    measurement_delay_s: 0.01
    # Largest rate of change of the drive, also the parking ramp [V/s]
    max_slew_rate: 1000.0
    # Voltage of the parking ramp and while inactive [V]
    rest_voltage: 75.0
    # Age beyond which an input is stale: five samples [s]
    sensor_timeout_s: 0.05
    # Time the measurement may stay lost before the leg parks [s]
    fault_timeout_s: 0.5
    # Loop faults (docs/safety.md): a leg follows the outer loop's commands of up to
    # 5 um (19 V) at up to 4 Hz (25 samples per period) a few samples late, so its
    # tracking error may reach the default band of 5 V and cycle within 40 samples;
    # a band beyond the command and cycles of at most 10 samples judge the leg's own
    # oscillation only [V]
    oscillation_band_v: 20.0
    # Longest period of a limit cycle [samples]
    oscillation_period_samples: 10.0
    # Smallest error change of a reversal: three times the 4.8 V by which the fastest
    # command moves per sample, which a jitter of the measurement's age turns into
    # alternating changes of the error [V]
    chatter_step_v: 15.0

/**/payload_simulator:
  ros__parameters:
    # The platform runs in real time (the supervised legs park at 75 V) [-]
    time_mode: realtime
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0

/**/isolation_controller:
  ros__parameters:
    # The platform runs in real time (the supervised legs park at 75 V) [-]
    time_mode: realtime
    # Sample rate of every leg and of the outer loop [Hz]
    sample_rate_hz: 100.0
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0
    # Latency from a command to the legs' motion at the mounts, across which the
    # floor is predicted: what hvi-isolation measures here, about 1.8 samples [s]
    latency_s: 0.018

# Recovery itself is opt-in: recover:=true of the launch, or -p recover:=true.
/**/platform_supervisor:
  ros__parameters:
    # Recoveries of one leg before it is left down [-]
    max_recoveries: 3
    # Time the stale input must arrive without a gap before a recovery [s]
    fresh_for_s: 1.0
    # Gap that makes the watched input stale again: ten samples at 100 Hz [s]
    input_timeout_s: 0.1
    # Period of the health reports on /diagnostics [s]
    diagnostics_period_s: 1.0
