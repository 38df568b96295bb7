"""fmfc_ros.runtime.fork: when ``fmfc launch`` may fork its nodes instead of exec'ing them.

Forking copies only the calling thread: a process with another Python thread (a pump, a
thread pool) or with DDS in it (rclpy initialised once, even if shut down since) could
hand a child a lock held by a thread that does not exist there. Each case runs in a
fresh interpreter, as the launcher does."""
import json
import subprocess
import sys

import pytest

CASES = {
    'fresh': '',
    'after importing what the nodes run': (
        'from fmfc_ros.nodes.programs import NODE_EXECUTABLES; '
        'from fmfc_ros.runtime.programs import Programs; '
        'zygote.warm(Programs(NODE_EXECUTABLES), ["sim_node", "position_controller"])'),
    'a second thread': 'threading.Thread(target=time.sleep, args=(5,), daemon=True).start()',
    'rclpy initialised and shut down': (
        'ctx = rclpy.Context(); rclpy.init(context=ctx); '
        'rclpy.create_node("z", context=ctx).destroy_node(); rclpy.shutdown(context=ctx)'),
}
SAFE = {'fresh': True, 'after importing what the nodes run': True, 'a second thread': False,
        'rclpy initialised and shut down': False}


@pytest.mark.parametrize('case', CASES)
def test_fork_is_safe_only_without_other_threads_and_without_dds(case, ros_domain):
    script = ('import json, threading, time\nimport rclpy\nfrom fmfc_ros.runtime import fork as zygote\n'
              f'{CASES[case]}\nprint(json.dumps(zygote.fork_safe()))')
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) is SAFE[case]
