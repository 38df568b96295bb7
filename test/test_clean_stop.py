"""Clean stops: every node (`fmfc run NODE`), `fmfc launch` and `fmfc bag play` exit 0 with
no traceback on SIGINT or SIGTERM at any moment (starting, waiting for peers, flying,
writing the bag), and a bag being written stays valid.

The processes are started as `fmfc launch` starts its nodes, with both signals blocked
until the package's entry point takes them over (fmfc_ros.runtime.stop): a signal sent at any
moment, even while the interpreter is still starting, is then delivered to the handler.
From a plain shell the first ~0.1-0.2 s of interpreter start-up, before any of the
package's code runs, still have the default actions (docs/graph.md, "Stopping"); the
last test covers that start from a shell after it.
"""
from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmfc_ros.bag.reader import BagReader
from fmfc_ros.runtime import stop
from fmfc_ros.runtime.stop import blocked_in_children

pytestmark = pytest.mark.dds
NODES = ('sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
         'metrics_recorder')
#: Seconds after the start: at once, while Python starts, while the node starts (imports,
#: kernels), once it is up, and one drawn at random (seeded: reproducible).
MOMENTS = (0.0, 0.05, 0.6, 2.5)
RNG = random.Random(12)


def moments(name: str) -> list[float]:
    return [*MOMENTS, round(RNG.uniform(0.0, 4.0), 3)]


def fmfc(*args: str, blocked: bool = True) -> subprocess.Popen:
    command = [sys.executable, '-m', 'fmfc_ros.cli', *args]
    if not blocked:
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with blocked_in_children():
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop_at(process: subprocess.Popen, delay_s: float, sig: int) -> tuple[str, str]:
    time.sleep(delay_s)
    process.send_signal(sig)
    try:
        return process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()


def check_clean(process, out, err, what) -> None:
    assert process.returncode == 0, (what, process.returncode, err[-2000:])
    assert 'Traceback' not in out + err, (what, (out + err)[-3000:])


def signals():
    """SIGINT and SIGTERM alternately."""
    while True:
        yield signal.SIGINT
        yield signal.SIGTERM


@pytest.mark.parametrize('name', NODES)
def test_each_node_alone_stops_cleanly_at_any_moment(ros_domain, tmp_path, name):
    sigs = signals()
    for k, delay in enumerate(moments(name)):
        extra = ['-p', f'bag_path:={tmp_path / f"bag{k}"}'] if name == 'metrics_recorder' else []
        process = fmfc('run', name, '--ros-args', '-r', '__ns:=/hummingbird', *extra)
        out, err = stop_at(process, delay, next(sigs))
        check_clean(process, out, err, f'{name} stopped after {delay} s')
        bag = tmp_path / f'bag{k}'
        if bag.exists():
            with BagReader(bag) as reader:   # written in full, never left half done
                reader.topics()


def test_a_launch_stops_cleanly_starting_flying_and_writing(ros_domain, tmp_path):
    sigs = signals()
    for k, delay in enumerate((*moments('launch'), 7.0, 12.0)):
        out_dir = tmp_path / f'run{k}'
        # Laps of the soak square for 600 s of sim time: lockstep cannot finish it before
        # the last moment (12 s of wall time would need 50x real time), so the late moments
        # always stop a flight (a 40 s square once ended by itself before 12 s here).
        process = fmfc('launch', '--out', str(out_dir), '--trajectory', 'soak', '--duration',
                       '600', '--quiet', '--json')
        out, err = stop_at(process, delay, next(sigs))
        check_clean(process, out, err, f'fmfc launch stopped after {delay} s')
        if (out_dir / 'bag').exists():
            with BagReader(out_dir / 'bag') as reader:
                reader.topics()
        stats_path, summary_path = out_dir / 'sim_stats.json', out_dir / 'summary.json'
        if stats_path.exists():
            stats = json.loads(stats_path.read_text())
            assert stats['stopped_by'] in ('SIGINT', 'SIGTERM')
            if stats['steps'] and summary_path.exists():
                # The flight ends at the stop: the simulator is stopped first, so the
                # recorder's inputs go quiet and it has everything the simulator sent (a
                # recorder stopped while the loop still flew drained to its limit, 10 s
                # later, with the simulator's last 10 s of messages never recorded).
                summary = json.loads(summary_path.read_text())
                assert summary['drain']['ended_by'] == 'quiet', (delay, summary['drain'])
                received = {topic: counts['received']
                            for topic, counts in summary['topics'].items()}
                for topic, published in stats['published'].items():
                    assert received.get(topic) == published, (delay, topic, published, received)


