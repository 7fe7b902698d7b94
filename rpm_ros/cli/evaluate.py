"""
``rpm-ros evaluate MAP.yaml --gt GT.yaml``: obstacle fidelity and planning against a ground truth.

``--against OTHER.yaml`` adds both maps' RoL and LoR on the same pairs
(:func:`rpm_ros.evaluation.planning.paired_planning`): two methods' maps of
one recording, compared pair by pair.
"""

from __future__ import annotations

from pathlib import Path

from rpm_ros.errors import ConfigError
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io import json_report
from rpm_ros.io.map_files import read_map_server, read_npz


def register(sub) -> None:
    p = sub.add_parser(
        'evaluate', help='Chamfer, Hausdorff and F-score (0.2 m) of a map against ground truth'
    )
    p.add_argument('map', help='map_server YAML (or .npz) to evaluate')
    p.add_argument('--gt', required=True, help='ground truth map_server YAML (or .npz)')
    p.add_argument('--json', help='also write the metrics to this file')
    p.add_argument(
        '--allow-pickle', action='store_true', help="allow a dataset's map/lidar.pkl ground truth"
    )
    p.add_argument(
        '--gt-axis-order', choices=('xy', 'yx'), help='axis order of a pickled ground truth grid'
    )
    p.add_argument(
        '--pairs',
        type=int,
        default=200,
        help='start/goal pairs for the planning metrics (0: skip them; false_free is still '
        'reported)',
    )
    p.add_argument('--seed', type=int, default=0, help='seed of the start/goal generator')
    p.add_argument('--robot-radius', type=float, default=0.2, help='obstacle inflation radius [m]')
    p.add_argument('--png', help='write example paths over both maps to this PNG')
    p.add_argument(
        '--against',
        help="a second map (YAML or .npz) to plan against on the same pairs: 'paired' "
        "holds both maps' RoL / LoR (a: MAP, b: this one) and the exact McNemar test",
    )
    p.set_defaults(run=run)


def read_map(path: str):
    """Return a map from a map_server YAML or an rpm_ros .npz."""
    return read_npz(path) if Path(path).suffix == '.npz' else read_map_server(path)


def run(args) -> int:
    if Path(args.gt).suffix == '.pkl':
        from rpm_ros.io.dataset import read_lidar_pickle

        gt, order = read_lidar_pickle(Path(args.gt), args.allow_pickle, args.gt_axis_order)
    else:
        gt, order = read_map(args.gt), None
    est = read_map(args.map)
    if args.pairs <= 0 and (args.png or args.against):
        raise ConfigError(
            f'--pairs {args.pairs}: --png and --against draw and compare planned paths, so they '
            'need planning pairs (--pairs > 0)'
        )
    metrics = fidelity(gt, est)
    if args.pairs <= 0:  # no planning; the leaks through walls need none
        from rpm_ros.evaluation.planning import common_window, false_free_share

        metrics['false_free'] = false_free_share(*common_window(gt, est))
    else:
        from rpm_ros.evaluation.planning import planning_metrics

        plan = planning_metrics(gt, est, args.pairs, args.seed, args.robot_radius)
        examples = plan.pop('_examples')
        metrics.update(plan)
        if args.png:
            from rpm_ros.io.figures import paths_figure

            paths_figure(args.png, gt, est, examples)
        if args.against:
            from rpm_ros.evaluation.planning import paired_planning

            metrics['paired'] = {
                'a': args.map,
                'b': args.against,
                **paired_planning(
                    gt, est, read_map(args.against), args.pairs, args.seed, args.robot_radius
                ),
            }
    if order:
        metrics['gt_axis_order'] = order
    text = json_report.dumps(metrics)
    print(text)
    if args.json:
        Path(args.json).write_text(text)
    return 0
