"""
Named parameter sets: the paper's numbers and the calibrated plant.

The paper's printed Bouc-Wen set is kept for reference only (its loop is
not monotone); the calibrated plant reproduces Table 1's first row.
"""

from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.pi import PIParams
from hvi_ros.core.plant import PlantParams
from hvi_ros.core.references import paper_test_voltage
from hvi_ros.core.sensor import SensorParams

__all__ = [
    'CALIBRATED_HYSTERESIS', 'CALIBRATED_PLANT', 'DEFAULT_PI', 'DEFAULT_SENSOR',
    'PAPER_PRINTED_HYSTERESIS', 'PAPER_TEST', 'paper_test_frequency', 'paper_test_setpoint',
]

PAPER_PRINTED_HYSTERESIS = BoucWenParams.from_micrometres(
    k_v=0.148, A=-0.774, beta=0.1583, gamma=0.042, n=1.51)

CALIBRATED_HYSTERESIS = BoucWenParams(
    k_v=2.641412101523213e-07, A=-7.586408939146315e-08, beta=22.322093149724093,
    gamma=5.9224757567177, n=1.51, y0=0.0)

CALIBRATED_PLANT = PlantParams(
    hysteresis=CALIBRATED_HYSTERESIS, v_min=0.0, v_max=150.0,
    natural_frequency_hz=3000.0, damping_ratio=0.2,
    creep_gain=0.01, creep_time_constant_s=0.5, dt=1e-4)
"""Default plant: calibrated stack, 0-150 V amplifier, 3 kHz mode, 1 % creep."""

DEFAULT_SENSOR = SensorParams(
    noise_rms_m=5e-9, resolution_m=1e-9, bandwidth_hz=20000.0, offset_m=0.0,
    range_min_m=-25e-6, range_max_m=75e-6, seed=0, dt=1e-4)
"""A capacitive micrometer: 5 nm RMS noise, 1 nm steps, 20 kHz bandwidth."""

DEFAULT_PI = PIParams(
    p=0.3, i=5000.0, i_clamp_min=-150.0, i_clamp_max=150.0, u_clamp_min=0.0,
    u_clamp_max=150.0, antiwindup_strategy='back_calculation', dt=1e-4)
"""PI gains of the hybrid controller at 10 kHz (error in volts, eq. 21)."""

PAPER_TEST = {'frequency_hz': 60.0, 'v_mean': 60.0, 'v_amplitude': 45.0, 'cycles': 6}
"""The paper's test drive: 60 Hz, 90 V peak to peak, here around 60 V."""


def paper_test_frequency(rate_hz):
    """
    Return the test's frequency at a sample rate: the paper's samples per cycle at 10 kHz.

    Parameters
    ----------
    rate_hz : float
        Sample rate [Hz].

    Returns
    -------
    float
        Frequency [Hz]: 60 Hz at 10 kHz.

    """
    return PAPER_TEST['frequency_hz'] * rate_hz / 10000.0


def paper_test_setpoint(t, k_v, y0=0.0):
    """
    Return the setpoint of the paper's test, ``k_v v(t) + y0``.

    Parameters
    ----------
    t : array_like
        Time [s].
    k_v, y0 : float
        Gain [m/V] and offset [m] of the desired linear actuator.

    Returns
    -------
    numpy.ndarray
        Setpoint [m].

    """
    return k_v * paper_test_voltage(t) + y0