def catches_sigterm(pid: int) -> bool:
    """Whether the process has a SIGTERM handler (/proc: SigCgt). Python installs none of
    its own, so this is the moment the package's entry point took the signals over."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False
    caught = int(next(line.split()[1] for line in status.splitlines()
                      if line.startswith('SigCgt:')), 16)
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def test_started_from_a_shell_a_node_stops_cleanly_once_its_code_runs(ros_domain):
    """Without the blocked start: from the moment the package's code has taken the
    signals over (seen in /proc, not guessed from a delay: at load 6 a fixed 0.3 s once
    fell inside the interpreter's start-up), at any moment after it."""
    sigs = signals()
    for delay in (0.0, 0.3, 1.5):
        process = fmfc('run', 'position_controller', blocked=False)
        while not catches_sigterm(process.pid):     # a hang ends at the test's time limit
            assert process.poll() is None, 'the node exited before taking the signals over'
            time.sleep(0.01)
        out, err = stop_at(process, delay, next(sigs))
        check_clean(process, out, err, f'position_controller from a shell, {delay} s after '
                                       'its handlers were installed')


STOPPED_RECORDER = '''
import os, signal, sys
from fmfc_ros.runtime import stop
stop.install()
from fmfc_ros.bag.writer import BagWriter
from fmfc_ros.nodes import metrics_recorder

where, bag = sys.argv[1], sys.argv[2]
def stop_now():
    os.kill(os.getpid(), signal.SIGTERM)
if where == 'writing the bag header':
    add_metadata = BagWriter.add_metadata
    def stopped_add_metadata(self, *args, **kwargs):
        stop_now()
        return add_metadata(self, *args, **kwargs)
    BagWriter.add_metadata = stopped_add_metadata
else:
    set_up = metrics_recorder.MetricsRecorderNode._set_up
    def stopped_set_up(self):
        stop_now()
        return set_up(self)
    metrics_recorder.MetricsRecorderNode._set_up = stopped_set_up
sys.exit(metrics_recorder.main(['metrics_recorder', '--ros-args', '-p', 'bag_path:=' + bag]))
'''


@pytest.mark.parametrize('where', ['writing the bag header', 'subscribing, after the bag is open'])
def test_a_recorder_stopped_while_it_starts_leaves_a_readable_bag(ros_domain, tmp_path, where):
    """The stop lands at the worst moments of the recorder's start-up, deterministically (a
    fresh-clone run once caught one by chance: an unreadable MCAP). The bag is begun whole
    and finished, empty but readable, and the recorder exits 0."""
    bag = tmp_path / 'bag'
    proc = subprocess.run([sys.executable, '-c', STOPPED_RECORDER, where, str(bag)],
                          capture_output=True, text=True, timeout=120)
    check_clean(proc, proc.stdout, proc.stderr, where)
    with BagReader(bag) as reader:
        assert reader.message_count == 0
        assert any(name.startswith('fmfc_ros/parameters') for name in reader.metadata())


STOPPED_IMPORT = '''
import os, signal, sys
sys.path.insert(0, sys.argv[1])
from fmfc_ros import entry
entry.EXECUTABLES['stopped_while_importing'] = 'stopped_module'
sys.exit(entry.run('stopped_while_importing', []))
'''

STOPPED_MODULE = '''
import os, signal
os.kill(os.getpid(), signal.SIGTERM)   # the stop lands in the middle of this import
import json, decimal                   # more imports, as numpy's C extensions load
print('imported whole', flush=True)

def main(argv):
    print('main ran', flush=True)
    return 0
'''


def test_a_stop_during_an_import_lets_the_import_finish_then_exits_0(tmp_path):
    """A stop that lands inside an import is deferred to its end (raised inside it, numpy's
    C-extension import turned it into an ImportError and exit 1 in a fresh-clone run); the
    executable then exits 0 without running its main."""
    (tmp_path / 'stopped_module.py').write_text(STOPPED_MODULE)
    proc = subprocess.run([sys.executable, '-c', STOPPED_IMPORT, str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    check_clean(proc, proc.stdout, proc.stderr, 'a stop during an import')
    assert proc.stdout.splitlines() == ['imported whole']


STACKS_ASKED = '''
import os, threading, time
from fmfc_ros.runtime import stop
stop.install()
def waiting_in_a_callback():
    time.sleep(30)
threading.Thread(target=waiting_in_a_callback, name='worker', daemon=True).start()
time.sleep(0.2)
os.kill(os.getpid(), stop.STACK_SIGNAL)
print('still running', flush=True)
'''


def test_a_process_asked_for_its_stacks_prints_every_thread_and_goes_on():
    """What `fmfc launch` sends a node that ignored SIGINT before it escalates: the stacks
    land in the node's log (launch.log) and the process is not harmed."""
    proc = subprocess.run([sys.executable, '-c', STACKS_ASKED], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and proc.stdout == 'still running\n', proc.stderr
    assert 'waiting_in_a_callback' in proc.stderr and 'Current thread' in proc.stderr, proc.stderr


HUNG_TEARDOWN = '''
import ctypes, sys
from fmfc_ros.runtime.process import finish_within
done = []
finish_within(30.0, [lambda: done.append(1), lambda: done.append(2)])
print('finished', done, flush=True)
def hang_holding_the_gil():
    ctypes.PyDLL(None).sleep(120)   # a C call that keeps the GIL, as rclpy's hang did
finish_within(0.5, [hang_holding_the_gil], work_done=sys.argv[1] == 'done')
print('never printed', flush=True)
'''


@pytest.mark.parametrize('work', ['done', 'failed'])
def test_a_dds_teardown_that_hangs_holding_the_gil_ends_the_process_and_says_where(work):
    """In 2 of 14 fresh-clone suite runs a forked node hung in rclpy's destroy_node after
    writing its files, inside a C++ call that keeps the GIL (a Python timer could not end
    it): the teardown has a time limit that holds then too and prints every thread's stack;
    the process then ends by stop.TEARDOWN_HUNG_SIGNAL if its work was done (fmfc launch
    warns, the run stands), with exit code 1 if it had failed (the failure still shows)."""
    proc = subprocess.run([sys.executable, '-c', HUNG_TEARDOWN, work], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == (-stop.TEARDOWN_HUNG_SIGNAL if work == 'done' else 1), proc.stderr
    assert proc.stdout == 'finished [1, 2]\n'
    assert 'Timeout (0:00:00.500000)!' in proc.stderr, proc.stderr
    assert 'hang_holding_the_gil' in proc.stderr, proc.stderr


def test_a_node_whose_teardown_hung_after_its_work_is_a_warning_not_a_failed_run():
    from fmfc_ros.runtime.launcher import LaunchResult
    hung = -stop.TEARDOWN_HUNG_SIGNAL
    result = LaunchResult({'sim_node': 0, 'attitude_controller': hung}, 0, False, 1.0)
    assert result.ok and result.failed == {} and result.teardown_hung == ['attitude_controller']
    assert LaunchResult({'sim_node': hung}, hung, False, 1.0).ok   # the simulator's own
    for code in (1, 2, -9, -15):   # a failure, a refusal, killed, terminated: the run failed
        other = LaunchResult({'sim_node': 0, 'attitude_controller': code}, 0, False, 1.0)
        assert not other.ok and other.failed == {'attitude_controller': code}


SLOW_START = '''
import sys, time
from fmfc_ros.runtime import process
process.START_STACK_DUMP_S = 0.5
def build_slowly():
    time.sleep(2.0)   # a start that takes too long (a node stuck before it is ready)
    return 'built'
code = process.run_ros_process('slow_start', build_slowly, lambda obj: print(obj, flush=True),
                               args=[])
time.sleep(1.0)   # the watch was cancelled: no second dump after the start
sys.exit(code)
'''


def test_a_process_slow_to_start_prints_where_it_is_once_and_goes_on(ros_domain):
    """The start watch: a node that has not built its object START_STACK_DUMP_S after it
    began prints every thread's stack (so a lockstep start that times out says where the
    missing node was), then starts as usual."""
    proc = subprocess.run([sys.executable, '-c', SLOW_START], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and proc.stdout == 'built\n', proc.stderr
    assert proc.stderr.count('Timeout (0:00:00.500000)!') == 1, proc.stderr
    assert 'build_slowly' in proc.stderr, proc.stderr
