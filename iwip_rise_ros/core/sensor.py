"""Sensor model: encoder quantisation and Gaussian noise on the pendulum angle; no ROS."""
import numpy as np

from . import equations
from .checks import at_least


class SensorModel:
    """
    Measures the plant: noisy, quantised angles (pendulum and wheel); the wheel speed as is.

    ``noise_std`` [rad] is Gaussian noise on both angles, ``encoder_cpr`` counts per revolution
    (0 disables quantisation). The wheel speed is measured directly (tachometer), unquantised.
    The equations are core.equations.measure and quantise.
    """

    def __init__(self, noise_std: float = 0.0, encoder_cpr: int = 0, seed: int = 0):
        """Validate and seed the noise generator."""
        if int(encoder_cpr) != encoder_cpr or encoder_cpr < 0:
            raise ValueError(f'encoder_cpr must be a non-negative integer, got {encoder_cpr!r}')
        self.noise_std = at_least('noise_std', noise_std)
        self.encoder_cpr = int(encoder_cpr)
        self._rng = np.random.default_rng(seed)

    @property
    def rng(self) -> np.random.Generator:
        """Return the noise generator: two normal draws a measurement when noise_std > 0."""
        return self._rng

    def quantise(self, angle: float) -> float:
        """Round ``angle`` to the encoder's resolution."""
        return equations.quantise(angle, self.encoder_cpr)

    def measure(self, x) -> tuple:
        """Return measured (theta1, theta2, wheel_speed) for plant state ``x``."""
        noise0, noise1 = 0.0, 0.0
        if self.noise_std > 0.0:
            noise0, noise1 = self._rng.normal(0.0, self.noise_std, 2).tolist()
        return equations.measure(float(x[0]), float(x[2]), float(x[3]), noise0, noise1,
                                 self.encoder_cpr)
