"""
Managed controllers over DDS (issue 8; issue 13 point 3): swap, failover, conflicts, gains.

Real node processes on the session's private domain (test/conftest.py), recorded by the
bag_recorder; who answered each sample comes from the bag's ``controller_state``
(recording.switches). Realtime tests run at 1 kHz on a shared machine: their bounds are
the documented ones of contract.topics, not speed targets (those are in benchmarks/).

Five Python nodes at 1 kHz nearly fill this 2-core machine (docs/benchmarks.md: each
reader of a topic costs its writer about 75 us a message), so the tests keep the load to
what they assert on: the monitor follows ``/clock`` only (Monitor(samples=False)), the
recorder records the topics the checks read (RECORD), and ``/clock`` comes every
CLOCK_DECIMATION samples (the controllers time their failover in sample stamps).
"""
import math
import re
import signal
import subprocess
import sys

from iwip_rise_ros.contract.topics import (CONTROLLER_STATE, GROUND_TRUTH, JOINT_STATES,
                                           SUBSCRIPTION_DEPTH, TRANSITION_EVENTS)
from iwip_rise_ros.recording.bag_read import read_bag
from iwip_rise_ros.recording.switches import answers
from lifecycle_msgs.msg import Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
import test_nodes
from test_nodes import Children, MODULES, Monitor, SIM

MODULES['bag_recorder'] = ['iwip_rise_ros.nodes.bag_recorder']
children = test_nodes.children
RECORD = [t.name for t in (JOINT_STATES, GROUND_TRUTH, CONTROLLER_STATE, *TRANSITION_EVENTS)]
CLOCK_DECIMATION = 10
UP = 1e-2               # rad: |theta1| bound while swapping (issue 8)
TORA_UP = 5e-3          # m: the TORA's cart while swapping (a quarter of its 0.02 m start)
TORA_JUMP = 2e-4        # N m: the TORA's JUMP (0.2 % of its 0.1 N m limit)
FAULT_UP = 0.05         # rad: |theta1| bound through a fault (up, as docs/reliability.md)
JUMP = 0.01             # N m: documented bound of a torque step at a switch or a live gain
#                         change on a settled realtime loop (0.2 % of the 5 N m limit)
SWAPS = 4               # realtime hand-overs of the swap test (RISE -> SMC -> RISE, twice)
LOST = 0.5              # realtime: at most this share of the samples lost in a queue, a
#                         loop that still runs; the share itself is the CPU budget's (issue
#                         22, bench_switch prints it): 1-5 % here, 23 % once with a standby
#                         adaptive RISE (plant 600-800 steps/s, the losses spread evenly)
FAILOVER_PERIODS = 200  # smoke bound of a failover over DDS: 20-30 periods measured (the
#                         failover_timeout + the reaction); test_fault_loop asserts the
#                         documented bound (docs/contract.md: F periods) without DDS
NOISE_STD = 2e-4        # rad: sensor noise of the adaptive RISE loop (with 1e-3, scenario noisy,
#                         |theta1| exceeds 1e-2 offline already: 1.0-1.7e-2 after settling)
LOOP_CONTROLLERS = 'rise_controller,smc_controller'   # iwip switch --controllers: the
#                       loop's (a kind not running costs the command a settled discovery)
HELD = 4.0              # s of sim time the survivor of a failover is watched holding it up
# The lockstep swap: RISE -> SMC at 2 s, back at SWAP_BACK (armed by hand after the first:
# at ~5000 cycles/s composed, 0.5 wall s of set-up is 2.5 s of sim time), for DURATION s.
SWAP_BACK, LOCKSTEP_DURATION = 8.0, 9.0
CONFLICT_PERIODS = 2 * SUBSCRIPTION_DEPTH   # documented (contract rule 3): the yielding one
#                                          may be a queue behind, plus the delivery


@pytest.fixture(scope='module')
def monitor():
    """Yield a monitor that follows /clock only, on its own rclpy context."""
    context = rclpy.Context()
    rclpy.init(context=context)
    mon = Monitor(context, samples=False)
    yield mon
    mon.node.destroy_node()
    rclpy.try_shutdown(context=context)


