"""
No lost messages in a bag (issue 17 point 5): a lockstep loop never outruns its recorder.

The ``composed`` loop runs lockstep at full speed, recorded by a bag_recorder with its
default topics, in a process of its own or in the loop's (``composed --record``, on the
local bus: its last samples are delivered after the plant ends the run); the plant waits
for the recorder's acknowledgements (``contract.lockstep``, RECORDER_WINDOW). Every
sample stamp must be in the bag exactly once on every stamped topic (sample 0, repeated
on ``joint_states`` until the loop answers it, at least once), and the unstamped topics
must have one message per sample
(``disturbance``) or per answer (``effort``).
"""
from collections import Counter
import re

from iwip_rise_ros.contract.stamps import header_stamp_ns
from iwip_rise_ros.contract.topics import (CONTROLLER_STATE, DISTURBANCE, EFFORT,
                                           ESTIMATED_JOINT_STATES, GROUND_TRUTH, JOINT_STATES)
from iwip_rise_ros.recording.bag_read import open_reader, read_bag
import pytest
import test_nodes
from test_nodes import LOCKSTEP, SIM

children = test_nodes.children
pytestmark = pytest.mark.ros
DURATION = 20.0        # s of sim time
SAMPLES = 20_000       # at 1 kHz: stamps 1 .. SAMPLES after sample 0
STAMPED = (JOINT_STATES, ESTIMATED_JOINT_STATES, GROUND_TRUTH, CONTROLLER_STATE)


def _stamp_counts(bag) -> dict:
    """Return {topic: Counter(header stamp in periods)} of the bag's stamped topics."""
    names = {t.name for t in STAMPED}
    counts = {name: Counter() for name in names}
    reader = open_reader(bag)
    try:
        conns = [c for c in reader.connections if c.topic.lstrip('/') in names]
        for conn, _, raw in reader.messages(connections=conns):
            counts[conn.topic.lstrip('/')][round(header_stamp_ns(raw) / 1e6)] += 1
    finally:
        reader.close()
    return counts


def _record_run(children, tmp_path, run: int, in_process: bool):
    """Record one composed lockstep run of DURATION s; return (bag path, plant log)."""
    bag = tmp_path / f'bag{run}'
    recorder, loop = f'recorder{run}', f'composed{run}'
    if in_process:
        proc = children.start(loop, 'composed', *SIM, *LOCKSTEP, '-p', f'duration:={DURATION}',
                              '-p', f'bag_path:={bag}', extra=['--controller', 'rise', '--record'])
        assert proc.wait(300) == 0, children.log(loop)
        assert f'closed {bag}' in children.log(loop), children.log(loop)
        return bag, children.log(loop)
    children.start(recorder, 'bag_recorder', *SIM, '-p', f'bag_path:={bag}')
    children.wait_log(recorder, 'recording')
    proc = children.start(loop, 'composed', *SIM, *LOCKSTEP, '-p', f'duration:={DURATION}',
                          extra=['--controller', 'rise'])
    assert proc.wait(300) == 0, children.log(loop)
    assert children.stop(recorder) == 0, children.log(recorder)
    return bag, children.log(loop)


@pytest.mark.parametrize('in_process', [False, True], ids=['recorder apart', 'recorder in'])
def test_a_full_speed_composed_lockstep_bag_holds_every_sample_once_three_times(
        children, tmp_path, in_process):
    """Three 20 s runs in a row at full speed: zero lost and zero doubled stamps."""
    for run in range(3):
        bag, log = _record_run(children, tmp_path, run, in_process)
        assert f'done: {SAMPLES} cycles' in log and 'lockstep timeouts 0' in log, log
        assert 'acknowledged nothing' not in log, log
        counts = _stamp_counts(bag)
        for topic, seen in counts.items():
            assert seen[0] >= 1, (run, topic)
            lost = [k for k in range(1, SAMPLES + 1) if seen[k] == 0]
            doubled = [k for k in range(1, SAMPLES + 1) if seen[k] > 1]
            extra = sorted(set(seen) - set(range(SAMPLES + 1)))
            assert (lost, doubled, extra) == ([], [], []), \
                (run, topic, len(lost), lost[:5], doubled[:5], extra[:5])
        assert counts[GROUND_TRUTH.name][0] == 1, run
        data = read_bag(bag, topics={CONTROLLER_STATE.name})
        (state,) = data.get(CONTROLLER_STATE.name).values()
        assert data.counts[DISTURBANCE.name] == SAMPLES + 1, run
        assert data.counts[EFFORT.name] == int(state.signal('active').sum()), run
        rate = re.search(r'= ([0-9.]+) cycles/s', log).group(1)
        print(f'run {run}: {SAMPLES} samples at {rate} cycles/s, every stamp recorded once')
