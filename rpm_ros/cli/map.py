"""``rpm-ros map INPUT --out DIR``: map a recorded run offline."""

from __future__ import annotations

import json
import sys

from rpm_ros.config import (
    load_config,
    MapperConfig,
    OccupancyConfig,
    SarConfig,
    with_overrides,
)
from rpm_ros.errors import ConfigError
from rpm_ros.io.run_input import open_input
from rpm_ros.methods import method_class, METHODS, methods_help
from rpm_ros.occupancy.sigma_estimate import describe
from rpm_ros.offline import map_run, map_run_estimating_sigma
from rpm_ros.progress import progress_for


def register(sub) -> None:
    p = sub.add_parser('map', help='map a run folder (from simulate) or a rosbag2 offline')
    p.add_argument(
        'input', help="folder from 'rpm-ros simulate', or a rosbag2 folder / .mcap / .db3"
    )
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument(
        '--config',
        help='mapper config YAML (sections sar, occupancy, pose, export); default: params '
        "file's sections, else built-in defaults",
    )
    p.add_argument(
        '--params',
        help='run parameter file (radar extrinsics); default: params.yaml beside the input',
    )
    p.add_argument('--device', choices=('cpu', 'cuda'), help='override sar.device')
    p.add_argument('--radars', help='comma-separated radar names (default: all)')
    p.add_argument(
        '--method',
        choices=METHODS,
        default='sar',
        help=f'the method, or a baseline ({methods_help()}); docs/method.md',
    )
    p.add_argument(
        '--devices',
        type=int,
        choices=(1, 2, 3, 4),
        help="cascade chips used (the paper's ablation)",
    )
    p.add_argument(
        '--sigma-a',
        help="override occupancy.sigma_a [ADC counts], or 'auto': estimate it from the run "
        '(map once, then replay the updates with the estimate; sar and ra)',
    )
    p.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='PARAM=VALUE',
        help='override a mapper parameter, e.g. occupancy.ray_peaks_only=false (repeatable; after '
        '--config, --device, --devices and --sigma-a)',
    )
    p.add_argument(
        '--poses',
        choices=('lio', 'pickle'),
        default='lio',
        help='dataset sequences: interpolate pose/pose_imu_lio.txt (default) or read '
        'pose/pose_radarN.pkl',
    )
    p.add_argument(
        '--allow-pickle', action='store_true', help='allow loading pickles (they can execute code)'
    )
    p.add_argument(
        '--resume',
        metavar='STATE',
        help='go on from a mapper state (--save-state, or the occupancy '
        "node's ~/save_state): only frames after its last are mapped",
    )
    p.add_argument(
        '--save-state',
        metavar='STATE',
        help="write the mapper's whole state to this .npz at the end",
    )
    p.add_argument(
        '--until', type=float, metavar='S', help="map only the input's first S seconds [s]"
    )
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(run=run)


def run(args) -> int:
    config = load_config(args.config) if args.config else None
    sar_over = {
        k: v for k, v in (('device', args.device), ('devices', args.devices)) if v is not None
    }
    auto = args.sigma_a == 'auto'
    sigma = None if args.sigma_a is None or auto else parse_sigma_a(args.sigma_a)
    if auto and not method_class(args.method).uses_sigma:
        raise ConfigError(
            f'--sigma-a auto: the {args.method} method has no sigma_a (it maps CFAR points into '
            'OctoMap)'
        )
    if sar_over or sigma is not None or auto or args.set:
        base = (
            config
            or open_input(
                args.input, args.params, _radars(args), args.poses, args.allow_pickle
            ).params.config
        )
        occ = {**base.occupancy.__dict__, **({'sigma_a': sigma} if sigma is not None else {})}
        config = MapperConfig(
            SarConfig(**{**base.sar.__dict__, **sar_over}),
            OccupancyConfig(**occ),
            base.pose,
            base.export,
        )
        config = with_overrides(config, args.set)
    mapper = map_run_estimating_sigma if auto else map_run
    stats = mapper(
        args.input,
        args.out,
        config,
        params_path=args.params,
        radars=_radars(args),
        progress=progress_for('map', args.quiet),
        poses=args.poses,
        allow_pickle=args.allow_pickle,
        method=args.method,
        **_state_options(args),
    )
    estimate = stats.get('sigma_a_estimate')
    if auto:
        print(
            f'rpm-ros map: sigma_a {describe(estimate)}'
            + ('' if estimate['rule'] == 'reference' else
               f' (the first pass, with the configured value, is in {args.out}/recorded)'),
            file=sys.stderr,
        )
    elif estimate:
        print(
            f"rpm-ros map: sigma_a from the run's echoes: {estimate['sigma_a']:.3g} ADC counts "
            '(mapped with '
            f'{estimate["mapped_with"]:g}; --sigma-a auto maps with the estimate)',
            file=sys.stderr,
        )
    dropped = len(stats['frames_dropped'])
    print(
        json.dumps(
            {
                'frames_used': stats['frames_used'],
                'frames_dropped': dropped,
                'seconds_per_frame': round(stats['seconds_per_frame'], 3),
                'out': args.out,
            }
        ),
        file=sys.stdout,
    )
    if dropped:
        print(
            f'rpm-ros map: dropped {dropped} frames; reasons in {args.out}/stats.json',
            file=sys.stderr,
        )
    return 0


def _state_options(args) -> dict:
    """
    Return ``--resume``, ``--save-state`` and ``--until`` as :func:`map_run` keywords.

    Only the options given; refused with ``--sigma-a auto``, which replays a whole run.
    """
    given = {
        k: v
        for k, v in (
            ('resume', args.resume),
            ('save_state', args.save_state),
            ('until', args.until),
        )
        if v is not None
    }
    if given and args.sigma_a == 'auto':
        raise ConfigError(
            '--sigma-a auto replays a whole run; map with a fixed --sigma-a to --resume or '
            '--save-state'
        )
    return given


def _radars(args) -> list[str] | None:
    return args.radars.split(',') if args.radars else None


def parse_sigma_a(text: str) -> float:
    """Return a ``--sigma-a`` number [ADC counts]; raises with what was found."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(
            f"--sigma-a must be a number of ADC counts or 'auto', found {text!r}"
        ) from None
    if not value > 0:
        raise ConfigError(f'--sigma-a must be > 0 ADC counts, found {value}')
    return value