def _iwip(*args, check=True) -> subprocess.CompletedProcess:
    env = Children('.').env
    done = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', *args], env=env,
                          capture_output=True, text=True, timeout=60)
    assert not check or done.returncode == 0, done.stdout + done.stderr
    return done


def _sim_time(monitor) -> float:
    return monitor.sim_time


def _wait_sim(monitor, t: float, timeout: float = 120.0):
    monitor.spin_until(lambda: _sim_time(monitor) >= t, timeout, f'{t} s of sim time')


def _loop(children, tmp_path, mode='realtime', plant=(), standby='smc', standby_args=(),
          composed=False, active='rise', record=RECORD, active_args=(), every=()):
    """
    Start recorder, differentiator, the active controller (rise), the standby, the plant.

    ``every``: ROS arguments of every loop node (not the recorder).
    """
    bag = tmp_path / 'bag'
    children.start('recorder', 'bag_recorder', *SIM, '-p', f'bag_path:={bag}',
                   '-p', f'topics:={record}')
    children.wait_log('recorder', 'recording')
    common = ['-p', f'mode:={mode}', '-p', 'ground_truth_subscribers:=1',
              '-p', f'clock_decimation:={CLOCK_DECIMATION}', *plant, *every]
    if composed:
        children.start('composed', 'composed', *SIM, *common, *standby_args,
                       extra=['--controller', active, '--standby', standby])
    else:
        children.start('levant_differentiator', 'levant_differentiator', *SIM, *every)
        children.start(active, f'{active}_controller', *SIM, *active_args, *every)
        if standby:
            children.start(standby, f'{standby}_controller', *SIM, '-p', 'autostart:=false',
                           *standby_args, *every)
            children.wait_log(standby, f'{standby}:')
        children.wait_log(active, f'{active}:')
        children.start('plant', 'plant', *common)
    return bag


def _close(children, monitor, bag):
    """
    Stop the loop, let the recorder drain its queues, stop it; return the bag's data.

    A lockstep plant that ended by itself has waited for the recorder's acknowledgements
    (contract.lockstep): only the controllers' last states are still on their way.
    """
    drain = 0.5
    for label in ('plant', 'composed'):
        if label in children.procs and children.procs[label].poll() is None:
            children.stop(label)
            drain = 2.0
    monitor.spin(drain)
    assert children.stop('recorder') == 0, children.log('recorder')
    return read_bag(bag)


def _theta1(data, t0: float, t1: float = math.inf) -> np.ndarray:
    """|q1| of the recorded system (the IWIP's theta1) over t0 <= t <= t1."""
    truth = data.get('ground_truth/joint_states')
    keep = (truth.t >= t0) & (truth.t <= t1)
    return np.abs(truth.joint('position', data.joints[0])[keep])


def test_lifecycle_services_answer_as_the_cli_expects(children, monitor):
    """GetState, GetAvailableTransitions, ChangeState; a bad transition refused, not a crash."""
    events = []
    sub = monitor.node.create_subscription(TransitionEvent, '/smc_controller/transition_event',
                                           events.append, 10)
    children.start('smc', 'smc_controller', '-p', 'autostart:=false')
    children.wait_log('smc', 'smc:', monitor)

    def state():
        return monitor.call(GetState, '/smc_controller/get_state',
                            GetState.Request()).current_state.label

    def change(transition_id):
        request = ChangeState.Request(transition=Transition(id=transition_id))
        return monitor.call(ChangeState, '/smc_controller/change_state', request).success

    assert state() == 'inactive'
    labels = {t.transition.label for t in monitor.call(
        GetAvailableTransitions, '/smc_controller/get_available_transitions',
        GetAvailableTransitions.Request()).available_transitions}
    assert {'activate', 'cleanup'} <= labels
    assert change(Transition.TRANSITION_CLEANUP) and state() == 'unconfigured'
    assert not change(Transition.TRANSITION_ACTIVATE)
    children.wait_log('smc', "refused 'transition id 3': not available from 'unconfigured'",
                      monitor)
    assert children.procs['smc'].poll() is None and state() == 'unconfigured'
    assert change(Transition.TRANSITION_CONFIGURE) and change(Transition.TRANSITION_ACTIVATE)
    assert state() == 'active'
    assert change(Transition.TRANSITION_DEACTIVATE) and state() == 'inactive'
    primary = ('unconfigured', 'inactive', 'active')

    def reached():
        return [e.goal_state.label for e in events if e.goal_state.label in primary]
    expected = ['unconfigured', 'inactive', 'active', 'inactive']   # the start's may come too
    monitor.spin_until(lambda: reached()[-4:] == expected, 10.0, 'the transition events')
    monitor.node.destroy_subscription(sub)


