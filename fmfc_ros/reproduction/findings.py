"""What ``fmfc report`` measured, and the paper's claims computed from it, as data.

``Findings`` holds every run the report made; the functions here turn it into comparisons
(rankings, margins, ratios) and into claims and differences, each a value with the
numbers that decide it and the sentence that states it. Nothing here flies a run or
formats a document (``fmfc_ros.reproduction.render`` does), so that the claims can be
tested on hand-built Findings.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from fmfc_ros.reproduction.paper import CONTROLLER_TITLES, CONTROLLERS, SCENARIO_TITLES, SCENARIOS, TABLE_5

PAPER_INNER_LOOP = 'mav_pid'
#: Table 5's order by ISE, lowest first, in every scenario.
PAPER_RANKING = ['fipd', 'ipd', 'fuzzy_pid']
#: How far (as a fraction of iPD's ISE) FiPD's margin may lie outside the paper's range
#: and still count as reproduced.
MARGIN_TOLERANCE = 0.05


@dataclass(frozen=True)
class ReportPlan:
    square_scenarios: tuple[str, ...] = SCENARIOS
    aggressive_scenarios: tuple[str, ...] = ('nominal', 'wind')
    held_out: tuple[str, ...] = ('circle', 'helix')
    duration_s: float | None = None
    seeds: int = 10
    sweep_values: dict[str, tuple[float, ...]] | None = None
    tuning: bool = True
    delays_ms: tuple[float, ...] = (0.0, 10.0, 18.0)
    airframes: bool = True                  # the study on every packaged airframe
    calibration: bool = True                # one unknown fitted on one cell of Table 5

    @classmethod
    def quick(cls) -> 'ReportPlan':
        return cls(square_scenarios=('nominal',), aggressive_scenarios=('nominal',),
                   held_out=('circle',), duration_s=6.0, seeds=2,
                   sweep_values={'payload': (0.0, 0.5), 'wind': (0.0, 5.0)}, tuning=False,
                   delays_ms=(0.0, 10.0), calibration=False)


@dataclass
class Findings:
    plan: ReportPlan
    graph: list[dict]                       # Table 5 + aggressive over the graph
    engine_equal: list[bool]                # the same runs in-process: equal bit for bit?
    inner_loop: list[dict]                  # the square with the paper's inner loop
    #: The roll step per inner loop and plant setting (fmfc_ros.engine.step_response):
    #: loop -> setting -> figures, every setting of SETTINGS for every loop.
    step_responses: dict[str, dict[str, dict]]
    tuned: dict[str, list[dict]]            # controller -> its square runs, tuned gains
    tuning: dict[str, list[dict]]           # controller -> its grid rows
    held: list[dict]
    held_tuned: list[dict]
    robust_rows: list[dict]
    sweeps: dict[str, tuple[list[dict], Path]]
    control: list[tuple[str, float, dict]]
    trap: dict | None
    delays: dict[str, list[tuple[float, dict]]]
    raw_estimator: dict | None
    floor: dict[str, float]
    #: What made the report, read before it wrote anything: its own figures in the checkout
    #: would otherwise mark the commit `-dirty`.
    versions: dict[str, str]
    figures: list[Path] = field(default_factory=list)
    #: What the plant and the paper's inner loop give beside the step: the hub-drag
    #: moment in a held tilt (``step_response.held_tilt_drag``) and the largest torque of
    #: mav_pid's integrator (``mav_pid_integrator_torque``); empty: not computed.
    step_context: dict[str, Any] = field(default_factory=dict)
    airframes: list[dict] = field(default_factory=list)   # fmfc_ros.reproduction.airframes rows
    calibration: list[dict] = field(default_factory=list)  # reproduction.calibration's fits


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims: whether our runs reproduce it (None: nothing here to
    compare), the numbers that decide it, and the sentence that states both."""
    key: str
    holds: bool | None
    numbers: dict[str, Any]
    sentence: str


@dataclass(frozen=True)
class Difference:
    """Where our figures differ from the paper's and why, with the numbers behind it."""
    key: str
    numbers: dict[str, Any]
    sentence: str


