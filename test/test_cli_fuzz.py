"""Every command and every option of ``fmfc`` under generated values (issue 31): whatever
the command line, ``fmfc`` exits 0 or 2, an error is one line on stderr, and nothing ends
in a traceback.

The commands and their options are read from the parser itself (``build_parser``), so an
option added later is driven too without touching this file. Values are drawn from what
breaks command lines (negative, zero, NaN, inf, huge, empty, non-ASCII, wrong types,
``--set`` typos, missing, existing and unwritable paths, a real small bag), and an option
may come twice. The cheap commands (``params``, ``foxglove-layout``, ``plant``, ``bag
info/metrics/plot/compare/recover/replay``) run for real; the others (runs and processes:
``simulate``, ``launch``, ``run``, ``table``, ``study``, ``sweep``, ``tune``, ``report``,
``bag play``) run every check and stop at the dry-run hook (``FMFC_DRY_RUN=1``:
``fmfc_ros.cli.options.stop_before_running``), the validation itself untouched.

Deterministic: hypothesis derandomised (conftest.py's profile), no example database. The
number of command lines tried is printed at the end of the session (conftest.py).
"""
import argparse
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from fmfc_ros.cli import build_parser
from fmfc_ros.cli.options import DRY_RUN_ENV
from test_bag_play import make_bag
from test_cli_validation import run

#: Generated command lines per command (a command with few options runs out sooner).
EXAMPLES = 60

NUMBERS = ('-5', '0', '-0', '1', '2', '3', '0.5', '12', '20', '1e-9', 'nan', 'NaN', 'inf',
           '-inf', '1e308', '1e400', '9' * 40, '10000001', '0x10', '1_0', '٣')
WORDS = ('', ' ', 'é', '日本語', 'abc', 'true', '[1, 2]', 'fipd', 'ipd', 'fuzzy_pid', 'square',
         'hover', 'circle', 'external', 'nominal', 'wind', 'payload', 'sim_node', 'realtime',
         'lockstep', 'exec', '-', '--', 'a\nb', 'tcp://127.0.0.1:1', '127.0.0.1:0', ':',
         'hummingbird', '/a/b', 'odometry', '(', '.*')
SETS = ('position_controller.fipd.kp_scale=[1,1,1]', 'position_controller.fipd.kp_scal=[1,1,1]',
        'position_controller.fipd.kp_scale=[1,1]', 'nonode.x=1', 'sim_node.duration_s=-5',
        'sim_node.duration_s=.nan', 'sim_node.duration_s=' + '9' * 400,
        'sim_node.odometry_noise.enabled=true', 'sim_node.odometry_noise.seed=-1',
        'sim_node.scenarios.wind.wind.mean_m_s=[1,2]', 'sim_node.scenarios.wnd.payload_kg=1',
        'sim_node.scenarios.payload.payload_kg=-1', 'sim_node.scenarios.names=[nominal]',
        'trajectory_generator.trajectories.square.duration_s=.inf',
        'attitude_controller.controller_type=mav_pid', 'position_controller.controller_type=x',
        'foxglove_bridge.port=1', 'x', '=', 'a.b=', 'a.b=[', 'sim_node.mode=é')

COMMANDS: dict[tuple[str, ...], argparse.ArgumentParser] = {}


def _walk(parser: argparse.ArgumentParser, path: tuple[str, ...]) -> None:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        COMMANDS[path] = parser
    for action in subs:
        for name, sub in action.choices.items():
            _walk(sub, path + (name,))


_walk(build_parser(), ())


@pytest.fixture(scope='module')
def workdir(tmp_path_factory):
    """A working directory for the commands (their relative default outputs land here),
    and the paths the values draw from."""
    root = tmp_path_factory.mktemp('fuzz')
    (root / 'a_file.txt').write_text('not a bag\n')
    (root / 'a_dir').mkdir()
    (root / 'existing.md').write_text('# x\n')
    make_bag(root / 'run_a' / 'bag')
    paths = (str(root / 'run_a' / 'bag'), str(root / 'a_file.txt'), str(root / 'a_dir'),
             str(root / 'existing.md'), str(root / 'missing'), str(root / 'missing' / 'x.png'),
             str(root / 'a_file.txt' / 'below'), 'out.md', 'out.json', 'figures', 'x.csv',
             'x.parquet', 'x.png', '/proc/nope/x', 'n' * 300)
    return root, paths


def _values(action: argparse.Action, paths) -> st.SearchStrategy[list[str]]:
    generic = st.one_of(st.sampled_from(NUMBERS + WORDS + SETS + paths),
                        st.text(st.characters(blacklist_categories=('Cs',),
                                              blacklist_characters='\x00'), max_size=6))
    one = (st.one_of(st.sampled_from(sorted(map(str, action.choices))), generic)
           if action.choices else generic)
    nargs = action.nargs
    if nargs == 0:
        return st.just([])
    if nargs is None:
        return st.lists(one, min_size=1, max_size=1)
    if nargs == '?':
        return st.lists(one, max_size=1)
    if nargs == '+':
        return st.lists(one, min_size=1, max_size=3)
    if nargs in ('*', argparse.REMAINDER):
        return st.lists(one, max_size=3)
    return st.lists(one, min_size=nargs, max_size=nargs)


@st.composite
def command_lines(draw, path, parser, paths):
    options = [a for a in parser._actions if a.option_strings]
    positionals = [a for a in parser._actions if not a.option_strings]
    argv = list(path)
    last = []   # an option that takes the rest of the line goes last
    for action in draw(st.lists(st.sampled_from(options), max_size=5)):   # repeats allowed
        words = [draw(st.sampled_from(action.option_strings)), *draw(_values(action, paths))]
        (last if action.nargs == argparse.REMAINDER else argv).extend(words)
    for action in positionals:
        argv += draw(_values(action, paths))
    return argv + last


@pytest.mark.parametrize('command', sorted(COMMANDS), ids=' '.join)
def test_every_command_line_exits_0_or_2_with_one_line_and_no_traceback(
        command, workdir, monkeypatch, record_property):
    root, paths = workdir
    monkeypatch.setenv(DRY_RUN_ENV, '1')
    tried = []

    @settings(max_examples=EXAMPLES, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(argv=command_lines(command, COMMANDS[command], paths))
    def check(argv):
        tried.append(argv)
        code, err = run(argv, root)
        assert code in (0, 2), (argv, code, err)
        assert 'Traceback' not in err, (argv, err)
        if code == 2:
            lines = err.rstrip('\n').split('\n')
            assert len(lines) == 1 and lines[0].startswith('fmfc') and ': error: ' in lines[0], \
                (argv, err)

    check()
    record_property('fuzz_inputs', len(tried))
    assert tried


def test_the_readme_says_how_many_command_lines_are_tried():
    readme = (Path(__file__).resolve().parent.parent / 'README.md').read_text()
    assert (f'{EXAMPLES * len(COMMANDS)} command lines ({EXAMPLES} for each of the '
            f'{len(COMMANDS)} commands)') in readme


def test_no_option_takes_a_bare_number():
    """``type=float`` lets NaN, inf and negatives through and ``type=int`` any integer: a
    numeric option declares the Spec it sets (``fmfc_ros.cli.options.from_spec``) or
    ``finite_float``, and is then checked like every other."""
    bare = [f'fmfc {" ".join(path)} {"/".join(action.option_strings) or action.dest}'
            for path, parser in COMMANDS.items() for action in parser._actions
            if action.type in (float, int)]
    assert bare == []