def _assert_clean_swaps(result, count, realtime=False):
    """
    No sample answered twice or left by the hand-over; in lockstep, jumps within bounds.

    In lockstep no sample goes unanswered at all. In realtime on this 2-core machine a
    subscription queue (SUBSCRIPTION_DEPTH) of the answering controller overflows at
    times under the CPU load, away from any switch as near one: those samples never
    reached it (``lost``), are counted, printed and bounded by LOST; a sample both
    controllers handled and neither answered (a ``gap``) is a hand-over defect.
    """
    assert len(result.switches) == count, result.switches
    assert result.doubled == [], result.doubled[:10]
    assert result.gaps == [], result.gaps[:10]
    jumps = [s.jump for s in result.switches]
    if realtime:
        assert len(result.lost) <= LOST * result.samples, (len(result.lost), result.samples)
        print(f'samples lost before a controller: {len(result.lost)} of {result.samples}')
    else:
        assert result.unanswered == [], result.unanswered[:10]
        assert [s.gap for s in result.switches] == [0] * count
        assert all(s.jump <= s.natural + 1e-12 for s in result.switches), result.switches
    order = [s.target for s in result.switches]
    assert order == ['/smc_controller', '/rise_controller'] * (count // 2), order
    return jumps


def _assert_bumpless(data, result):
    """
    Each new controller's first answer, at its claim, is exactly the torque applied then.

    Contract rule 1: it holds the torque the sample reports applied. The claim is the
    ``since`` of the new controller's state at the switch; its first answer is the first
    sample from there on that reached it (a starved realtime plant skips the stamps of the
    periods it missed, and the claimed one may be among them). The switch ``answers`` finds
    may come later than the claim, and its jump then means little: a starved loop (the
    realtime plant at 410 steps/s) leaves the old controller's states sparse and the
    samples between unattributed (0.014 N m once, 5e-3 N m at the claim).
    """
    state = data.get('controller_state')
    for s in result.switches:
        new = state[s.target]
        since = new.signal('since')[int(np.flatnonzero(np.isclose(new.t, s.t))[0])]
        k = int(np.flatnonzero((new.t >= since - 1e-9) & (new.signal('active') > 0.5))[0])
        assert new.signal('torque')[k] == new.signal('applied')[k], (s, since)


def _planned_swaps(children, monitor, bag, count: int) -> tuple:
    """
    From 3 s of sim time, ``count`` planned switches SMC, RISE, ... 2 s apart (``--at``).

    Returns (sim time of the first plan, the bag's data, recording.switches.answers).
    """
    _wait_sim(monitor, 3.0)
    first = _sim_time(monitor)
    for k in range(count):
        at = first + 2.0 * k + 1.0
        _iwip('switch', '--to', 'smc' if k % 2 == 0 else 'rise', '--at', f'{at:.3f}',
              '--controllers', LOOP_CONTROLLERS)
        _wait_sim(monitor, first + 2.0 * (k + 1), 60.0)
    _wait_sim(monitor, _sim_time(monitor) + 0.5)
    data = _close(children, monitor, bag)
    return first, data, answers(data, start=first - 0.5)


def test_realtime_swap_twice_without_a_gap_or_a_double_answer(children, monitor, tmp_path):
    """
    RISE -> SMC -> RISE twice with `iwip switch` at 1 kHz, from a settled loop.

    The wiring of the hand-over (the rules are the fault loop's, test_fault_loop): four
    planned switches (``--at``, 1 s of sim time after the CLI process starts), 2 s apart.
    The claim then reaches the answering controller before its sample. An immediate switch
    relies on the peer's controller_state arriving within the conflict window; this 2-core
    machine, starved by the five nodes, the recorder and a CLI start, once delivered it
    0.34 s late (337 samples answered twice).
    """
    monitor.reset()
    bag = _loop(children, tmp_path, plant=['-p', 'theta0:=0.05'])
    first, data, result = _planned_swaps(children, monitor, bag, SWAPS)
    jumps = _assert_clean_swaps(result, SWAPS, realtime=True)
    _assert_bumpless(data, result)
    planned = [first + 2.0 * k + 1.0 for k in range(SWAPS)]
    assert all(s.t >= at - 1e-6 for s, at in zip(result.switches, planned)), result.switches
    assert _theta1(data, first).max() < UP
    print(f'realtime: {SWAPS} switches, {result.samples} samples, max jump '
          f'{max(jumps):.2e} N m, delays after --at [periods]: '
          f'{[round((s.t - at) * 1e3) for s, at in zip(result.switches, planned)]}')


def _live_ks(monitor, value: float, out_of_range: float) -> float:
    """Set RISE's ks to ``out_of_range`` (refused with the reason), then to ``value``."""
    (res,) = monitor.set_params('rise_controller', [Parameter('ks', value=out_of_range)])
    assert not res.successful and 'ks' in res.reason, res.reason
    at = _sim_time(monitor)
    (res,) = monitor.set_params('rise_controller', [Parameter('ks', value=value)])
    assert res.successful, res.reason
    assert monitor.get_params('rise_controller', ['ks']) == {'ks': value}
    return at


def _assert_no_step_at(data, t0: float, t1: float, bound: float):
    """Assert RISE's torque steps in [t0, t1) are within ``bound`` or twice those before."""
    rise = data.get('controller_state')['/rise_controller']
    t, steps = rise.t[1:], np.abs(np.diff(rise.signal('torque')))
    before = steps[(t >= t0 - 1.0) & (t < t0)]
    assert before.size, f'no controller_state in the second before {t0} s'
    window = steps[(t >= t0) & (t < t1)]
    assert window.max() <= max(bound, 2.0 * before.max()), (window.max(), before.max())


def test_realtime_swap_and_live_gains_on_the_tora(children, monitor, tmp_path):
    """
    RISE -> SMC -> RISE on the TORA (``system:=tora`` on every node) at 1 kHz, noise 1e-5 m.

    First a live change of RISE's ks (19 -> 25; 0 is refused with the reason) with no
    torque step beyond the loop's own (TORA_JUMP, or twice the largest of the second
    before). The hand-over is the IWIP's (contract.handover): no gap, no double answer,
    each new controller starts from the torque applied; the cart stays within TORA_UP of
    rest through both switches (settled: 1.2e-3 m offline, and the SMC's 1.4e-3 m).
    """
    monitor.reset()
    bag = _loop(children, tmp_path, plant=['-p', 'noise_std:=1e-05'],
                every=['-p', 'system:=tora'])
    _wait_sim(monitor, 1.5)
    ks_at = _live_ks(monitor, 25.0, 0.0)
    first, data, result = _planned_swaps(children, monitor, bag, 2)
    _assert_no_step_at(data, ks_at, first, TORA_JUMP)
    _assert_clean_swaps(result, 2, realtime=True)
    _assert_bumpless(data, result)
    assert _theta1(data, first).max() < TORA_UP, _theta1(data, first).max()
    assert set(data.get('joint_states').names) == {'cart_joint', 'rotor_joint'} == set(
        data.get('ground_truth/joint_states').names)


def _lockstep_swap(children, monitor, tmp_path, composed=False, system='iwip'):
    """
    RISE -> SMC at 2 s -> RISE at SWAP_BACK in lockstep; the plant holds sample 0 meanwhile.

    Noise 1e-4 rad on the IWIP, 1e-5 on another ``system`` (its own: docs/class-one.md).
    """
    monitor.reset()
    plant = ['-p', f'duration:={LOCKSTEP_DURATION}',
             '-p', f'noise_std:={1e-4 if system == "iwip" else 1e-5}',
             '-p', 'seed:=7', '-p', 'lockstep_timeout:=5.0', '-p', 'exit_when_done:=true',
             '-p', 'ground_truth_subscribers:=2']     # the recorder, `release` below
    bag = _loop(children, tmp_path, mode='lockstep', plant=plant, composed=composed,
                every=['-p', f'system:={system}'])
    env = Children('.').env
    first = subprocess.Popen([sys.executable, '-m', 'iwip_rise_ros', 'switch', '--to', 'smc',
                              '--at', '2.0', '--timeout', '120', '--controllers',
                              LOOP_CONTROLLERS], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for _ in range(600):
        monitor.spin(0.1)
        if monitor.call(GetState, '/smc_controller/get_state',
                        GetState.Request()).current_state.label == 'active':
            break
    release = monitor.node.create_subscription(JointState, 'ground_truth/joint_states',
                                               lambda msg: None, 10)   # the plant starts
    assert first.wait(120) == 0, first.stdout.read()
    assert monitor.call(GetState, '/rise_controller/get_state',
                        GetState.Request()).current_state.label == 'inactive'
    # The second hand-over as `ros2 lifecycle set` does it (the CLI's start-up can take
    # longer than lockstep needs for 2 s of sim time).
    (res,) = monitor.set_params('rise_controller', [Parameter('handover_at', value=SWAP_BACK)])
    assert res.successful, res.reason
    request = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVATE))
    assert monitor.call(ChangeState, '/rise_controller/change_state', request).success
    armed = _sim_time(monitor)
    print(f'second hand-over armed at {armed:.2f} s of sim time')
    assert armed < SWAP_BACK, f'too late for the hand-over at {SWAP_BACK} s'
    label = 'composed' if composed else 'plant'
    monitor.spin_until(lambda: children.procs[label].poll() is not None, 240.0, 'the end')
    monitor.node.destroy_subscription(release)
    return _close(children, monitor, bag)