# -- comparisons -------------------------------------------------------------------------
def by(results: Sequence[dict], trajectory: str = 'square') -> dict[tuple[str, str], dict]:
    return {(r['scenario'], r['controller']): r for r in results if r['trajectory'] == trajectory}


def ranking(results: Sequence[dict], trajectory: str, scenario: str) -> list[str]:
    """The controllers by ISE, lowest first."""
    rows = [r for r in results if r['trajectory'] == trajectory and r['scenario'] == scenario]
    return [r['controller'] for r in sorted(rows, key=lambda r: r['ise'])]


def ranked_as_the_paper(results: Sequence[dict], scenarios: Sequence[str]) -> list[str]:
    """The scenarios of the square where the ranking is Table 5's."""
    return [s for s in scenarios if ranking(results, 'square', s) == PAPER_RANKING]


def margin(better: float, worse: float) -> float:
    """How much lower ``better`` is than ``worse``, as a fraction of ``worse``."""
    return 1.0 - better / worse


def ise_over_paper(results: Sequence[dict], scenarios: Sequence[str]) -> dict[tuple[str, str], float]:
    """(scenario, controller) -> our ISE over Table 5's."""
    b = by(results)
    return {(s, c): b[(s, c)]['ise'] / TABLE_5[(s, c)][0] for s in scenarios for c in CONTROLLERS}


def fipd_margins(results: Sequence[dict], scenarios: Sequence[str]) -> dict[str, tuple[float, float]]:
    """scenario -> FiPD's ISE margin over iPD's: (ours, the paper's)."""
    b = by(results)
    return {s: (margin(b[(s, 'fipd')]['ise'], b[(s, 'ipd')]['ise']),
                margin(TABLE_5[(s, 'fipd')][0], TABLE_5[(s, 'ipd')][0])) for s in scenarios}


def disturbance_ratios(results: Sequence[dict], scenarios: Sequence[str]
                       ) -> dict[tuple[str, str], tuple[float, float]]:
    """(disturbed scenario, controller) -> ISE over nominal ISE: (ours, the paper's)."""
    b = by(results)
    return {(s, c): (b[(s, c)]['ise'] / b[('nominal', c)]['ise'],
                     TABLE_5[(s, c)][0] / TABLE_5[('nominal', c)][0])
            for s in scenarios if s != 'nominal' for c in CONTROLLERS}


@dataclass(frozen=True)
class EngineAgreement:
    equal: int
    total: int
    different: list[str]       # trajectory-scenario-controller of each run that differs


def engine_agreement(f: Findings) -> EngineAgreement:
    """How many graph runs the in-process engine repeated bit for bit."""
    return EngineAgreement(sum(f.engine_equal), len(f.engine_equal),
                           [g['trajectory'] + '-' + g['scenario'] + '-' + g['controller']
                            for g, ok in zip(f.graph, f.engine_equal) if not ok])


def held_out_wins(held: Sequence[dict]) -> tuple[int, int]:
    """(cases where FiPD has the lowest ISE, held-out cases)."""
    cases = list(dict.fromkeys((r['trajectory'], r['scenario']) for r in held))
    return sum(1 for t, s in cases if ranking(held, t, s)[0] == 'fipd'), len(cases)


@dataclass(frozen=True)
class GainRow:
    gain_factor: float
    ipd_ise: float             # summed over Table 5's scenarios
    fipd_ise: float


@dataclass(frozen=True)
class GainControl:
    """FiPD and iPD with their gains times the same factors: adaptation or more gain?"""
    rows: list[GainRow]
    high_factor: float | None = None           # the last factor (None: only one)
    high_ipd_ise: float | None = None          # iPD's ISE at it
    fipd_defaults_ise: float | None = None     # FiPD's at the first factor
    high_ipd_beats_fipd_defaults: bool | None = None


def gain_control(control: Sequence[tuple[str, float, dict]]) -> GainControl:
    def total(controller: str, g: float) -> float:
        return sum(r['ise'] for c, gg, r in control if c == controller and gg == g)
    factors = list(dict.fromkeys(c[1] for c in control))
    rows = [GainRow(g, total('ipd', g), total('fipd', g)) for g in factors]
    if len(factors) < 2:
        return GainControl(rows)
    ipd_hi, fipd_1 = total('ipd', factors[-1]), total('fipd', factors[0])
    return GainControl(rows, factors[-1], ipd_hi, fipd_1, ipd_hi < fipd_1)


