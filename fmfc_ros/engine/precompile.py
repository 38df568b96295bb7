"""``python -m fmfc_ros.engine.precompile`` (``make install``): fly a short run so that
every numba kernel of the package is compiled into its on-disk cache, or loaded from it,
and say how many there are."""
from __future__ import annotations

import importlib

from fmfc_ros.graph.run_spec import RunSpec

#: The modules that hold numba kernels.

from fmfc_ros.engine.flight import Engine

#: The modules that hold numba kernels.
KERNEL_MODULES = ('fmfc_ros.model.rotation', 'fmfc_ros.control.fuzzy', 'sim_node.dynamics',
                  'fmfc_ros.engine.compiled', 'fmfc_ros.control.mixer', 'fmfc_ros.control.attitude',
                  'fmfc_ros.control.mav_attitude', 'fmfc_ros.control.position',
                  'fmfc_ros.control.model_free', 'fmfc_ros.control.estimators',
                  'fmfc_ros.control.fuzzy_pid', 'fmfc_ros.model.scalar', 'fmfc_ros.model.metrics',
                  'sim_node.plant', 'sim_node.safety', 'sim_node.sensors', 'sim_node.aerodynamics',
                  'sim_node.ground', 'sim_node.motors')


def jitted_functions() -> dict[str, object]:
    """Every numba dispatcher of the package, by qualified name (for the check in main)."""
    import numba.core.registry
    found = {}
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        for attr, value in vars(module).items():
            if isinstance(value, numba.core.registry.CPUDispatcher) and value.__module__ == name:
                found[f'{name}.{attr}'] = value
    return found


def main() -> None:
    engine = Engine(RunSpec(duration_s=0.05))   # builds the default graph's config, warms up
    engine.run()
    kernels = jitted_functions()
    # A kernel compiled here has an entry of its own, callees included; one loaded from the
    # cache may have none, its code being inside its callers' (the count differs so).
    own = sorted(name for name, f in kernels.items() if f.signatures)
    print(f'numba kernels ready: {len(kernels)}, {len(own)} with an entry of their own, '
          f'{len(kernels) - len(own)} only inside their callers')


if __name__ == '__main__':
    main()
