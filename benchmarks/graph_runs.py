"""Shared by the graph benchmarks: one `fmfc launch` run in a subprocess on its own
localhost-only DDS domain, returning launch's JSON report and the simulator's timing
statistics (sim_stats.json).

``launch(..., source=DIR)`` runs the package from the source tree DIR (``PYTHONPATH``;
its ``config/`` is found beside it), so one benchmark can fly an older commit's tree and
this one alternately with the same interpreter and wheels. ``cpu=True`` samples the CPU
time of every process the launch starts (``/proc``, every ``CPU_SAMPLE_S``) and adds
``report['cpu']``: per node, CPU seconds over the whole run and over the simulator's
flight (the last ``flight_s`` of wall time before the simulator exited)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fmfc_ros.runtime.domains import process_domain_id  # noqa: E402

CPU_SAMPLE_S = 0.05
NODES = ('sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
         'metrics_recorder', 'fmfc')
_TICK_S = os.sysconf('SC_CLK_TCK')


def baseline_tree(rev: str, repo: Path) -> Path:
    """``git archive`` of ``rev`` in a temp directory (made once per rev), to run from."""
    sha = subprocess.run(['git', '-C', str(repo), 'rev-parse', rev], capture_output=True,
                         text=True, check=True).stdout.strip()
    tree = Path(tempfile.gettempdir()) / f'fmfc-baseline-{sha[:12]}'
    if not (tree / 'package.xml').is_file():
        tree.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(['git', '-C', str(repo), 'archive', '--format=tar', sha],
                                 capture_output=True, check=True).stdout
        with tempfile.TemporaryFile() as f:
            f.write(archive)
            f.seek(0)
            with tarfile.open(fileobj=f) as tar:
                tar.extractall(tree, filter='data')
    return tree


def shadow_distribution(tree: Path) -> Path:
    """A directory whose ``fmfc_ros`` distribution metadata stands, for ``tree``, in front of
    the installed one: its entry points are the installed package's whose module ``tree``
    has. An older tree run with the installed metadata met entry points of controllers it
    does not have (lee) and refused to start."""
    import importlib.metadata as md
    shadow = tree.parent / f'{tree.name}-dist'
    info = shadow / 'fmfc_ros-0.0.0.dist-info'
    if not (info / 'entry_points.txt').is_file():
        info.mkdir(parents=True, exist_ok=True)
        (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: fmfc_ros\nVersion: 0.0.0\n')
        groups: dict[str, list[str]] = {}
        for entry in md.distribution('fmfc_ros').entry_points:
            module = entry.value.split(':', 1)[0]
            if (tree / (module.replace('.', '/') + '.py')).is_file():
                groups.setdefault(entry.group, []).append(f'{entry.name} = {entry.value}')
        (info / 'entry_points.txt').write_text(''.join(
            f'[{group}]\n' + ''.join(line + '\n' for line in lines) + '\n'
            for group, lines in groups.items()))
    return shadow


def _children() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                stat = f.read()
        except OSError:
            continue
        ppid = int(stat.rsplit(')', 1)[1].split()[1])
        kids.setdefault(ppid, []).append(int(entry))
    return kids


def _cpu_s(pid: int) -> tuple[str, float] | None:
    """The node a process runs (from its command line) and its CPU seconds so far."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            # NUL-separated, or one string with spaces (a forked node's title, zygote.py)
            argv = f.read().replace(b'\0', b' ').split()
    except OSError:
        return None
    names = [Path(a.decode(errors='replace')).name for a in argv[:3]]
    name = next((n for n in names if n in NODES), None)
    if name is None and b'fmfc_ros.cli' in argv:
        name = 'fmfc'
    if name is None:
        return None
    return name, (int(fields[11]) + int(fields[12])) / _TICK_S


def _sample(root: int) -> dict[int, tuple[str, float]]:
    kids, seen, todo = _children(), {}, [root]
    while todo:
        pid = todo.pop()
        got = _cpu_s(pid)
        if got is not None:
            seen[pid] = got
        todo += kids.get(pid, [])
    return seen


def launch(*args: str, env: dict[str, str] | None = None, timeout: float = 900.0,
           source: Path | None = None, cpu: bool = False) -> tuple[dict, dict]:
    out = Path(tempfile.mkdtemp(prefix='fmfc-bench-')) / 'run'
    environment = dict(os.environ, **(env or {}))
    environment['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    environment.setdefault('ROS_DOMAIN_ID', str(process_domain_id()))
    if source is not None:
        environment['PYTHONPATH'] = f'{source}{os.pathsep}{shadow_distribution(Path(source))}'
        environment.pop('FMFC_CONFIG_DIR', None)
    command = [sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--out', str(out), '--json',
               '--quiet', *args]
    started = time.monotonic()
    # From the tree itself: ``python -m`` puts the working directory ahead of PYTHONPATH,
    # so run from the repository, another tree's run took the repository's package (the
    # old-against-new rows of a `make bench` compared this tree with itself).
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=environment, cwd=str(source) if source is not None else None)
    series: dict[int, list[tuple[float, float]]] = {}
    names: dict[int, str] = {}
    if cpu:
        while proc.poll() is None and time.monotonic() - started < timeout:
            now = time.monotonic()
            for pid, (name, seconds) in _sample(proc.pid).items():
                names[pid] = name
                series.setdefault(pid, []).append((now, seconds))
            time.sleep(CPU_SAMPLE_S)
    stdout, stderr = proc.communicate(timeout=timeout)
    wall_s = time.monotonic() - started
    if proc.returncode != 0:
        raise RuntimeError(f'fmfc launch {" ".join(args)} failed:\n{stderr[-2000:]}')
    report = json.loads(stdout.strip().splitlines()[-1])
    report['process_wall_s'] = wall_s
    stats = json.loads((out / 'sim_stats.json').read_text())
    if cpu:
        report['cpu'] = _cpu_figures(series, names, stats)
    return report, stats


def _cpu_figures(series, names, stats) -> dict:
    """Per node: CPU seconds in all, and during the flight (the window of the simulator's
    last ``flight_s`` of wall time before it exited)."""
    t = stats.get('lockstep') or {}
    sim = [p for p, n in names.items() if n == 'sim_node']
    if not sim:
        return {}
    end = series[sim[0]][-1][0]
    flight_s = (stats['steps'] * t['step_ms_mean'] / 1000.0 if t.get('step_ms_mean')
                else stats['sim_s'] / stats.get('real_time_factor', 1.0))
    begin = end - flight_s

    def at(points, when):
        before = [s for w, s in points if w <= when]
        return before[-1] if before else points[0][1]

    total: dict[str, float] = {}
    flight: dict[str, float] = {}
    for pid, points in series.items():
        name = names[pid]
        total[name] = total.get(name, 0.0) + points[-1][1]
        flight[name] = flight.get(name, 0.0) + at(points, end) - at(points, begin)
    return {'total_s': total, 'flight_s': flight, 'flight_wall_s': flight_s}