@dataclass(frozen=True)
class TuningChoice:
    controller: str
    group: str                 # 'vertical' or 'horizontal'
    rows: list[dict]           # the group's candidates
    anchored: bool             # FiPD: its best with g = 1 (its defaults); others: best of all
    chosen: dict


def tuning_choices(f: Findings) -> list[TuningChoice]:
    from fmfc_ros.reproduction.tuning import best
    out = []
    for controller, rows in f.tuning.items():
        for group in ('vertical', 'horizontal'):
            group_rows = [r for r in rows if r['group'] == group]
            anchored = controller == 'fipd'
            out.append(TuningChoice(controller, group, group_rows, anchored,
                                    best(group_rows, anchored=anchored)))
    return out


def payload_masses_kg() -> tuple[float, float]:
    """(vehicle mass, the payload scenario's extra mass), from the configuration."""
    from fmfc_ros.graph.run_spec import RunSpec, node_parameters
    sim = node_parameters(RunSpec(scenario='payload'))['sim_node']
    return sim['vehicle.mass_kg'], sim['scenarios.payload.payload_kg']


# -- the claims --------------------------------------------------------------------------
def _titles(scenarios: Sequence[str]) -> str:
    return ", ".join(SCENARIO_TITLES[s] for s in scenarios)


def _ranking_claim(f: Findings, scen: list[str]) -> Claim:
    ranked = ranked_as_the_paper(f.graph, scen)
    return Claim('ranking', len(ranked) == len(scen), {'ranked': ranked, 'scenarios': scen},
                 f'FiPD < iPD < Fuzzy PID in ISE on the square (Table 5, all four scenarios): '
                 f'{len(ranked)} of {len(scen)} scenarios here'
                 + (f' ({_titles(ranked)})' if ranked else '') + '.')


def _margin_claim(f: Findings, scen: list[str]) -> Claim:
    margins = fipd_margins(f.graph, scen)
    ours = {s: m[0] for s, m in margins.items()}
    paper = {s: m[1] for s, m in margins.items()}
    low, high = min(paper.values()), max(paper.values())
    inside = [s for s in scen if low - MARGIN_TOLERANCE <= ours[s] <= high + MARGIN_TOLERANCE]
    return Claim('margin', len(inside) == len(scen),
                 {'ours': ours, 'paper': paper, 'paper_low': low, 'paper_high': high,
                  'inside': inside},
                 f'FiPD\'s ISE is {low:.0%}-{high:.0%} below iPD\'s (the paper\'s Table 5): here '
                 f'{min(ours.values()):.0%}-{max(ours.values()):.0%} '
                 f'({", ".join(f"{SCENARIO_TITLES[s]} {ours[s]:.0%}" for s in scen)}).')


def _robustness_claim(f: Findings, scen: list[str]) -> Claim:
    b = by(f.graph)
    ratios = {s: (b[(s, 'fipd')]['ise'] / b[('nominal', 'fipd')]['ise'],
                  b[(s, 'ipd')]['ise'] / b[('nominal', 'ipd')]['ise'])
              for s in scen if s != 'nominal'}
    holds = [fi < ip for fi, ip in ratios.values()]
    return Claim('robustness', all(holds) if holds else None, {'ratios': ratios},
                 'FiPD\'s ISE changes less than iPD\'s under the disturbances (the paper\'s '
                 'robustness claim; ISE / nominal ISE, FiPD vs iPD): '
                 + '; '.join(f'{SCENARIO_TITLES[s]} {fi:.2f}x vs {ip:.2f}x'
                             for s, (fi, ip) in ratios.items()) + '.')


def _thrust_claim(f: Findings) -> Claim:
    b = by(f.graph)
    fz, ip, fi = (b[('nominal', c)]['isci'] for c in ('fuzzy_pid', 'ipd', 'fipd'))
    return Claim('thrust', fz > ip and fz > fi, {'isci': {'fuzzy_pid': fz, 'ipd': ip, 'fipd': fi}},
                 f'The Fuzzy PID spends the most thrust (ISCI, nominal): {fz:.0f} vs iPD '
                 f'{ip:.0f} and FiPD {fi:.0f} here (the paper: 2383, 2031, 2025).')


