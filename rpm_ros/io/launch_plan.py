"""
What ``launch/rpm_ros.launch.py`` starts, decided without ROS.

The nodes, their namespaces, parameters and log level, the radars taken from the parameter file
itself (so the launch cannot disagree with it).
"""

from __future__ import annotations

from pathlib import Path

from rpm_ros.errors import ConfigError
from rpm_ros.io.params import load_params, RadarParams


LOG_LEVELS = ('debug', 'info', 'warn', 'error', 'fatal')


def node_specs(
    params_file: str | Path,
    namespace: str = '',
    log_level: str = 'info',
    ingest: bool = True,
    use_sim_time: bool = False,
    one_process: bool = False,
    resume_from: str = '',
) -> list[dict]:
    """
    Return one dict per process to start (launch_ros ``Node`` keyword arguments).

    ``executable``, ``name``, ``namespace``, ``parameters``, ``ros_arguments`` (and
    ``arguments``): an ``mmwcas_ingest`` per radar of ``params_file`` that names a capture
    (namespace ``<namespace>/<radar>``), unless ``ingest`` is false (frames from a bag), then the
    pose, SAR and occupancy nodes in ``namespace``. With ``one_process``, a single ``rpm-ros run``
    holding them all, which hands the raw frames over in process instead of through DDS.
    ``resume_from``: a state folder or file the SAR and occupancy nodes go on from (empty: none).
    """
    if log_level.lower() not in LOG_LEVELS:
        raise ConfigError(f'log_level must be one of {", ".join(LOG_LEVELS)}, found {log_level!r}')
    run = load_params(params_file)
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    common = [str(params_file), {'use_sim_time': use_sim_time}]
    args = ['--log-level', log_level.lower()]
    nodes = []
    if ingest:
        missing = [r.name for r in run.radars if r.capture is None]
        if missing:
            raise ConfigError(
                f"{params_file}: radar(s) {', '.join(missing)} have no '<radar>.capture' folder "
                'for mmwcas_ingest; set it, or launch with ingest:=false (frames from a bag)'
            )
    if one_process:
        flags = (['--use-sim-time'] if use_sim_time else []) + ([] if ingest else ['--no-ingest'])
        flags += ['--resume-from', resume_from] if resume_from else []
        return [
            {
                'executable': 'rpm-ros',
                'name': None,  # neither remapped: ``__ns`` would move each radar's ingest node
                'namespace': None,
                'parameters': [],
                'arguments': [
                    'run', '--params', str(Path(params_file).resolve()), '--namespace', ns, *flags
                ],
                'ros_arguments': args,
            }
        ]
    if ingest:
        nodes += [
            {
                'executable': 'mmwcas_ingest',
                'name': 'mmwcas_ingest',
                'namespace': f'{ns}/{r.name}',
                'parameters': common + [ingest_parameters(r)],
                'ros_arguments': args,
            }
            for r in run.radars
        ]
    for exe in ('pose_interpolator', 'sar_backprojection', 'occupancy_mapper'):
        resumes = resume_from and exe != 'pose_interpolator'
        nodes.append(
            {
                'executable': exe,
                'name': exe,
                'namespace': ns or '/',
                'parameters': common + ([{'resume_from': resume_from}] if resumes else []),
                'ros_arguments': args,
            }
        )
    return nodes


def ingest_parameters(radar: RadarParams) -> dict:
    """
    Return what an ``mmwcas_ingest`` node takes beyond the parameter file.

    Its radar's name, and its capture folder and calibration as absolute paths (the file's paths
    are relative to the file; the node alone, knowing only its values, would read them against its
    working directory).
    """
    return {
        'radar': radar.name,
        'capture_dir': str(Path(radar.capture).resolve()) if radar.capture else '',
        'calibration': str(Path(radar.calibration).resolve()) if radar.calibration else '',
    }


def command_line(spec: dict, bin_dir: str | Path, extra: list[str] = ()) -> list[str]:
    """
    Return the ``ros2 run``-style command line that starts ``spec``'s node as launch_ros would.

    Its executable in ``bin_dir``, name and namespace remapped, its parameter files and values,
    ``extra`` ROS arguments last (``-p key:=value`` ...). For starting the launch file's processes
    where ROS has no launch (pip).
    """
    argv = [str(Path(bin_dir) / spec['executable']), *spec.get('arguments', []), '--ros-args']
    if spec['name']:
        argv += ['-r', f'__node:={spec["name"]}']
    if spec['namespace']:
        argv += ['-r', f'__ns:={spec["namespace"]}']
    argv += spec['ros_arguments']
    for item in spec['parameters']:
        if isinstance(item, dict):
            for key, value in item.items():
                if value != '':  # an empty string on the command line reads as no value
                    argv += [
                        '-p',
                        f'{key}:={str(value).lower() if isinstance(value, bool) else value}',
                    ]
        else:
            argv += ['--params-file', str(item)]
    return argv + list(extra)
