"""The paper's protocol: the reduced table over the graph equals the engine's, studies on
a process pool equal those on a Dask cluster (the report command: test_report.py)."""
import json

import pytest

from fmfc_ros.engine.batch import run_specs
from fmfc_ros.reproduction.studies import robustness_rows, robustness_specs, sweep_specs
from fmfc_ros.reproduction.table import protocol_runs, run_engine, run_graph, table5_markdown, write_outputs


@pytest.mark.dds
@pytest.mark.timeout(1200)    # several graph runs
def test_reduced_table_over_the_graph_equals_the_engine_and_resumes(ros_domain, tmp_path):
    runs = protocol_runs(square_scenarios=('nominal', 'wind'), aggressive_scenarios=(),
                         duration_s=5.0)
    assert len(runs) == 6
    graph = run_graph(runs, tmp_path / 'table', jobs=2)
    engine = run_engine(runs, jobs=2)
    for g, e in zip(graph, engine):
        assert (g['trajectory'], g['scenario'], g['controller']) == \
            (e['trajectory'], e['scenario'], e['controller'])
        assert (g['ise'], g['isci']) == (e['ise'], e['isci']), g['controller']
        assert (tmp_path / 'table' / f"{g['trajectory']}-{g['scenario']}-{g['controller']}" /
                'bag' / 'metadata.yaml').is_file()
    # A second call finds every run complete and reads it back instead of flying it.
    again = run_graph(runs, tmp_path / 'table', jobs=2)
    assert all(r.get('resumed') for r in again)
    assert [(r['ise'], r['isci']) for r in again] == [(r['ise'], r['isci']) for r in graph]
    files = write_outputs(graph, tmp_path / 'table')
    assert [f.name for f in files] == ['table.md', 'table.csv', 'runs.json']
    markdown = table5_markdown(graph)
    assert '(0.7969)' in markdown and '(2031)' in markdown  # the paper's values beside ours
    rows = json.loads((tmp_path / 'table' / 'runs.json').read_text())
    engine_keys = set(engine[0])
    assert all(set(r) <= engine_keys | {'resumed'} for r in rows)


def test_a_study_on_a_dask_cluster_gives_the_process_pools_numbers():
    from distributed import LocalCluster
    specs = sweep_specs('payload', (0.0, 0.4), controllers=('ipd', 'fipd'), duration_s=8.0)
    specs += robustness_specs(2, controllers=('fipd',), duration_s=8.0)
    pool = run_specs(specs, jobs=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        dask = run_specs(specs, scheduler=cluster.scheduler_address)
    assert [(r['ise'], r['isci']) for r in dask] == [(r['ise'], r['isci']) for r in pool]
    rows = robustness_rows(specs[-2:], pool[-2:])
    assert rows[0]['runs'] == 2 and rows[0]['ise_std'] > 0.0  # the seeds really differ


def test_tuning_candidates_are_anchored_to_table_4_and_the_defaults_are_on_the_grid():
    from fmfc_ros.graph.run_spec import RunSpec, node_parameters
    from fmfc_ros.reproduction.tuning import (ERROR_SCALES_M, GAIN_FACTORS, RATE_SCALES_M_S, TUNING_CASES,
                                 Candidate, candidates, tuning_run_count)
    base = node_parameters(RunSpec())['position_controller']
    for group, axes in (('horizontal', (0, 1)), ('vertical', (2,))):
        axis = axes[0]
        default = Candidate(group, base['fipd.error_scale_m'][axis],
                            base['fipd.error_rate_scale_m_s'][axis], 1.0)
        assert default in candidates(group)
        values = default.overrides(base)
        # The config's scales are the g = 1 anchor, rounded to 4 decimals.
        for key in ('fipd.kp_scale', 'fipd.kd_scale'):
            assert values[key][axis] == pytest.approx(base[key][axis], abs=6e-5)
        doubled = Candidate(group, 0.5, 1.0, 2.0).overrides(base)
        assert doubled['fipd.kp_scale'][axis] == pytest.approx(2.0 * values['fipd.kp_scale'][axis])
        other = 2 if group == 'horizontal' else 0
        assert doubled['fipd.kp_scale'][other] == base['fipd.kp_scale'][other]
    assert tuning_run_count() == len(TUNING_CASES) * len(ERROR_SCALES_M) * len(GAIN_FACTORS) * \
        sum(len(v) for v in RATE_SCALES_M_S.values())


def test_the_narrow_tuning_candidate_fails_with_a_payload_and_the_defaults_do_not():
    from fmfc_ros.reproduction.tuning import narrow_tuning_trap
    trap = narrow_tuning_trap()
    narrow, defaults = trap['runs']['narrow'], trap['runs']['defaults']
    for kg in narrow:
        # Failing: an ISE far above the defaults', or a crash that ends the run early
        # (sim_node/safety.py), which the defaults never do.
        assert narrow[kg]['end_reason'] or narrow[kg]['ise'] > 5.0 * defaults[kg]['ise']
        assert defaults[kg]['end_reason'] is None
        assert narrow[kg]['unstable_share'] > 5.0 * defaults[kg]['unstable_share']
    # Some gain pair the scheduler can choose makes the frozen vertical loop unstable.
    assert trap['radius'][0.0] > 1.0 and trap['kp_max'] > 4.0 * trap['kp_zero_error']