def _tuned_claim(f: Findings, scen: list[str]) -> Claim:
    tuned = [r for rows in f.tuned.values() for r in rows]
    surviving = ranked_as_the_paper(tuned, scen)
    fipd_first = [s for s in scen if ranking(tuned, 'square', s)[0] == 'fipd']
    return Claim('tuned_ranking', len(surviving) == len(scen),
                 {'ranked': surviving, 'fipd_first': fipd_first},
                 f'With every controller tuned on the same grid budget, FiPD < iPD < Fuzzy PID '
                 f'holds in {len(surviving)} of {len(scen)} scenarios and FiPD is best in '
                 f'{len(fipd_first)} of {len(scen)}.')


def _inner_loop_claim(f: Findings, scen: list[str]) -> Claim:
    ranked = ranked_as_the_paper(f.inner_loop, scen)
    return Claim('inner_loop_ranking', len(ranked) == len(scen), {'ranked': ranked},
                 f'With the paper\'s inner loop ({PAPER_INNER_LOOP}) the ranking FiPD < iPD < '
                 f'Fuzzy PID holds in {len(ranked)} of {len(scen)} scenarios.')


def claims(f: Findings) -> list[Claim]:
    """The paper's claims, each with whether our runs reproduce it and the figures."""
    scen = list(f.plan.square_scenarios)
    out = [_ranking_claim(f, scen), _margin_claim(f, scen)]
    if 'nominal' in scen:
        out += [_robustness_claim(f, scen), _thrust_claim(f)]
    if f.tuned:
        out.append(_tuned_claim(f, scen))
    if f.inner_loop:
        out.append(_inner_loop_claim(f, scen))
    return out


# -- where we differ ---------------------------------------------------------------------
def _ise_scale(f: Findings) -> Difference:
    ratios = {c: r for (_, c), r in ise_over_paper(f.graph, ['nominal']).items()}
    return Difference('ise_scale', {'nominal_ratios': ratios},
                      '**Our ISE is smaller than the paper\'s**: per scenario and controller, '
                      'ours / the paper\'s ISE is in the table below; nominal '
                      + ', '.join(f'{CONTROLLER_TITLES[c]} {ratios[c]:.2f}' for c in CONTROLLERS)
                      + '.')


def _ground_floor(f: Findings) -> Difference:
    floor = f.floor
    share = floor['ise'] / by(f.graph)[('nominal', 'fipd')]['ise']
    return Difference(
        'ground_floor', {**floor, 'share_of_fipd': share},
        f'**The ground floor.** The vehicle rests at its contact height '
        f'({floor["contact_height_m"]:.2f} m) while the square\'s reference is below '
        f'it, before take-off and after landing ({floor["seconds_below"]:.1f} s of '
        f'the 50 s): even a perfect tracker pays {floor["ise"]:.4f} m^2 s of ISE '
        f'there (computed from the trajectory and the contact height), '
        f'{share:.0%} of FiPD\'s nominal ISE.')


def _delay(f: Findings) -> Difference:
    rows = f.delays['fipd']
    change = rows[-1][1]['ise'] / rows[0][1]['ise'] - 1
    return Difference(
        'delay', {'fipd_ise': {d: r['ise'] for d, r in rows}, 'change_at_longest': change},
        '**Transport delay** (the paper\'s Sec. 6 blames its loop\'s delays for a '
        'worse estimate) does not explain the gap by itself: with the rotor commands '
        'taking effect later (`fmfc simulate --command-delay-ms`, this report\'s '
        'runs), FiPD\'s nominal ISE is '
        + ', '.join(f'{r["ise"]:.4f} at {d:g} ms' for d, r in rows)
        + f' ({change:+.1%} at {rows[-1][0]:g} ms); '
        f'beyond about 18 ms the loop flips (benchmarks/delay_margin.py).')


