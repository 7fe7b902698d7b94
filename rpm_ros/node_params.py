"""
The shipped parameter file, ``config/rpm_ros.yaml``, written from the parameters' one source.

Every key and default comes from :mod:`rpm_ros.node_config` (the nodes' own and shared keys) and
:mod:`rpm_ros.config` (the mapper sections): ``python -m rpm_ros.node_params config/rpm_ros.yaml``
writes it, and a test checks that the shipped file agrees.
"""


def parameter_document(radars: tuple[str, ...] = ('radar0', 'radar1')) -> dict:
    """Return the complete parameter file for all rpm_ros nodes, with every default."""
    from rpm_ros import node_config
    from rpm_ros.config import MapperConfig

    params = {'radars': list(radars)}
    params.update({k: v[0] for k, v in node_config.SHARED.items() if k != 'radars'})
    params.update({k: v[0] for k, v in node_config.LIFECYCLE.items()})
    for r, side in zip(radars, (1.0, -1.0)):
        params[r] = {  # the paper's mounts: facing left and right
            **node_config.radar_defaults(r),
            'extrinsic_T': [0.0, 0.12 * side, 0.0],
            'extrinsic_R': [0.0, -side, 0.0, side, 0.0, 0.0, 0.0, 0.0, 1.0],
        }
    params.update(node_config.defaults())
    params.update(MapperConfig().to_dict())
    return {'/**': {'ros__parameters': params}}


HEADER = """\
# rpm_ros parameters for all four nodes (generated from rpm_ros/config.py and
# rpm_ros/node_config.py: python -m rpm_ros.node_params config/rpm_ros.yaml).
# Units: m, s, deg, ADC counts.
# Extrinsics follow FAST-LIO: the radar's pose in the body (IMU) frame, extrinsic_R row-major.
# The example mounts are the paper's: two boards facing left (+y) and right (-y).
"""


if __name__ == '__main__':
    import sys

    import yaml

    text = HEADER + yaml.safe_dump(parameter_document(), sort_keys=False)
    if len(sys.argv) > 1:
        open(sys.argv[1], 'w').write(text)
    else:
        print(text)