def test_lockstep_swap_is_deterministic_with_processes_and_composed(children, monitor,
                                                                    tmp_path):
    """
    The same swap (at 2 s and SWAP_BACK, seed 7): clean with processes; the same torques twice.

    Torque equality is checked on two ``composed`` runs: with processes the plant's
    order-based pairing of efforts and samples can shift by one when its start-up
    handshake repeats sample 0 (first answer slower than 0.1 s), a start-up effect of
    the plant, not of the hand-over.
    """
    runs = []
    for k, composed in enumerate((False, True, True)):
        path = tmp_path / f'run{k}'
        path.mkdir()
        runs.append(_lockstep_swap(children, monitor, path, composed))
        children.stop_all()
        children.procs.clear()
    for data in runs:
        result = answers(data)
        _assert_clean_swaps(result, 2)
        assert [s.t for s in result.switches] == [2.0, SWAP_BACK]
        _assert_bumpless(data, result)
    efforts = []
    for data in runs[1:]:
        js = data.get('joint_states')
        t, first = np.unique(js.t, return_index=True)     # sample 0 is repeated until answered
        efforts.append(dict(zip(np.round(t * 1e3).astype(int),
                                js.joint('effort', 'wheel_joint')[first])))
    common = sorted(set(efforts[0]) & set(efforts[1]))
    assert len(common) >= 1000 * LOCKSTEP_DURATION - 100 and common[0] == 0, len(common)
    assert [efforts[0][k] for k in common] == [efforts[1][k] for k in common]


