"""``iwip experiment``: the closed loop over separate node processes, recorded and reported."""
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

from iwip_rise_ros.core.model import IwipParams
from iwip_rise_ros.recording.bag_format import typestore
from iwip_rise_ros.recording.bag_read import open_reader, read_bag
from iwip_rise_ros.recording.provenance import provenance
import numpy as np
import pytest

L = IwipParams().L      # m: the body's drawn length (core.scene), Table 1


def experiment(tmp_path, *args, name='run'):
    out = tmp_path / name
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'experiment', '--out',
                           str(out), *args], capture_output=True, text=True, timeout=600)
    return proc, out


def _assert_recorded_run(summary: dict, out, node: str):
    """Check a 4 s run: it stayed up, every sample recorded, figures, diagnostics, report."""
    assert summary['fell'] is False
    assert abs(summary['final']['theta1']) < 1e-2
    counts = summary['messages']
    for topic in ('ground_truth/joint_states', 'disturbance'):
        assert counts[topic] == 4001, counts
    # joint_states also holds the repeats of sample 0 sent until the loop answered it.
    stamps = read_bag(out / 'bag').get('joint_states').t
    assert len(set(stamps.tolist())) == 4001 and stamps[-1] == pytest.approx(4.0)
    for topic in ('estimated_joint_states', 'effort'):
        assert counts[topic] >= 4000, counts
    assert sorted(p.name for p in (out / 'figures').glob('*.png')) == [
        'controller_state.png', 'states.png', 'theta1.png', 'torque.png', 'wheel_speed.png']
    nodes = {name.rsplit('/', 1)[-1] for name in summary['diagnostics']}
    assert {'plant', 'levant_differentiator', node} <= nodes, nodes
    assert summary['diagnostics'][f'/{node}']['values']['lifecycle state'] == 'active'
    assert (out / 'bag' / 'metadata.yaml').is_file()
    report = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'report', str(out / 'bag'),
                             '--json'], capture_output=True, text=True, timeout=120)
    assert report.returncode == 0, report.stderr
    assert json.loads(report.stdout)['runs'][0]['metrics'] == summary['metrics']


def test_recorded_run_is_upright_and_complete(tmp_path):
    """The README's loop (separate node processes), 4 s: ``--json`` prints metrics.json."""
    proc, out = experiment(tmp_path, '--duration', '4', '--json')
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary == json.loads((out / 'metrics.json').read_text())
    _assert_recorded_run(summary, out, 'rise_controller')


def _drawn_at_samples(bag, part: str, joint: str) -> list:
    """(marker of ``part``, ``joint``'s true position at its stamp) of each recorded frame."""
    truth = read_bag(bag).get('ground_truth/joint_states')
    position = dict(zip(np.round(truth.t * 1e3).astype(int).tolist(),
                        truth.joint('position', joint)))
    reader, store, drawn = open_reader(bag), typestore(), []
    try:
        conns = [c for c in reader.connections if c.topic.lstrip('/') == 'markers']
        for conn, _, raw in reader.messages(connections=conns):
            marker = {m.ns: m for m in store.deserialize_cdr(raw, conn.msgtype).markers}[part]
            k = round((marker.header.stamp.sec * 10 ** 9 + marker.header.stamp.nanosec) / 1e6)
            if marker.action == 0 and k in position:    # ADD, once the run has started
                drawn.append((marker, position[k]))
    finally:
        reader.close()
    return drawn


def _assert_markers_draw_the_ground_truth(bag):
    """Each recorded MarkerArray draws the body L long along the theta1 of its stamp's sample."""
    drawn = _drawn_at_samples(bag, 'body', 'pendulum_joint')
    for body, theta1 in drawn:
        centre = body.pose.position             # a cylinder: its middle, its length
        assert (centre.x, centre.y, centre.z, body.scale.z) == pytest.approx(
            (L / 2 * math.sin(theta1), 0.0, L / 2 * math.cos(theta1), L), abs=1e-9)
    assert len(drawn) >= 20, drawn     # 30 a wall second over a run of several wall seconds