def _inner_loop(f: Findings) -> Difference:
    inner, b = by(f.inner_loop), by(f.graph)
    ise = {(loop, c): runs[('nominal', c)]['ise'] for loop, runs in
           ((PAPER_INNER_LOOP, inner), ('pid', b)) for c in ('fipd', 'ipd')}
    rise = {loop: f.step_responses[loop]['as_flown']['rise_time_s']
            for loop in (PAPER_INNER_LOOP, 'pid')}
    return Difference(
        'inner_loop', {'nominal_ise': ise, 'rise_time_s': rise},
        f'**The inner loop.** The paper flew Kamel et al.\'s PID attitude '
        f'controller; ours by default is a PID with pole-placed gains '
        f'(docs/control.md; not tuned on the results). With the paper\'s '
        f'({PAPER_INNER_LOOP}, this report\'s runs) FiPD\'s nominal ISE is '
        f'{ise[(PAPER_INNER_LOOP, "fipd")]:.4f} against {ise[("pid", "fipd")]:.4f}, iPD\'s '
        f'{ise[(PAPER_INNER_LOOP, "ipd")]:.4f} against {ise[("pid", "ipd")]:.4f}: its '
        f'{math.degrees(f.step_responses[PAPER_INNER_LOOP]["as_flown"]["step_rad"]):g} degree '
        f'roll step rises in {rise[PAPER_INNER_LOOP]:.3f} s against {rise["pid"]:.3f} s (the '
        f'step responses below).')


def _settled(r: dict) -> str:
    """How a step response ends, for a sentence."""
    error = f'steady-state error {round(r["steady_error_percent"], 1) + 0.0:.1f} %'
    if math.isinf(r['settling_time_s']):
        return f'never stays in the band ({error})'
    return f'settles in {r["settling_time_s"]:.3f} s ({error})'


def step_sentences(steps: dict[str, dict[str, dict]], context: dict[str, Any]) -> list[str]:
    """What the roll steps show (``steps``: loop -> setting -> figures), each sentence
    computed from them: whether every response was steady at the end of its window, how
    the paper's inner loop ends in each setting, and (``context``, when given, from
    ``report.step_experiments``) whether a longer window prints the same table, how it
    ends with only the hub height removed, and the hub-drag moment of a held tilt against
    mav_pid's largest integrator torque."""
    responses = [(loop, setting, r) for loop, by_setting in steps.items()
                 for setting, r in by_setting.items()]
    if not responses:
        return []
    first = responses[0][2]
    unsteady = [f'{loop} ({setting.replace("_", " ")})' for loop, setting, r in responses
                if not r['steady']]
    window = (f'the {first["window_s"]:g} s window (over its last {first["steady_part_s"]:g} s, '
              f'a slope below {first["max_drift_percent_per_s"]:g} % of the step per s and in or '
              f'out of the band throughout)')
    out = [f'Every response was at its steady behaviour at the end of {window}.' if not unsteady
           else f'Not at its steady behaviour at the end of {window}: {", ".join(unsteady)}; '
                'those figures depend on the window.']
    if 'longer_window_s' in context:
        out[0] += (f' Flown again for {context["longer_window_s"]:g} s, '
                   + ('every figure of the table is the same.' if context['longer_window_same']
                      else 'the table\'s figures change: the window is too short.'))
    paper = steps.get(PAPER_INNER_LOOP, {})
    if {'as_flown', 'attitude_alone'} <= set(paper):
        sentence = (f'As flown, {PAPER_INNER_LOOP} {_settled(paper["as_flown"])}; with the attitude '
                    f'dynamics alone it {_settled(paper["attitude_alone"])}.')
        if context:
            moment, torque = abs(context['roll_moment_hub_n_m']), context['mav_pid_integrator_n_m']
            towards = ('towards level' if context['roll_moment_hub_n_m'] * context['tilt_deg'] < 0
                       else 'further over')
            sentence += (f' With only the rotor plane moved to the centre of gravity (rotor drag '
                         f'and rolling moment kept) its steady-state error is '
                         f'{round(context["mav_pid_hub_at_cg_error_percent"], 1) + 0.0:.1f} %'
                         + ('' if context['mav_pid_hub_at_cg_steady'] else
                            ' (not at its steady behaviour at the end of the window)')
                         + f'. In a held {context["tilt_deg"]:g} degree tilt the hub-height drag '
                         f'rolls the vehicle {towards} with {moment:.2g} N m (docs/plant.md); '
                         f'{PAPER_INNER_LOOP}\'s integrator can ask for at most {torque:.2g} N m '
                         '(roll_int_gain x max_integrator_error x Jx)'
                         + (', less than that: it cannot take the whole moment.'
                            if torque < moment else ', enough to take it.'))
        out.append(sentence)
    return out