def test_lockstep_swap_on_the_tora_composed(children, monitor, tmp_path):
    """The TORA's swap at 2 s and SWAP_BACK in composed lockstep: every sample answered once."""
    data = _lockstep_swap(children, monitor, tmp_path, composed=True, system='tora')
    result = answers(data)
    _assert_clean_swaps(result, 2)
    assert [s.t for s in result.switches] == [2.0, SWAP_BACK]
    _assert_bumpless(data, result)
    assert data.system == 'tora' and _theta1(data, 2.0).max() < TORA_UP


@pytest.mark.parametrize('fault', ['kill', 'hang'])
def test_realtime_failover_when_the_active_controller_dies_or_hangs(children, monitor,
                                                                    tmp_path, fault):
    """
    A standby with failover:=true takes over a SIGKILLed or hung (SIGSTOPped) active one.

    The gap is 20-35 periods (failover_timeout + the reaction): this test proves the wiring
    with a clear margin (FAILOVER_PERIODS), test_fault_loop holds a kill to the documented
    bound. The session's Fast DDS has no shared memory (test/conftest.py): with it, a
    SIGKILL here once left every live reader without samples for 1.02 s and the pendulum
    fell to 0.29 rad (config/fastdds_udp_loopback.xml). A hung process is SIGKILLed after
    the measurement.
    """
    monitor.reset()
    bag = _loop(children, tmp_path, plant=['-p', 'theta0:=0.05'])
    _wait_sim(monitor, 3.0)
    # The standby gets the failover role once the loop runs, the active one loses it (one
    # failover standby: two would hand a stalled loop back and forth). A stall of the
    # active controller longer than failover_timeout on this shared machine may hand the
    # loop over meanwhile (contract rule 4): then the roles are given again.
    for _ in range(3):
        active = [label for label in ('rise', 'smc') if monitor.call(
            GetState, f'/{label}_controller/get_state',
            GetState.Request()).current_state.label == 'active']
        assert len(active) == 1, active
        victim = active[0]
        survivor = 'smc' if victim == 'rise' else 'rise'
        for label, role in ((victim, False), (survivor, True)):
            for res in monitor.set_params(f'{label}_controller',
                                          [Parameter('failover', value=role)]):
                assert res.successful, res.reason
        _wait_sim(monitor, _sim_time(monitor) + 1.5, 60.0)   # armed: FAILOVER_ARMING efforts
        if monitor.call(GetState, f'/{victim}_controller/get_state',
                        GetState.Request()).current_state.label == 'active':
            break
    fault_at = _sim_time(monitor)
    if fault == 'kill':
        children.stop(victim, signal.SIGKILL)
    else:
        children.procs[victim].send_signal(signal.SIGSTOP)
    _wait_sim(monitor, fault_at + HELD + 1.0, 60.0)
    children.stop(victim, signal.SIGKILL)
    data = _close(children, monitor, bag)
    result = answers(data, start=fault_at - 1.0)
    takeover = [s for s in result.switches if s.target == f'/{survivor}_controller'
                and s.t >= fault_at - 0.2]
    assert takeover, result.switches
    last = takeover[-1]
    assert last.gap <= FAILOVER_PERIODS, last
    state = data.get('controller_state')[f'/{survivor}_controller']
    since = state.t >= last.t
    assert np.all(state.signal('active')[since] > 0.5), 'the survivor stopped answering'
    assert _theta1(data, last.t, last.t + HELD).max() < UP
    assert 'failing over' in children.log(survivor)
    print(f'failover ({victim}, {fault}): gap {last.gap} periods, jump {last.jump:.2e} N m')


