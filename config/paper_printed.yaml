# The Bouc-Wen set printed in the paper's Section 5, in SI units:
#   k_v = 0.148 um/V, A = -0.774, beta = 0.1583, gamma = 0.042, n = 1.51
#   (micrometre-based units; beta and gamma scale by 1e-6^(1 - n)).
#
# It is here for reproducing the paper's equations, as both the simulated plant
# and the controller's model, with the reference scaled to the paper's k_v so
# that the linear drive is the paper's 60 Hz, 15-105 V test. Load it after the
# defaults:
#   --params-file hvi_sim.yaml --params-file paper_printed.yaml
# and add calibrated_plant.yaml after it to run the printed model on the
# calibrated plant instead.
#
# It CANNOT be used with the inverse compensator (method: inverse): its loop is
# not monotone. Right after a voltage reversal dz/dv = A - (beta + gamma)|z|^n
# reaches about -2.1 um/V while k_v is 0.148 um/V, so the output falls while
# the voltage rises (smallest dy/dv over 0-150 V: about -2.0 um/V). No stack
# behaves like that, and no voltage gives a displacement uniquely: the
# inverse does not exist, and feedforward_compensator refuses the set with
# that reason. The paper's own observer (method: paper) runs with it. Its
# 0-90 V loop is also wider (max |z| 3.5 um) than Table 1's 2.813 um, which is
# why the default plant is calibrated instead (calibrated_plant.yaml).

/**/plant_simulator:
  ros__parameters:
    k_v: 1.4799999999999998e-07
    A: -7.74e-07
    beta: 181.75271828295655
    gamma: 48.22245210286908
    n: 1.51
    y0: 0.0

/**/feedforward_compensator:
  ros__parameters:
    method: paper
    k_v: 1.4799999999999998e-07
    A: -7.74e-07
    beta: 181.75271828295655
    gamma: 48.22245210286908
    n: 1.51
    y0: 0.0

/**/hybrid_controller:
  ros__parameters:
    k_v: 1.4799999999999998e-07
    y0: 0.0

/**/reference_generator:
  ros__parameters:
    # k_v (60 V - 45 V cos(2 pi 60 t)) + y0 with the printed k_v
    amplitude_m: 6.659999999999999e-06
    offset_m: 8.879999999999998e-06
