"""
Who answered each sample of a recorded run: switches, gaps, double answers, torque jumps.

From a bag's ``controller_state`` (contract.topics: one named vector per controller and
sample, ``active`` = 1 when that controller published the effort for the sample) and its
``joint_states`` stamps. No ROS.
"""
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Switch:
    """The answering controller changed between two answered samples."""

    t: float                 # stamp of the new controller's first answer [s]
    source: str
    target: str
    gap: int                 # samples between the two without any answer
    jump: float              # |first torque of target - last torque of source| [N m]
    natural: float           # largest sample-to-sample change of source's last 100 [N m]


@dataclass
class Answers:
    """
    Samples answered by none, by more than one; the switches; segments between them.

    ``lost`` are the unanswered samples that some controller of the bag never handled (no
    ``controller_state`` of it for the stamp: the sample did not reach it, e.g. a full
    subscription queue, or it was not running); the others, handled by every controller
    and answered by none, are the ``gaps`` the hand-over itself left.
    """

    samples: int
    unanswered: list = field(default_factory=list)      # stamps [s]
    doubled: list = field(default_factory=list)         # stamps [s]
    switches: list = field(default_factory=list)
    segments: list = field(default_factory=list)        # (t0, t1, controller)
    lost: list = field(default_factory=list)            # stamps [s], within unanswered
    unattributed: list = field(default_factory=list)    # stamps [s]

    @property
    def gaps(self) -> list:
        """Return the unanswered stamps every controller handled [s]."""
        lost = set(self.lost)
        return [t for t in self.unanswered if t not in lost]


def answers(data, start: float = None, end: float = None) -> Answers:
    """
    Return the Answers of bag ``data`` (``read_bag``) over samples stamped in [start, end].

    By default from the first answered sample to the last sample any controller saw.
    """
    states = data.get('controller_state') or {}
    by_stamp = {}
    handled = {}              # controller -> the stamps it handled [ns]
    last_seen = -np.inf
    for node, series in states.items():
        active = series.signal('active') > 0.5
        torque = series.signal('torque')
        ns = np.round(series.t * 1e9).astype(np.int64)
        handled[node] = set(ns.tolist())
        last_seen = max(last_seen, float(series.t[-1])) if len(series.t) else last_seen
        for k in np.flatnonzero(active):
            by_stamp.setdefault(int(ns[k]), []).append((node, float(torque[k])))
    if not by_stamp:
        return Answers(0)
    last = {node: max(stamps, default=-1) for node, stamps in handled.items()}
    samples = np.unique(np.round(data.get('joint_states').t * 1e9).astype(np.int64))
    lo = min(by_stamp) if start is None else int(round(start * 1e9))
    hi = int(round(last_seen * 1e9)) if end is None else int(round(end * 1e9))
    samples = samples[(samples >= lo) & (samples <= hi)]
    out = Answers(len(samples))
    current, gap, seg_start, recent = None, 0, None, []
    for ns in samples:
        got = by_stamp.get(int(ns), [])
        if not got:
            out.unanswered.append(ns * 1e-9)
            if not all(int(ns) in stamps for stamps in handled.values()):
                out.lost.append(ns * 1e-9)
            gap += 1
            continue
        if len(got) > 1:
            out.doubled.append(ns * 1e-9)
        node, torque = next(((n, tq) for n, tq in got if n == current), got[0])
        if current is None:
            seg_start = ns
        elif node != current and int(ns) not in handled[current] and \
                ns < last[current]:
            out.unattributed.append(ns * 1e-9)
            gap = 0
            continue
        elif node != current:
            natural = float(np.max(np.abs(np.diff(recent)))) if len(recent) > 1 else 0.0
            out.switches.append(Switch(ns * 1e-9, current, node, gap,
                                       abs(torque - recent[-1]), natural))
            recent = []
            out.segments.append((seg_start * 1e-9, ns * 1e-9, current))
            seg_start = ns
        current, gap = node, 0
        recent = (recent + [torque])[-100:]
    if current is not None:
        out.segments.append((seg_start * 1e-9, samples[-1] * 1e-9, current))
    return out