def test_two_active_controllers_are_resolved_within_a_few_periods(children, monitor,
                                                                  tmp_path):
    """
    A second controller started active by mistake: one answers again within a few periods.

    Within a few periods of the moment the running controller first hears of the new one
    (its log: ``first controller_state of /smc_controller``): until DDS discovery has
    matched the two, which took up to 0.46 s of sim time here, neither can know of the other
    and both answer (counted and printed).
    """
    monitor.reset()
    bag = _loop(children, tmp_path, plant=['-p', 'theta0:=0.05'], standby=None)
    _wait_sim(monitor, 2.0)
    started = _sim_time(monitor)
    children.start('smc', 'smc_controller', *SIM)    # autostart: active at once
    children.wait_log('smc', 'smc:', monitor)
    _wait_sim(monitor, _sim_time(monitor) + 4.0, 60.0)   # the recorder's discovery of it
    data = _close(children, monitor, bag)                # can take seconds here
    states = data.get('controller_state')
    assert '/smc_controller' in states, 'the recorder never matched the smc_controller'
    joined = states['/smc_controller'].t[0]   # its first recorded sample
    result = answers(data, start=joined)
    seen = float(re.search(r'first controller_state of /smc_controller: t = ([0-9.]+) s',
                           children.log('rise')).group(1))
    assert len(result.switches) <= 1, result.switches     # never alternating
    after = [t for t in result.doubled if t >= seen]
    assert len(after) <= CONFLICT_PERIODS, (seen, after)
    if after:
        assert after[-1] - after[0] <= CONFLICT_PERIODS * 1e-3, (seen, after)
    assert result.gaps == [], result.gaps[:10]
    assert len(result.lost) <= LOST * result.samples, (len(result.lost), result.samples)
    assert len(result.unattributed) <= LOST * result.samples, result.unattributed[:10]
    assert _theta1(data, started).max() < FAULT_UP
    print(f'two active: {len(result.switches)} switch, {len(result.doubled)} doubled '
          f'({len(after)} after rise heard of smc at {seen:.3f} s), '
          f'{len(result.unattributed)} unattributed of {result.samples} samples')


