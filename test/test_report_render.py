"""`fmfc report`'s claims and document from hand-built Findings, without flying anything.

test/report_expected.md holds what the report code gave for these Findings before it was
split into findings.py (the claims as data) and render.py (the prose), with its two
citations of a reading note outside the repository then replaced by docs/paper.md: the rendering must stay byte for byte the same.
Its parts start with a line `==== NAME ====`; to accept a deliberate change of the prose,
regenerate them with
`PYTHONPATH=. python test/test_report_render.py > test/report_expected.md`.
"""
from __future__ import annotations

import json
import math
import re
import sys
from datetime import datetime, timezone
from pathlib import Path

import pytest

from fmfc_ros.reproduction import findings as F
from fmfc_ros.reproduction.render import mark
from fmfc_ros.reproduction.report import Findings, ReportPlan, headline_markdown, render, results_json

HERE = Path(__file__).resolve().parent
EXPECTED = HERE / 'report_expected.md'
ROOT = Path('/report/docs')
NOW = datetime(2026, 12, 22, 3, 56, tzinfo=timezone.utc)
WALL_S = 528.0
COMMAND = 'fmfc report --jobs 2'
#: (vehicle mass, payload) in kg, as config/ gave them when the expected text was made.
PAYLOAD_MASSES_KG = (0.716, 0.3)

# scenario -> (ISE m^2 s, ISCI N^2 s) of Fuzzy PID, iPD, FiPD on the square.
GRAPH = {'nominal': ((0.1867, 2417.0), (0.0742, 1830.0), (0.0672, 1834.0)),
         'parameter_uncertainty': ((0.3483, 607.0), (0.0553, 458.0), (0.0530, 458.0)),
         'payload': ((0.3411, 4571.0), (0.1006, 3684.0), (0.0913, 3704.0)),
         'wind': ((1.4751, 2415.0), (0.0842, 1830.0), (0.0752, 1834.0))}
# The paper's inner loop: iPD worse than the Fuzzy PID in one scenario (3 of 4 ranked).
INNER = {'nominal': ((2.7100, 2429.0), (2.8654, 1864.0), (1.1715, 1868.0)),
         'parameter_uncertainty': ((4.5371, 612.0), (3.3054, 466.0), (1.2327, 466.0)),
         'payload': ((3.9827, 4605.0), (3.3338, 3762.0), (1.2933, 3782.0)),
         'wind': ((4.2109, 2429.0), (2.6191, 1865.0), (1.1309, 1873.0))}
# Tuned: iPD best in three scenarios, FiPD in one.
TUNED = {'nominal': ((0.1092, 2379.0), (0.0492, 1831.0), (0.0665, 1834.0)),
         'parameter_uncertainty': ((0.1802, 596.0), (0.0472, 458.0), (0.0526, 458.0)),
         'payload': ((0.1658, 4539.0), (0.0519, 3687.0), (0.0909, 3704.0)),
         'wind': ((0.6876, 2378.0), (0.0802, 1831.0), (0.0699, 1834.0))}
AGGRESSIVE = {'nominal': ((0.3169, 2234.0), (0.1771, 2219.0), (0.0855, 2221.0)),
              'wind': ((1.7723, 2235.0), (0.1873, 2219.0), (0.0928, 2221.0))}
HELD = {('circle', 'nominal'): ((0.6049, 2172.0), (0.0322, 2094.0), (0.0251, 2096.0)),
        ('circle', 'wind'): ((1.7406, 2173.0), (0.0418, 2094.0), (0.0317, 2095.0)),
        ('helix', 'nominal'): ((0.6036, 2172.0), (0.0198, 2089.0), (0.0229, 2091.0)),
        ('helix', 'wind'): ((1.7388, 2173.0), (0.0394, 2089.0), (0.0295, 2091.0))}
CONTROLLERS = ('fuzzy_pid', 'ipd', 'fipd')


def step(rise, settling, overshoot, error, drift, steady=True):
    return {'step_rad': math.radians(10.0), 'window_s': 40.0, 'steady_part_s': 10.0,
            'settling_band': 0.02, 'max_drift_percent_per_s': 0.01, 'rise_time_s': rise,
            'settling_time_s': settling, 'overshoot_percent': overshoot,
            'steady_error_percent': error, 'drift_percent_per_s': drift, 'steady': steady}


# loop -> setting -> the roll step's figures (as measured on 2026-12-24, 40 s window).
STEPS = {'pid': {'as_flown': step(0.0784, 0.2637, 4.542, -0.0072, 0.0013),
                 'attitude_alone': step(0.0784, 0.2622, 4.564, 0.0026, -0.0004)},
         'mav_pid': {'as_flown': step(0.6862, math.inf, 1.420, -4.9066, 0.0005),
                     'attitude_alone': step(0.6713, 2.2751, 3.634, 0.0, 0.0)}}