def test_composed_adaptive_run_with_markers_shows_its_progress_and_records_its_provenance(
        tmp_path):
    """
    Adaptive RISE composed (issue 20), 4 s, ``--visualize``: a bar, the table, markers, versions.

    The bar (tqdm, with an ETA) ends its line before the table; the provenance is in
    metrics.json and in the bag; the visualizer's markers are recorded and draw the body
    where the ground truth of their sample has it (issue 21).
    """
    out = tmp_path / 'run'
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'experiment', '--out',
                           str(out), '--duration', '4', '--composed', '--controller',
                           'adaptive_rise', '--scenario', 'nominal', '--visualize'],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=600, env=dict(os.environ, IWIP_PROGRESS='1'))
    assert proc.returncode == 0, proc.stdout
    bar = re.split('[\r\n]', proc.stdout.split('\ncontroller adaptive_rise')[0])[-1]
    assert re.fullmatch(r'experiment: 100%\|.*\| 4\.0/4\.0 s \[\d\d:\d\d<\d\d:\d\d\]', bar), bar
    summary = json.loads((out / 'metrics.json').read_text())
    assert provenance() == summary['provenance']
    assert read_bag(out / 'bag').provenance == provenance()
    _assert_recorded_run(summary, out, 'adaptive_rise_controller')
    _assert_markers_draw_the_ground_truth(out / 'bag')


def test_the_offline_simulator_gives_the_numbers_of_the_nodes(tmp_path):
    """
    One run over the nodes (composed, lockstep) and offline (``iwip sim``): the same metrics.

    The same core classes on the same samples (row k: the state at t_k, the torque applied
    from t_k): states and torques are equal, only the integrals' dt differ by rounding (the
    nodes' stamps are whole nanoseconds, the simulator's time a sum of periods; 3e-13
    relative measured). 1e-9 leaves room for that and none for a shifted or extra sample
    (one period is 4e-5 of the integrals; a step from 0 to the first torque of 442 N m
    would add 84 % to the torque variation). The settling time (a stamp, 0.5476 s: a
    shifted sample would move it by a period) alike. --duration 1.2 is honoured with sim2
    (15 s of its own): 6000 periods of 0.2 ms on both paths.
    """
    args = ['--duration', '1.2', '--scenario', 'sim2', '--preset', 'table2-tau-u',
            '--estimator', 'true', '--json']
    proc, _ = experiment(tmp_path, '--composed', *args)
    assert proc.returncode == 0, proc.stderr
    nodes = json.loads(proc.stdout.strip().splitlines()[-1])['metrics']
    sim = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'sim', *args],
                         capture_output=True, text=True, timeout=300)
    assert sim.returncode == 0, sim.stderr
    offline = json.loads(sim.stdout)['metrics']
    assert nodes['samples'] == offline['samples'] == 6000
    for group in ('tracking', 'theta1'):
        for key in ('ise', 'iae', 'rmse'):
            assert nodes[group][key] == pytest.approx(offline[group][key], rel=1e-9), (group, key)
    for key in ('e_tau', 'peak_torque', 'torque_tv'):
        assert nodes[key] == pytest.approx(offline[key], rel=1e-9), key
    assert nodes['settling_time'] == pytest.approx(offline['settling_time'], abs=1e-9)
    assert 0.0 < offline['settling_time'] < 1.2


@pytest.mark.parametrize('system,joints,args', [
    ('tora', ['cart_joint', 'rotor_joint'], ['--duration', '3', '--visualize']),
    ('acrobot', ['shoulder_joint', 'elbow_joint'],
     ['--duration', '5', '--controller', 'smc', '--composed']),
])
def test_a_class_one_system_runs_over_the_nodes_as_offline(tmp_path, system, joints, args):
    """
    ``iwip experiment --system``: the TORA (RISE, processes) and the acrobot (SMC, composed).

    The TORA's with ``--visualize``: its recorded markers draw the cart at q1.

    Regulated from q1 = 0.02 (m, rad) with the system's sensor noise, every sample recorded
    under the system's joint names, and the figures of ``iwip sim --system`` on the same
    samples: the same core objects; the last second is counted in samples (the nodes' t
    is whole-nanosecond stamps, the simulator's a sum of periods).
    """
    proc, out = experiment(tmp_path, '--system', system, '--json', *args)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary == json.loads((out / 'metrics.json').read_text())
    n = int(float(args[1]) * 1000) + 1
    assert summary['system'] == system and summary['fell'] is False
    assert summary['initial']['q1'] == 0.02 and summary['q1_max_last_second'] < 5e-3
    assert summary['messages']['ground_truth/joint_states'] == n, summary['messages']
    data = read_bag(out / 'bag')
    measured = data.get('joint_states')
    assert len(set(measured.t.tolist())) == n and set(measured.names) == set(joints)
    assert list(data.get('ground_truth/joint_states').names) == joints
    report = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'report', '--json',
                             str(out / 'bag')], capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    (run,) = json.loads(report.stdout)['runs']        # the bag tells its system: e = q1
    assert run['system'] == system, run
    assert run['metrics']['theta1']['iae'] == pytest.approx(summary['q1_iae'], rel=1e-9)
    sim = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'sim', '--system', system,
                          '--json', *(a for a in args if a not in ('--composed', '--visualize'))],
                         capture_output=True, text=True, timeout=300)
    assert sim.returncode == 0, sim.stderr
    offline = json.loads(sim.stdout)
    for key in ('q1_iae', 'q1_max_last_second', 'peak_torque'):
        assert summary[key] == pytest.approx(offline[key], rel=1e-9), key
    assert summary['final'] == pytest.approx(offline['final'], rel=1e-9)
    assert sorted(p.name for p in (out / 'figures').glob('*.png'))
    if '--visualize' in args:
        _assert_the_cart_is_drawn_at_q1(out / 'bag')