@pytest.mark.parametrize('mode', ['realtime', 'lockstep'])
def test_live_gains_and_a_switch_to_adaptive_rise_with_noise(children, monitor, tmp_path,
                                                             mode):
    """
    One noisy loop, three live changes: RISE's ks, ``iwip switch`` to adaptive RISE, its rates.

    Sensor noise NOISE_STD rad and a 4096 counts/rev encoder, from 0.05 rad; adaptive RISE
    waits as the standby with Table 2's ks as its floor.

    1. RISE's ks: 0.0 (out of range) and 10.0 (the nominal loop cannot survive it) are
       refused with the reason; 100.0 is applied live with no torque step beyond the
       loop's own (JUMP, or twice the largest step of the second before).
    2. ``iwip switch --to adaptive_rise --at T``, the third kind through the same hand-over
       (contract rules 1-2): one switch, not before T, no sample answered twice or left by
       it, none unanswered in lockstep; the first adaptive torque is the applied one.
    3. Adaptive RISE's rates x10 live (beta_rate 20 -> 200, ks_rate 100 -> 1000); a
       negative rate is refused. Its adapted gains come over controller_state, inside
       their projection bounds; the torque stays inside its limit, under 1 N m settled.

    |theta1| stays under FAULT_UP in both modes. The live changes land at sim times that
    follow the wall clock, and the noisy loop is sensitive to them. In lockstep, with every
    sample answered and no timeout, RISE with ks 100 reached 1.6e-2 rad 0.18 s after a
    change that landed at 2.08 s, but 4.0e-3 rad after one at 2.10 s. Adaptive RISE with
    its rates x10 reached 1.01e-2 rad after the switch (ci28). In realtime, on this starved
    2-core VM (the plant at 300-780 steps a second, answers late), adaptive RISE
    limit-cycled at 1.5e-2 rad rms in one run of two, and RISE reached 1.17e-2 rad (ci23).
    Bumplessness is asserted on the torque steps, not on theta1.
    """
    monitor.reset()
    node = 'adaptive_rise_controller'
    plant = ['-p', 'theta0:=0.05', '-p', f'noise_std:={NOISE_STD}', '-p', 'encoder_cpr:=4096']
    if mode == 'lockstep':
        plant += ['-p', 'duration:=8.0', '-p', 'exit_when_done:=true']
    floors = ['-p', 'ks:=125.0', '-p', 'ks_min:=125.0']      # Table 2's ks
    bag = _loop(children, tmp_path, mode=mode, plant=plant, standby='adaptive_rise',
                standby_args=floors)
    _wait_sim(monitor, 2.0)
    (res,) = monitor.set_params('rise_controller', [Parameter('ks', value=0.0)])
    assert not res.successful and 'ks' in res.reason, res.reason
    (res,) = monitor.set_params('rise_controller', [Parameter('ks', value=10.0)])
    assert not res.successful and 'cannot survive' in res.reason, res.reason
    ks_at = _sim_time(monitor)
    (res,) = monitor.set_params('rise_controller', [Parameter('ks', value=100.0)])
    assert res.successful, res.reason
    assert monitor.get_params('rise_controller', ['ks']) == {'ks': 100.0}
    at = ks_at + 2.0
    _iwip('switch', '--to', 'adaptive_rise', '--at', f'{at:.3f}', '--controllers',
          f'rise_controller,{node}')
    _wait_sim(monitor, at + 0.5, 60.0)
    (res,) = monitor.set_params(node, [Parameter('beta_rate', value=-1.0)])
    assert not res.successful and 'beta_rate out of range' in res.reason, res.reason
    rates_at = _sim_time(monitor)
    for res in monitor.set_params(node, [Parameter('beta_rate', value=200.0),
                                         Parameter('ks_rate', value=1000.0)]):
        assert res.successful, res.reason
    assert monitor.get_params(node, ['beta_rate', 'ks_rate']) == {'beta_rate': 200.0,
                                                                  'ks_rate': 1000.0}
    if mode == 'lockstep':
        assert _sim_time(monitor) < 5.5, 'too late for 2.5 s after the rate change'
        monitor.spin_until(lambda: children.procs['plant'].poll() is not None, 120.0, 'end')
    else:
        _wait_sim(monitor, rates_at + 3.0, 60.0)
    data = _close(children, monitor, bag)
    states = data.get('controller_state')

    rise = states['/rise_controller']
    t = rise.t[1:]
    window = (t >= ks_at - 1.0) & (t < at - 0.1)
    steps = np.abs(np.diff(rise.signal('torque')))[window]
    assert np.any(t[window] < ks_at), f'no controller_state recorded in the second before ' \
        f'{ks_at} s (the first at {rise.t[0]} s)'
    before = steps[t[window] < ks_at].max()
    # the change lands within the 0.5 s after the set (service latency, lockstep speed)
    assert steps.max() <= max(JUMP, 2.0 * before), (steps.max(), before)

    result = answers(data, start=at - 0.5)
    assert [(s.source, s.target) for s in result.switches] == [
        ('/rise_controller', f'/{node}')], result.switches
    assert result.doubled == [] and result.gaps == [], (result.doubled[:10], result.gaps[:10])
    if mode == 'lockstep':
        assert result.unanswered == [], result.unanswered[:10]
    else:
        assert len(result.lost) <= LOST * result.samples, (len(result.lost), result.samples)
    _assert_bumpless(data, result)
    switched = result.switches[0].t
    assert switched >= at - 1e-6, (result.switches, at)

    adaptive = states[f'/{node}']
    after = adaptive.t >= switched
    answered = adaptive.signal('active')[after] > 0.5
    assert answered.mean() > 0.99, answered.mean()
    torque = adaptive.signal('torque')[after][answered]
    beta, ks = adaptive.signal('beta_hat'), adaptive.signal('ks_hat')
    assert np.abs(torque).max() <= 5.0 and np.abs(torque).max() < 1.0
    assert adaptive.t[-1] >= rates_at + 2.5
    assert 0.0 <= beta.min() and beta.max() <= 60.0 and 125.0 <= ks.min() and ks.max() <= 400.0

    up, peak = _theta1(data, 2.0, switched).max(), _theta1(data, switched).max()
    print(f'{mode}: ks 100 at {ks_at:.2f} s, switch at {switched:.3f} s (--at {at:.3f}, jump '
          f'{result.switches[0].jump:.2e} N m), rates at {rates_at:.2f} s; {len(result.lost)} '
          f'lost of {result.samples}; max |theta1| {up:.2e} rad before the switch, {peak:.2e} '
          f'after; beta_hat {beta.min():.3g}-{beta.max():.3g}, ks_hat {ks.min():.4g}-'
          f'{ks.max():.4g}')
    assert up < FAULT_UP and peak < FAULT_UP, (up, peak)