STEP_CONTEXT = {'longer_window_s': 80.0, 'longer_window_same': True, 'tilt_deg': 10.0, 'roll_moment_hub_n_m': -0.009106, 'mav_pid_integrator_n_m': 0.0042,
                'mav_pid_hub_at_cg_error_percent': -0.0003, 'mav_pid_hub_at_cg_steady': True}


def runs(trajectory: str, table: dict, scenarios, overrides: dict | None = None) -> list[dict]:
    out = []
    for s in scenarios:
        for c, (ise, isci) in zip(CONTROLLERS, table[s]):
            r = {'controller': c, 'trajectory': trajectory, 'scenario': s, 'ise': ise,
                 'isci': isci, 'end_reason': None}
            out.append(r if overrides is None else {**r, 'overrides': overrides})
    return out


def held_runs(trajectories, scenarios, scale: float = 1.0) -> list[dict]:
    return [{'controller': c, 'trajectory': t, 'scenario': s, 'ise': ise * scale, 'isci': isci}
            for t in trajectories for s in scenarios
            for c, (ise, isci) in zip(CONTROLLERS, HELD[(t, s)])]


def grid(controller: str, group: str) -> list[dict]:
    """36 candidates; FiPD's best has g = 1.5, so its anchored choice differs."""
    if controller == 'ipd':
        knobs = [{'kp_factor': p, 'kd_factor': d} for p in (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
                 for d in (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)]
    else:
        knobs = [{'error_scale_m': e, 'rate_scale_m_s': r, 'gain_factor': g}
                 for e in (0.25, 0.5, 1.0) for r in (0.5, 1.0, 2.0, 4.0) for g in (0.75, 1.0, 1.5)]
    rows = []
    for i, k in enumerate(knobs):
        ise = 0.25 + 0.01 * ((7 * i) % 36) + (0.5 if group == 'vertical' else 0.0)
        rows.append({'group': group, **k, 'ise': ise, 'isci': 13000.0 + 5 * i,
                     'max_error_m': 0.15 + 0.004 * i, 'overrides': {}})
    if controller == 'fuzzy_pid' and group == 'vertical':
        rows[-1].update(ise=math.inf, ended_early=True)
    return rows


def trap() -> dict:
    def run(ise, kp, share, end=None):
        return {'ise': ise, 'kp_z_max': kp, 'unstable_share': share, 'end_reason': end}
    return {'runs': {'narrow': {0.3: run(0.7198, 42.8, 0.715),
                                0.5: run(5.369, 42.8, 0.737, 'tilted past the limit at t = 9.1 s')},
                     'defaults': {0.3: run(0.0913, 29.9, 0.015), 0.5: run(0.1253, 33.0, 0.043)}},
            'radius': {0.0: 1.011, 0.3: 1.02, 0.5: 1.03},
            'unstable_rate_n': {0.0: 0.5, 0.3: 0.3, 0.5: 0.2},
            'rate_scale_m_s': {'narrow': 0.25, 'defaults': 2.0}, 'mass_kg': 0.716,
            'kp_zero_error': 8.3, 'kp_max': 42.8}


def control(scenarios) -> list[tuple[str, float, dict]]:
    out = []
    for g, scale in ((1.0, 1.0), (1.5, 0.8)):
        for c, index in (('ipd', 1), ('fipd', 2)):
            out += [(c, g, {'ise': GRAPH[s][index][0] * (scale if c == 'ipd' else scale + 0.05)})
                    for s in scenarios]
    return out


def hand_built(quick: bool = False) -> Findings:
    """A Findings like a full report's (every section present), or like `--quick`'s."""
    plan = ReportPlan.quick() if quick else ReportPlan()
    square = plan.square_scenarios
    graph = runs('square', GRAPH, square, {}) + runs('aggressive', AGGRESSIVE,
                                                     plan.aggressive_scenarios, {})
    equal = [True] * len(graph)
    equal[-1] = quick      # the full one: one run differs from the engine's
    mav = {'attitude_controller': {'controller_type': 'mav_pid'}}
    tuned = {} if quick else {c: [r for r in runs('square', TUNED, square, {'position_controller': {}})
                                  if r['controller'] == c] for c in ('fipd', 'ipd', 'fuzzy_pid')}
    tuning = {} if quick else {c: grid(c, 'vertical') + grid(c, 'horizontal')
                               for c in ('fipd', 'ipd', 'fuzzy_pid')}
    seeds = plan.seeds
    robust = [{'controller': c, 'runs': seeds, 'ise_mean': m, 'ise_std': s, 'isci_mean': i,
               'isci_std': 1.0, 'ise_max': m + 2 * s}
              for c, m, s, i in (('fuzzy_pid', 1.6512, 0.2701, 2312.0),
                                 ('ipd', 0.0868, 0.0031, 1733.0), ('fipd', 0.0756, 0.0011, 1737.0))]
    sweeps = {}
    for kind, values in (plan.sweep_values or {'payload': (0.0, 0.1, 0.3, 0.5),
                                               'wind': (0.0, 2.0, 5.0)}).items():
        rows = [{'controller': c, kind: v, 'ise': 0.07 * (1 + j) * (1 + v), 'isci': 1830.0 + 900 * v}
                for j, c in enumerate(CONTROLLERS) for v in values]
        sweeps[kind] = (rows, ROOT / 'figures' / f'sweep_{kind}.png')
    delays = {c: [(d, {'ise': base * (1 - d / 60)}) for d in plan.delays_ms]
              for c, base in (('fipd', 0.0672), ('ipd', 0.0742))}
    raw = {'ise': 0.5123, 'isci': 1900.0, 'end_reason': None}
    figures = [ROOT / 'figures' / f'{name}.png' for name in
               ('fig9_square_nominal', 'fig10_gains_square_nominal')] + \
              [ROOT / 'figures' / f'fig11_aggressive_{s}.png' for s in plan.aggressive_scenarios]
    return Findings(plan=plan, graph=graph, engine_equal=equal,
                    inner_loop=runs('square', INNER, square, mav),
                    step_responses=STEPS,
                    tuned=tuned, tuning=tuning,
                    held=held_runs(plan.held_out, plan.aggressive_scenarios),
                    held_tuned=[] if quick else held_runs(plan.held_out,
                                                          plan.aggressive_scenarios, 0.5),
                    robust_rows=robust, sweeps=sweeps,
                    control=[] if quick else control(square), trap=None if quick else trap(),
                    delays=delays, raw_estimator=raw if not quick else {**raw, 'end_reason': 'x'},
                    floor={'ise': 0.0458, 'seconds_below': 13.33, 'contact_height_m': 0.06},
                    versions={'fmfc_ros': '0.1.0', 'git commit': 'abc123', 'python': '3.11.7'},
                    figures=figures, step_context=STEP_CONTEXT)


def rendered() -> dict[str, str]:
    """Every text the report writes, for both hand-built Findings."""
    out = {}
    for name, quick in (('full', False), ('quick', True)):
        f = hand_built(quick)
        out[f'render {name}'] = render(f, ROOT, WALL_S, COMMAND, now=NOW)
        out[f'headline {name}'] = headline_markdown(f)
        out[f'results.json {name}'] = json.dumps(results_json(f, now=NOW), indent=1) + '\n'
    return out


def expected() -> dict[str, str]:
    parts = re.split(r'^==== (.+) ====\n', EXPECTED.read_text(), flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


@pytest.fixture(autouse=True)
def _payload_masses(monkeypatch):
    """The payload sentence reads the vehicle's mass from config/: pinned here."""
    monkeypatch.setattr(F, 'payload_masses_kg', lambda: PAYLOAD_MASSES_KG)


def test_the_report_renders_byte_for_byte_what_it_rendered_before_the_split():
    want, got = expected(), rendered()
    assert sorted(got) == sorted(want)
    for name in want:
        assert got[name] == want[name], name


# -- the claims as data ------------------------------------------------------------------
def test_the_claims_carry_their_numbers_and_whether_they_hold():
    claims = {c.key: c for c in F.claims(hand_built())}
    assert list(claims) == ['ranking', 'margin', 'robustness', 'thrust', 'tuned_ranking',
                            'inner_loop_ranking']
    ranking = claims['ranking']
    assert ranking.holds and ranking.numbers['ranked'] == list(GRAPH)
    margin = claims['margin']
    assert margin.holds is False
    assert margin.numbers['ours']['nominal'] == pytest.approx(1 - 0.0672 / 0.0742)
    assert margin.numbers['paper_low'] == pytest.approx(1 - 0.2475 / 0.3321)  # uncertainty
    assert claims['thrust'].holds and claims['thrust'].numbers['isci'] == {
        'fuzzy_pid': 2417.0, 'ipd': 1830.0, 'fipd': 1834.0}
    tuned = claims['tuned_ranking']
    assert tuned.holds is False and tuned.numbers['fipd_first'] == ['wind']
    assert claims['inner_loop_ranking'].numbers['ranked'] == [
        'parameter_uncertainty', 'payload', 'wind']
    assert all(c.sentence.endswith('.') for c in claims.values())


def test_a_claim_with_nothing_to_compare_is_not_measured():
    """The quick plan flies the nominal scenario alone: no disturbance, no robustness verdict."""
    claims = {c.key: c for c in F.claims(hand_built(quick=True))}
    assert claims['robustness'].holds is None and claims['robustness'].numbers['ratios'] == {}
    assert 'tuned_ranking' not in claims
    assert mark(None) == '**Not measured**'


def test_every_difference_is_backed_by_a_run_or_marked_as_a_hypothesis():
    differences = F.differences(hand_built())
    assert [d.key for d in differences] == ['ise_scale', 'ground_floor', 'delay', 'inner_loop',
                                            'estimator', 'plant', 'isci_uncertainty',
                                            'isci_payload', 'wind']
    by_key = {d.key: d for d in differences}
    assert '*hypothesis*' in by_key['plant'].sentence
    assert by_key['ground_floor'].numbers['share_of_fipd'] == pytest.approx(0.0458 / 0.0672)
    assert by_key['isci_payload'].numbers['mass_ratio_squared'] == pytest.approx((1.016 / 0.716) ** 2)
    assert 'docs/paper.md' in by_key['estimator'].sentence
    assert not any('READING' in d.sentence for d in differences)   # cites the repository only


def test_the_comparisons_behind_the_tables():
    f = hand_built()
    agreement = F.engine_agreement(f)
    assert (agreement.equal, agreement.total) == (len(f.graph) - 1, len(f.graph))
    assert agreement.different == ['aggressive-wind-fipd']
    assert F.held_out_wins(f.held) == (3, 4)     # helix nominal: iPD's
    gains = F.gain_control(f.control)
    assert [row.gain_factor for row in gains.rows] == [1.0, 1.5]
    assert gains.rows[0].ipd_ise == pytest.approx(sum(v[1][0] for v in GRAPH.values()))
    assert gains.high_ipd_beats_fipd_defaults is True
    assert F.margin(0.5, 1.0) == 0.5
    assert F.ranking(f.graph, 'square', 'nominal') == ['fipd', 'ipd', 'fuzzy_pid']


def test_the_tuning_choice_is_anchored_for_fipd_alone():
    choices = {(c.controller, c.group): c for c in F.tuning_choices(hand_built())}
    fipd = choices[('fipd', 'vertical')]
    assert fipd.anchored and fipd.chosen['gain_factor'] == 1.0
    ipd = choices[('ipd', 'horizontal')]
    assert not ipd.anchored and ipd.chosen['ise'] == min(r['ise'] for r in ipd.rows)



def test_the_step_sentences_say_which_responses_were_not_steady_and_how_mav_pid_ends():
    steady = F.step_sentences(STEPS, STEP_CONTEXT)
    assert steady[0].startswith('Every response was at its steady behaviour at the end of the '
                                '40 s window')
    assert steady[0].endswith('Flown again for 80 s, every figure of the table is the same.')
    assert 'As flown, mav_pid never stays in the band (steady-state error -4.9 %)' in steady[1]
    assert 'it settles in 2.275 s (steady-state error 0.0 %)' in steady[1]
    assert 'less than that: it cannot take the whole moment.' in steady[1]
    drifting = {**STEPS, 'mav_pid': {**STEPS['mav_pid'], 'as_flown': {
        **STEPS['mav_pid']['as_flown'], 'steady': False}}}
    strong = {**STEP_CONTEXT, 'mav_pid_integrator_n_m': 0.02, 'mav_pid_hub_at_cg_steady': False,
              'longer_window_same': False}
    unsteady = F.step_sentences(drifting, strong)
    assert unsteady[0].startswith('Not at its steady behaviour at the end of the 40 s window')
    assert ': mav_pid (as flown); those figures depend on the window.' in unsteady[0]
    assert unsteady[0].endswith('the table\'s figures change: the window is too short.')
    assert '(not at its steady behaviour at the end of the window)' in unsteady[1]
    assert unsteady[1].endswith(', enough to take it.')
    assert F.step_sentences({}, {}) == []

if __name__ == '__main__':
    # Regenerate test/report_expected.md (after a deliberate change of the prose).
    F.payload_masses_kg = lambda: PAYLOAD_MASSES_KG
    sys.stdout.write(''.join(f'==== {name} ====\n{text}' for name, text in rendered().items()))