def _estimator(f: Findings) -> Difference:
    raw = f.raw_estimator
    outcome = (f'the run ended early ({raw["end_reason"]})' if raw['end_reason']
               else f'its ISE is {raw["ise"]:.4f}')
    return Difference(
        'estimator', {'ise': raw['ise'], 'end_reason': raw['end_reason']},
        f'**The estimator.** Ours filters the acceleration estimate and the '
        f'applied input alike (docs/control.md, with its stability margin); with the '
        f'raw finite-difference estimate docs/paper.md warns about '
        f'(`model_free.estimator: raw`, this report\'s run) {outcome}.')


PLANT_HYPOTHESIS = Difference(
    'plant', {},
    '**The simulator and the transport.** The paper\'s loop ran through Gazebo, '
    'ROS 1 and a Simulink fuzzy node; ours is lockstep over DDS with our own '
    'plant (docs/plant.md). That the difference in plant and transport accounts for '
    'the rest of the gap is a *hypothesis*, not measured here: the paper gives '
    'neither its plant\'s parameters beyond Table 3 nor its loop\'s timing.')


def _isci_uncertainty(f: Findings) -> Difference:
    b = by(f.graph)
    ratio = b[('parameter_uncertainty', 'fipd')]['isci'] / b[('nominal', 'fipd')]['isci']
    return Difference(
        'isci_uncertainty', {'fipd_ratio': ratio},
        f'**ISCI under parameter uncertainty is {ratio:.2f}x the nominal one**, '
        'the paper\'s about 2x: with the plant\'s C_f twice the controllers\' '
        f'value, hovering needs half the commanded thrust, so u1^2 falls by four '
        f'(0.25x); no reading of the paper\'s sentence gives its column '
        '(docs/paper.md).')


def _isci_payload(f: Findings) -> Difference:
    b = by(f.graph)
    m, extra = payload_masses_kg()
    ratio = b[('payload', 'ipd')]['isci'] / b[('nominal', 'ipd')]['isci']
    squared = ((m + extra) / m) ** 2
    paper = TABLE_5[("payload", "ipd")][1] / TABLE_5[("nominal", "ipd")][1]
    return Difference(
        'isci_payload', {'ipd_ratio': ratio, 'mass_ratio_squared': squared, 'paper_ratio': paper},
        f'**Payload ISCI** is {ratio:.2f}x nominal for iPD, the squared mass '
        f'ratio ({m + extra:.3f}/{m:.3f})^2 = {squared:.2f} (the paper: {paper:.2f}).')


WIND_PROFILE = Difference(
    'wind', {},
    '**Wind** is our own profile (the paper\'s Figure 8 is missing; '
    'config/scenarios.yaml: a time-varying mean with an oscillation and seeded '
    'gusts along x, constant along y).')


def differences(f: Findings) -> list[Difference]:
    """Where and why our figures differ from the paper's: each sentence with the figure
    that backs it (a run of this report, named) or marked as a hypothesis."""
    scen = list(f.plan.square_scenarios)
    out = []
    if 'nominal' in scen:
        out += [_ise_scale(f), _ground_floor(f)]
    if f.delays.get('fipd'):
        out.append(_delay(f))
    if f.inner_loop and 'nominal' in scen:
        out.append(_inner_loop(f))
    if f.raw_estimator is not None:
        out.append(_estimator(f))
    out.append(PLANT_HYPOTHESIS)
    if 'parameter_uncertainty' in scen and 'nominal' in scen:
        out.append(_isci_uncertainty(f))
    if 'payload' in scen and 'nominal' in scen:
        out.append(_isci_payload(f))
    if 'wind' in scen:
        out.append(WIND_PROFILE)
    return out
