"""The controllers this package ships, as entry points ``name = module:Class``.

setup.py registers them in the entry-point groups that ``fmfc_ros.control.registry``
reads (it loads this file with ``runpy``, so keep it free of imports), next to any other
package's plugins; the registry falls back to this table when the package's metadata is
not installed (a bare source checkout).
Which one a node runs by default is its ``controller_type`` in config/controllers.yaml.
"""

POSITION_GROUP = 'fmfc_ros.position_controllers'
ATTITUDE_GROUP = 'fmfc_ros.attitude_controllers'

POSITION_CONTROLLERS = {
    'fipd': 'fmfc_ros.control.model_free:FipdController',
    'ipd': 'fmfc_ros.control.model_free:IpdController',
    'fuzzy_pid': 'fmfc_ros.control.fuzzy_pid:FuzzyPidController',
    'lee': 'fmfc_ros.control.lee:LeePositionController',
}
ATTITUDE_CONTROLLERS = {
    'pid': 'fmfc_ros.control.attitude:AttitudeController',
    'mav_pid': 'fmfc_ros.control.mav_attitude:MavPidAttitudeController',
    'lee': 'fmfc_ros.control.lee:LeeAttitudeController',
}


def entry_points() -> dict[str, list[str]]:
    """The ``entry_points`` argument of setup() for these groups."""
    return {group: [f'{name} = {target}' for name, target in table.items()]
            for group, table in ((POSITION_GROUP, POSITION_CONTROLLERS),
                                 (ATTITUDE_GROUP, ATTITUDE_CONTROLLERS))}
