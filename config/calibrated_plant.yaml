# The simulated plant that stands for the paper's isolator (the default of
# plant_simulator), in SI units.
#
# The printed Bouc-Wen set (paper_printed.yaml) has a non-monotone loop and
# does not reproduce Table 1's first row, so the stack is calibrated instead:
# k_v, A, beta and gamma (n = 1.51 as printed) are chosen so that the paper's
# 60 Hz, 15-105 V test drive without control gives Table 1's uncompensated
# error, 2.813 um or 11.2 % non-linearity, with a stack-like loop (flat right
# after a reversal, steeper later; monotone, so the inverse exists). The
# amplifier is 0-150 V, the output mode 3 kHz with 0.2 damping, and creep 1 %
# with a 0.5 s time constant. hvi_ros.core.calibration derives the values.
#
# Overlay it to put the plant back to these values, e.g. after
# paper_printed.yaml to run the printed model on the calibrated plant.

/**/plant_simulator:
  ros__parameters:
    k_v: 2.641412101523213e-07
    A: -7.586408939146315e-08
    beta: 22.322093149724093
    gamma: 5.9224757567177
    n: 1.51
    y0: 0.0
    v_min: 0.0
    v_max: 150.0
    natural_frequency_hz: 3000.0
    damping_ratio: 0.2
    creep_gain: 0.01
    creep_time_constant_s: 0.5
