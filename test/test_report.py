"""`fmfc report` end to end on a small configuration (its own module: the suite's longest
test, so that it runs beside the others rather than after them)."""
import json
import subprocess
import sys

import pytest


@pytest.mark.dds
@pytest.mark.timeout(1500)    # 166 s idle; the report subprocess has its own 900 s
def test_report_runs_end_to_end_on_a_small_configuration(ros_domain, tmp_path):
    from fmfc_ros.reproduction.report import README_BEGIN, README_END
    out = tmp_path / 'docs' / 'results.md'
    out.parent.mkdir()
    readme = tmp_path / 'README.md'
    readme.write_text(f'# title\n\n{README_BEGIN}\nTHE-PREVIOUS-BLOCK\n{README_END}\n\nrest\n')
    result = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'report', '--quick',
                             '--out', str(out), '--runs', str(tmp_path / 'runs'),
                             '--readme', str(readme)],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    text = out.read_text()
    for heading in ('## What is reproduced', '## Table 5 over the node graph',
                    "## Table 5 with the paper's inner loop (mav_pid)", '## Figures 9 and 10',
                    '## Robustness study', '## The fuzzy scaling factors', '## How this was made'):
        assert heading in text
    # Every sentence of the differences is backed by a run or marked as a hypothesis.
    assert '*hypothesis*' in text and 'ground floor' in text
    headline = readme.read_text()
    assert 'THE-PREVIOUS-BLOCK' not in headline and '<!-- fmfc-table: table5 -->' in headline
    assert headline.startswith('# title') and headline.endswith('rest\n')
    tables = json.loads((out.parent / 'results.json').read_text())['tables']
    assert set(tables) == {'table5', 'table5_mav_pid'} and len(tables['table5']) == 3
    assert 'give the same ISE and ISCI bit for bit.' in text
    for figure in ('fig9_square_nominal.png', 'fig10_gains_square_nominal.png',
                   'fig11_aggressive_nominal.png', 'sweep_payload.png', 'sweep_wind.png'):
        png = out.parent / 'figures' / figure
        assert png.read_bytes()[:4] == b'\x89PNG' and f'figures/{figure}' in text
