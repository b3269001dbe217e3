"""
``iwip reproduce --quick --offline``: the paper's qualitative findings, without ROS.

The offline simulator gives the numbers of the ROS nodes (test_experiment checks one run both
ways), so the findings are checked here in seconds rather than minutes over DDS.
"""
import json
import os
import re
import subprocess
import sys

from iwip_rise_ros.recording.provenance import describe, provenance
from iwip_rise_ros.tools import cli
from iwip_rise_ros.tools.workflows.reproduce import cases, finding, PATHS
import pytest


@pytest.fixture(scope='module')
def reproduction(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('reproduce')
    doc, results = tmp / 'reproduction.md', tmp / 'results.json'
    proc = subprocess.run([sys.executable, '-m', 'iwip_rise_ros', 'reproduce', '--quick',
                           '--offline', '--runs', str(tmp / 'runs'), '--doc', str(doc),
                           '--json-out', str(results), '--json'], capture_output=True,
                          text=True, timeout=300, env=dict(os.environ, IWIP_PROGRESS='1'))
    assert proc.returncode == 0, proc.stderr[-2000:]
    saved = json.loads(results.read_text())
    assert json.loads(proc.stdout) == saved  # --json prints what --json-out wrote
    assert saved['path'] == PATHS[True] == 'offline simulator'
    return doc.read_text(), saved['runs'], cases(quick=True), proc.stderr


@pytest.mark.parametrize('table', ['table3', 'table4'])
@pytest.mark.parametrize('key', ['iae', 'ise'])
def test_rise_beats_the_paper_like_smc(reproduction, table, key):
    """Table 3 (+20 %) and Table 4 (disturbances), with the tau = u reading of Table 2."""
    _, results, selected, _ = reproduction
    result = finding(results, selected, table, key, ('smc', 'smc-paper-like'),
                     ('rise', 'table2-tau-u'))
    assert result['holds'], result


@pytest.mark.parametrize('key', ['e_tau', 'torque_tv'])
def test_levant_beats_the_finite_difference_under_noise(reproduction, key):
    """Table 6 analog, preset table2-theta0: Levant lowers E_tau and the torque variation."""
    _, results, selected, _ = reproduction
    result = finding(results, selected, 'table6', key, ('rise-fd', 'table2-theta0'),
                     ('rise-levant', 'table2-theta0'))
    assert result['holds'], result


def test_report_sets_every_table_beside_the_paper(reproduction):
    doc, results, selected, _ = reproduction
    for title in ('Table 3', 'Table 4', 'Table 6', 'Table 7', 'Errata'):
        assert title in doc
    assert doc.count('| IAE |') >= 4 and '![' in doc
    assert 'holds vs well-tuned SMC' in doc
    assert 'numbers from the\noffline simulator;' in doc and 'ROS nodes' not in doc.split('##')[0]
    assert set(results) == {c.name for c in selected}
    assert all('metrics' in s for s in results.values() if not s.get('fell'))


def test_each_sensitivity_sweep_concludes_what_its_rows_show(reproduction):
    """The sentence under each sweep counts its 'yes' rows (no fixed text)."""
    doc = reproduction[0].split('## Sensitivity')[1].split('## Errata')[0]
    assert "each sweep's ends, in runs as short as the cases'." in doc
    sweeps = re.findall(r'\n\|---[-|]*\n((?:\|.*\|\n)+)\n(.*): holds at (\S+(?: one)?) of the '
                        r'(\d) values swept\.', doc)
    assert len(sweeps) == 3, doc
    for rows, claim, held, total in sweeps:
        wins = [line.endswith('| yes |') for line in rows.splitlines()]
        assert int(total) == len(wins) == 2, claim
        assert held == {0: 'none', len(wins): 'every one'}.get(sum(wins), str(sum(wins))), claim
    assert 'Levant lowers both E_tau and the torque variation against the finite difference: ' \
           'holds at every one' in doc


def test_report_and_results_record_the_code_and_the_bar_ends_its_line(reproduction):
    doc, results, selected, stderr = reproduction
    assert f'**Code.** {describe()}.' in doc
    assert all(s['provenance'] == provenance() for s in results.values() if 'metrics' in s)
    last = re.split('[\r\n]', stderr.rstrip('\n'))[-1]
    n = len(selected)
    assert re.match(rf'reproduce: 100%\|.*\| {n}/{n} \[[\d:]+<', last), last


def test_reuse_keeps_the_path_that_made_the_numbers(tmp_path, capsys):
    """--reuse --offline refuses summaries made over the ROS nodes (files before --offline)."""
    saved = tmp_path / 'results.json'
    saved.write_text(json.dumps({'runs': {}, 'seconds': 1.0}))
    code = cli.main(['reproduce', '--reuse', '--offline', '--json-out', str(saved), '--runs',
                     str(tmp_path / 'runs'), '--doc', str(tmp_path / 'reproduction.md')])
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        f'iwip reproduce: --offline: the runs of {saved} came from the ROS nodes, composed '
        'lockstep')
    assert not (tmp_path / 'reproduction.md').exists()
