"""
The plant's side of the sample/answer protocol of the topic contract, free of ROS.

The rule (:mod:`iwip_rise_ros.contract.topics`, "Stamps and lockstep"): sample 0 is
offered once ``ground_truth/joint_states`` has the wanted subscribers and repeated until
it is answered and they are still there; then time starts. Efforts carry no stamp, so
they are matched by order: the first effort after sample k is published answers k. In
lockstep the plant advances on that answer, or after ``timeout`` seconds without one,
holding the last torque (a late answer then counts for the next sample). The plant node
wires a :class:`Handshake` to its topics and its steady clock; nothing here publishes.
"""

# What the plant does next (returned by Handshake.poll and Handshake.effort).
OFFER = 'offer'        # publish sample 0 for the first time
REPEAT = 'repeat'      # publish sample 0 again, the same messages
START = 'start'        # time starts: sample 0 is answered and its subscribers are there
ADVANCE = 'advance'    # lockstep: the last sample is answered: step and publish the next
TIMEOUT = 'timeout'    # lockstep: no answer within the timeout: step holding the torque


class Handshake:
    """
    Sample/answer bookkeeping of the plant: start, answer matching by order, timeouts.

    ``subscribers`` is the number of ``ground_truth/joint_states`` subscribers to wait
    for, ``timeout`` the lockstep timeout [s] (settable), ``lockstep`` whether answers
    (and timeouts) advance the plant; in realtime a schedule does, once started. Times
    are seconds of one steady clock.
    """

    def __init__(self, subscribers: int, timeout: float, lockstep: bool):
        """Nothing offered yet."""
        self.subscribers = subscribers
        self.timeout = timeout
        self.lockstep = lockstep
        self.k = 0                # index of the last sample published
        self.offered = False      # sample 0 has gone out
        self.started = False
        self.done = False
        self.answered = False     # the last sample has its answer
        self.torque = 0.0         # last effort received
        self.torque_k = None      # index of the sample it answers
        self.published_at = None  # time of the last publication still awaiting an answer

    def published(self, k: int, now: float):
        """Sample ``k`` (or sample 0 again) went out at ``now``."""
        self.k = k
        self.answered = False
        self.published_at = now

    def poll(self, now: float, subscribers: int):
        """Return what to do on the plant's periodic wait timer (or None)."""
        if self.done:
            return None
        if not self.offered:
            if subscribers >= self.subscribers:
                self.offered = True
                return OFFER
            return None
        if not self.started:
            return self._start(subscribers) or REPEAT
        if self.lockstep and not self.answered and now - self.published_at >= self.timeout:
            return TIMEOUT
        return None

    def effort(self, value: float, now: float, subscribers: int) -> tuple:
        """
        Take the finite effort ``value`` received at ``now`` as the answer to sample k.

        Return (action or None, latency): latency is the time since sample k was
        published, or None when k already had its answer (or nothing was published).
        """
        self.torque = value
        self.torque_k = self.k
        latency = None
        if self.published_at is not None:
            latency = now - self.published_at
            self.published_at = None
        already = self.answered
        self.answered = True
        if self.done:
            return None, latency
        if not self.started:
            return self._start(subscribers), latency
        return (ADVANCE if self.lockstep and not already else None), latency

    def _start(self, subscribers: int):
        if self.offered and self.torque_k is not None and subscribers >= self.subscribers:
            self.started = True
            return START
        return None

    def command(self, k: int, period: float, max_age: float) -> float:
        """Return the torque to hold after sample ``k``: zero once it is ``max_age`` s stale."""
        if self.torque_k is None or (k - self.torque_k) * period > max_age + 1e-12:
            return 0.0
        return self.torque
