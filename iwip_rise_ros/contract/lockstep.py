"""
The plant's side of the sample/answer protocol of the topic contract, free of ROS.

The rule (:mod:`iwip_rise_ros.contract.topics`, "Stamps and lockstep"): sample 0 is
offered once ``ground_truth/joint_states`` has the wanted subscribers and repeated until
it is answered and they are still there; then time starts. Efforts carry no stamp, so
they are matched by order: the first effort after sample k is published answers k. In
lockstep the plant advances on that answer, or after ``timeout`` seconds without one,
holding the last torque (a late answer then counts for the next sample). The plant node
wires a :class:`Handshake` to its topics and its steady clock; nothing here publishes.

Recorders (flow control, lockstep only): a recorder publishes on ``RECORDED`` the stamp of
the latest stamped message it has written (header.frame_id: its name), every
``ACK_PERIOD`` s. The plant heard from, at the latest acknowledgement k_r of each
recorder r, does not advance to sample k + 1 while k + 1 - k_r > ``RECORDER_WINDOW``: the
answered loop waits for the recorder, whatever the loop's speed, so no queue holds more
than RECORDER_WINDOW samples of a topic, far below the publishers' history (DATA_DEPTH)
and the recorder's (``qos_depth``): nothing is lost. A recorder that acknowledges nothing
for ``recorder_timeout`` s while the plant waits for it is dropped (LAGGING) and waited for
again once it acknowledges (longer than the answer's ``timeout``: a recorder stalled on
its disk for a second, as a fresh machine's writeback can, is waited out, not dropped); a
timed-out answer (TIMEOUT) does not wait for recorders. The last sample of a lockstep
run (``ending``) is waited for like any other (its answer or timeout), and its ADVANCE,
TIMEOUT or LAGGING ends the run instead of stepping; its ADVANCE waits until every
recorder has acknowledged it (window 0).
"""
from .topics import DATA_DEPTH, Topic

# What the plant does next (returned by Handshake.poll and Handshake.effort).
OFFER = 'offer'        # publish sample 0 for the first time
REPEAT = 'repeat'      # publish sample 0 again, the same messages
START = 'start'        # time starts: sample 0 is answered and its subscribers are there
ADVANCE = 'advance'    # lockstep: the last sample is answered: step and publish the next
TIMEOUT = 'timeout'    # lockstep: no answer within the timeout: step holding the torque
LAGGING = 'lagging'    # lockstep: answered, but a recorder stayed behind: drop it and step

RECORDED = Topic('recorded', 'std_msgs/msg/Header', depth=10,
                 doc='recorders: stamp of the latest stamped message written (frame_id: '
                 'the recorder)')
ACK_PERIOD = 0.01                  # s (wall): how often a recorder acknowledges
RECORDER_WINDOW = DATA_DEPTH // 4  # samples the plant may be ahead of a recorder
RECORDER_TIMEOUT = 10.0   # s (wall): a recorder silent this long while it holds the plant is
#                           dropped (the plant's recorder_timeout parameter)


class Handshake:
    """
    Sample/answer bookkeeping of the plant: start, answer matching by order, timeouts.

    ``subscribers`` is the number of ``ground_truth/joint_states`` subscribers to wait
    for, ``timeout`` the lockstep timeout [s] (settable), ``lockstep`` whether answers
    (and timeouts) advance the plant; in realtime a schedule does, once started. Times
    are seconds of one steady clock. ``window`` is RECORDER_WINDOW (see the module),
    ``recorder_timeout`` [s] (settable) how long a silent recorder holds the plant.
    """

    def __init__(self, subscribers: int, timeout: float, lockstep: bool,
                 window: int = RECORDER_WINDOW, recorder_timeout: float = RECORDER_TIMEOUT):
        """Nothing offered yet."""
        self.subscribers = subscribers
        self.timeout = timeout
        self.recorder_timeout = recorder_timeout
        self.lockstep = lockstep
        self.k = 0                # index of the last sample published
        self.offered = False      # sample 0 has gone out
        self.started = False
        self.done = False
        self.answered = False     # the last sample has its answer
        self.torque = 0.0         # last effort received
        self.torque_k = None      # index of the sample it answers
        self.published_at = None  # time of the last publication still awaiting an answer
        self.window = window
        self.acks = {}            # recorder name -> index of the last sample it wrote
        self.held_since = None    # answered, waiting for a recorder since then
        self.lagging = ()         # the recorders dropped by the last LAGGING
        self.ending = False       # sample k is the run's last: recorders must reach it

    def published(self, k: int, now: float):
        """Sample ``k`` (or sample 0 again) went out at ``now``."""
        self.k = k
        self.answered = False
        self.published_at = now
        self.held_since = None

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
        if self.held_since is not None and now - self.held_since >= self.recorder_timeout:
            self.lagging = tuple(sorted(self._behind()))
            for name in self.lagging:
                del self.acks[name]
            self.held_since = None
            return LAGGING
        return None

    def recorded(self, name: str, k: int, now: float):
        """Take recorder ``name``'s acknowledgement of sample ``k``; ADVANCE if it frees k + 1."""
        self.acks[name] = k
        if self.held_since is not None and not self._behind() and not self.done:
            self.held_since = None
            return ADVANCE
        return None

    def _behind(self) -> list:
        """Return the recorders too far behind for the plant to publish sample k + 1."""
        ahead = self.k - (0 if self.ending else self.window - 1)
        return [name for name, k in self.acks.items() if ahead - k > 0]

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
        if not self.lockstep or already:
            return None, latency
        if self._behind():
            self.held_since = now
            return None, latency
        return ADVANCE, latency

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
