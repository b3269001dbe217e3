"""
Which estimate drives a controller: the differentiator's or its own fallback; no ROS.

The rule (``docs/contract.md``, "Lost differentiator"): a controller also estimates
theta1 from ``joint_states`` itself. When ``estimated_joint_states`` lags ``joint_states``
by more than ``estimate_timeout`` (stamps), the fallback drives the controller; the
estimates drive it again once they agree with the fallback within ``handback_tolerance``
for ``handback_time``. :class:`EstimateSource` takes the stamps and estimates of both
streams and returns a :class:`SourceDecision` for each; time is integer ns stamps.
"""
from collections import OrderedDict
from dataclasses import dataclass
from typing import Optional

from .stamps import from_seconds

FALLBACK_KEPT = 256     # fallback estimates kept by stamp, for the hand-back comparison

PRIMARY = 'primary'     # estimated_joint_states drives the controller
FALLBACK = 'fallback'   # the controller's own estimator on joint_states drives it


@dataclass(frozen=True)
class SourceDecision:
    """What to do with one sample of one stream."""

    drive: bool                     # this sample drives the controller (else: skip it)
    switch: Optional[str] = None    # the source switched to this one at this sample
    lag: Optional[int] = None       # with a switch to the fallback: the lag seen [ns]


class EstimateSource:
    """
    Primary or fallback: lag detection, agreement and hand-back.

    Settings (changeable at any time, seconds of stamps): ``estimate_timeout`` (0: never
    take over), ``handback_time``, ``handback_tolerance`` [rad, rad/s]. ``source`` is
    PRIMARY or FALLBACK, ``takeovers`` counts the switches to the fallback.
    """

    def __init__(self, estimate_timeout: float = 0.03, handback_time: float = 0.2,
                 handback_tolerance: float = 0.01, kept: int = FALLBACK_KEPT):
        """Start with the primary driving and nothing seen."""
        self.estimate_timeout = estimate_timeout
        self.handback_time = handback_time
        self.handback_tolerance = handback_tolerance
        self.kept = kept
        self.source = PRIMARY
        self.takeovers = 0
        self.estimates = OrderedDict()  # stamp -> (theta1, theta1_dot) of the fallback
        self.primary_ns = None      # last estimated_joint_states stamp admitted
        self.first_ns = None        # first joint_states stamp (before any estimate)
        self.agree_since = None     # stamp since which the estimates agree with the fallback

    @property
    def fallback(self) -> bool:
        """Whether the fallback drives the controller."""
        return self.source == FALLBACK

    def restart(self):
        """Both streams start over (a restarted source); the current source is kept."""
        self.forget_fallback()
        self.primary_ns = self.agree_since = None

    def forget_fallback(self):
        """Forget the fallback's estimates and first stamp: its estimator starts over."""
        self.estimates.clear()
        self.first_ns = None

    def fallback_sample(self, ns: int, theta1: float, theta1_dot: float) -> SourceDecision:
        """
        Take the fallback's estimate of ``joint_states`` sample ``ns``.

        Kept for the hand-back. While the primary drives, a lag of the primary's last
        stamp (or, before any, of the first joint_states stamp) behind ``ns`` of more
        than ``estimate_timeout`` switches to the fallback.
        """
        self.estimates[ns] = (theta1, theta1_dot)
        while len(self.estimates) > self.kept:
            self.estimates.popitem(last=False)
        if self.first_ns is None:
            self.first_ns = ns
        if not self.fallback and self.estimate_timeout > 0.0:
            lag = ns - (self.primary_ns if self.primary_ns is not None else self.first_ns)
            if self.late(lag):
                self.source = FALLBACK
                self.takeovers += 1
                self.agree_since = None
                return SourceDecision(True, FALLBACK, lag)
        return SourceDecision(self.fallback)

    def late(self, lag: int) -> bool:
        """Whether a lag of the primary [ns] is more than ``estimate_timeout``."""
        return lag > from_seconds(self.estimate_timeout)

    def agrees(self, ns: int, theta1: float, theta1_dot: float) -> bool:
        """Whether the primary's estimate of sample ``ns`` agrees with the fallback's."""
        fallback = self.estimates.get(ns)
        tol = self.handback_tolerance
        return fallback is not None and abs(fallback[0] - theta1) < tol \
            and abs(fallback[1] - theta1_dot) < tol

    def primary_sample(self, ns: int, theta1: float, theta1_dot: float) -> SourceDecision:
        """
        Take the primary's estimate of sample ``ns``: it drives, or is compared.

        On the fallback, agreement at every sample for ``handback_time`` (stamps) hands
        back; that sample itself is still the fallback's.
        """
        self.primary_ns = ns
        if not self.fallback:
            return SourceDecision(True)
        if not self.agrees(ns, theta1, theta1_dot):
            self.agree_since = None
        elif self.agree_since is None:
            self.agree_since = ns
        elif ns - self.agree_since >= from_seconds(self.handback_time):
            self.source = PRIMARY
            return SourceDecision(False, PRIMARY)
        return SourceDecision(False)