def _assert_the_cart_is_drawn_at_q1(bag):
    """Each recorded MarkerArray of a TORA run draws its cart centred at its sample's q1."""
    drawn = _drawn_at_samples(bag, 'cart', 'cart_joint')
    assert drawn, 'no marker of the cart was recorded'
    for cart, q1 in drawn:
        assert cart.pose.position.x == pytest.approx(q1, abs=1e-12)


def test_a_fall_exits_nonzero_with_a_message(tmp_path):
    proc, _ = experiment(tmp_path, '--preset', 'table5-theta0', '--estimator', 'true',
                         '--duration', '3')
    assert proc.returncode == 1
    assert 'fell' in proc.stderr


def test_a_node_that_fails_to_start_exits_nonzero(tmp_path):
    proc, _ = experiment(tmp_path, '--duration', '2', '-p', 'plant.theta0:=99.0')
    assert proc.returncode == 1
    assert 'plant' in proc.stderr and 'Traceback' not in proc.stderr


@pytest.mark.parametrize('args,names', [
    (['--scenario', 'nonsense'], "unknown scenario 'nonsense'"),
    (['-p', 'plant-theta0=1'], "'plant-theta0=1' is not [NODE.]NAME:=VALUE"),
    (['-p', 'smc_controller.switching_gain:=1.0'], 'no node smc_controller in this run'),
    (['--preset', 'nonsense'], "unknown preset 'nonsense'"),
    (['--duration', '0'], '--duration must be finite and > 0')])
def test_bad_arguments_exit_two_with_one_line_naming_them(tmp_path, args, names):
    proc, _ = experiment(tmp_path, *args)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], proc.stderr
    assert proc.stderr.startswith('iwip experiment: ') and names in proc.stderr, proc.stderr


def test_a_node_that_dies_is_noticed_at_once_with_its_log(tmp_path):
    """A refused parameter kills the controller: reported in seconds, with its log's end."""
    start = time.monotonic()
    proc, _ = experiment(tmp_path, '--duration', '2', '-p', 'rise_controller.ks:=-1.0')
    elapsed = time.monotonic() - start
    assert proc.returncode == 1
    assert 'node rise_controller exited' in proc.stderr and 'out of range' in proc.stderr
    assert 'Traceback' not in proc.stderr
    assert elapsed < 25.0, elapsed  # the graph wait gave up only after 30 s


def children(pid: int) -> list:
    """Return the pids whose parent is ``pid``."""
    found = []
    for entry in os.listdir('/proc'):
        try:
            with open(f'/proc/{entry}/stat') as stat:
                if int(stat.read().rsplit(')', 1)[1].split()[1]) == pid:
                    found.append(int(entry))
        except (OSError, ValueError, IndexError):
            continue
    return found


def test_ctrl_c_stops_the_nodes_and_exits_130_with_one_line(tmp_path):
    out = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'iwip_rise_ros', 'experiment', '--out',
                             str(out), '--duration', '60'], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, IWIP_PROGRESS='0'))
    mcap = out / 'bag' / 'bag.mcap'
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # until the recorder flushed a chunk of the loop
        if mcap.exists() and mcap.stat().st_size > 100_000:
            break
        time.sleep(0.2)
    nodes = children(proc.pid)
    assert len(nodes) == 4, nodes  # recorder, controller, differentiator, plant
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == ['iwip experiment: interrupted'] and stdout == ''
    for pid in nodes:
        assert not os.path.exists(f'/proc/{pid}'), f'node {pid} still running'
    assert (out / 'bag' / 'metadata.yaml').is_file()  # the recorder closed its bag
    assert read_bag(out / 'bag').counts['ground_truth/joint_states'] > 0
