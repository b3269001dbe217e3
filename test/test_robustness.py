"""The verdicts of docs/robustness.md (tools/workflows/robustness.py), without running maps."""
import math

from iwip_rise_ros.tools.workflows.robustness import _verdict, CONTROLLERS, MEASURES
import pytest


@pytest.mark.parametrize('a, b, low, said', [
    (4.0, 3.0, False, 'A is ahead'),          # a larger region
    (3.0, 4.0, False, 'B is ahead'),
    (0.1, 0.2, True, 'A is ahead'),           # a smaller worst IAE
    (0.2, 0.1, True, 'B is ahead'),
    (math.inf, 0.1, True, 'B is ahead'),      # a fall inside the set loses
    (2.0, 2.0, False, 'a tie'),
    (math.nan, 2.0, False, 'not comparable'),  # no run of A stayed up
])
def test_the_better_value_of_a_measure_is_named(a, b, low, said):
    assert _verdict(a, b, low, 'A', 'B') == said


def test_adaptive_rise_is_judged_against_the_robust_smc_on_every_measure():
    """Issue 20: the adaptive rows on every map, beside smc-robust."""
    assert {'adaptive-rise-nominal', 'adaptive-rise-robust', 'smc-robust'} <= set(CONTROLLERS)
    assert [low for key, _, low in MEASURES if key == 'inner_worst_iae'] == [True]
    assert all(not low for key, _, low in MEASURES if key != 'inner_worst_iae')


def test_each_class_one_system_gets_its_maps_rise_against_smc(tmp_path):
    """A TORA section at a small scale: both maps, hand-picked and tuned, counted and drawn."""
    from iwip_rise_ros.tools.workflows.robustness import (class_one_presets, class_one_section,
                                                          run_class_one)
    presets = ('tora-rise', 'tora-smc', 'tora-rise-robust', 'tora-smc-robust')
    assert class_one_presets('tora') == tuple(zip(('rise', 'smc') * 2, presets))
    (maps, results), = run_class_one(('tora',), scale=0.2, progress=False).values()
    assert set(results) == {(p, m) for p in presets for m in maps}
    (k_name, k), (m_name, m) = maps['uncertainty'][0]
    assert (k_name, m_name) == ('plant.k', 'plant.m')
    assert k.tolist() == pytest.approx([0.5 * 186.3, 1.25 * 186.3, 2.0 * 186.3])
    for columns in results.values():
        assert len(columns['fell']) == 9 and columns['samples'].max() == 20000
    doc = tmp_path / 'robustness.md'
    lines = class_one_section('tora', maps, results, tmp_path / 'figures', doc)
    regulated = {key: int((~r['fell'] & (r['settling_time'] < math.inf)).sum())
                 for key, r in results.items()}
    for preset in presets:
        row = next(line for line in lines if line.startswith('| uncertainty')
                   and f'`{preset}`' in line)
        assert f"/ {regulated[(preset, 'uncertainty')]} of 9" in row, row
        assert regulated[(preset, 'uncertainty')] > 0, preset
    assert any(line.startswith('- attraction, `tora-rise-robust` against `tora-smc-robust`: '
                               'RISE regulates') for line in lines)
    assert (tmp_path / 'figures' / 'tora.png').stat().st_size > 10_000
