"""
A parameter sweep: ``rpm-ros tune INPUT --param P --values 2,5,10 --gt GT.yaml --out DIR``.

For occupancy settings that do not change which cells an update reads
(``sigma_a``, the clamps, the cut, the update weight, the near range) the run
is mapped once, recording what every update read, and each value is a
replay of those updates (:mod:`rpm_ros.occupancy.replay`): the same map a
full run would give, in seconds. Other parameters map the run once per
value. Reports fidelity and planning metrics per value (JSON and Markdown)
and the estimate of ``sigma_a`` from the data (no ground truth) of
:mod:`rpm_ros.occupancy.sigma_estimate` beside the sweep (and, sweeping
``occupancy.seen_sigma_a``, the recent image's echoes it is set against).
Without ``--gt`` only the estimate is made.
"""

from __future__ import annotations

from pathlib import Path
import sys

from rpm_ros import fanout
from rpm_ros.cli import tasks
from rpm_ros.config import from_flat, MapperConfig, typed_value, with_overrides
from rpm_ros.errors import ConfigError
from rpm_ros.fanout import failures, Fanout, TaskFailure
from rpm_ros.io import json_report
from rpm_ros.io.run_input import open_input
from rpm_ros.methods import method_class, METHODS, methods_help
from rpm_ros.occupancy.replay import REPLAYABLE, UpdateRecorder
from rpm_ros.occupancy.sigma_estimate import (
    describe,
    estimate_of_recording,
    HALF_AT,
    seen_echoes_of_recording,
)
from rpm_ros.offline import map_run, write_replayed
from rpm_ros.progress import progress_for


def register(sub) -> None:
    p = sub.add_parser(
        'tune',
        help='sweep one mapper parameter and report the metrics per value; estimate sigma_a',
    )
    p.add_argument('input', help="run folder or bag (as for 'rpm-ros map')")
    p.add_argument(
        '--param',
        default='occupancy.sigma_a',
        help='dotted parameter name (default occupancy.sigma_a)',
    )
    p.add_argument('--values', help='comma-separated values (needs --gt)')
    p.add_argument(
        '--gt',
        help='ground truth map (map_server YAML or .npz); without it only sigma_a is estimated',
    )
    p.add_argument(
        '--out',
        required=True,
        help='output folder (one map per value, tune.json, tune.md, tune.png)',
    )
    p.add_argument('--method', choices=METHODS, default='sar', help=methods_help())
    p.add_argument(
        '--pairs', type=int, default=100, help='planning pairs per value (0: skip planning)'
    )
    p.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='PARAM=VALUE',
        help="override a mapper parameter of the run's configuration, e.g. sar.backend=grouped "
        "(repeatable; the swept parameter's values replace its)",
    )
    fanout.add_arguments(p)
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(run=run)


def run(args) -> int:
    from rpm_ros.cli.evaluate import read_map

    run_input = open_input(args.input)
    base_config = with_overrides(run_input.params.config, args.set)
    base = base_config.flat()
    if args.param not in base:
        raise ConfigError(
            f'--param {args.param!r} is not a mapper parameter (known: {", ".join(sorted(base))})'
        )
    if bool(args.values) != bool(args.gt):
        raise ConfigError(
            '--values and --gt go together (a sweep is judged against ground truth); '
            'give neither to only estimate sigma_a'
        )
    method = method_class(args.method)
    if not method.uses_sigma and not args.values:
        raise ConfigError(
            f'--method {args.method} has no sigma_a to estimate (it maps CFAR points into '
            'OctoMap); '
            'give --values and --gt to sweep a parameter'
        )
    if args.values:
        read_map(args.gt)  # before mapping: a wrong path or value fails at once
    sweep = _sweep(base, args.param, args.values)
    for text, config in sweep:
        if method.configured(config).flat()[args.param] != config.flat()[args.param]:
            raise ConfigError(
                f"--param {args.param}: the {args.method} method maps with its reference's "
                f'{args.param} whatever is set (found {text}); sweep another parameter'
            )
    out = Path(args.out)
    section, _, name = args.param.partition('.')
    # a method without a recordable update (ra-paper) has none to replay, and its reference
    # fixes its sigma_a (own_sigma)
    replayable = method.records_updates and section == 'occupancy' and name in REPLAYABLE
    recorder = UpdateRecorder() if method.records_updates else None
    if recorder is not None and (replayable or not args.values):
        map_run(
            args.input,
            out / 'recorded',
            base_config,
            method=args.method,
            recorder=recorder,
            progress=progress_for('recording', args.quiet),
        )
    summary = {'param': args.param, 'rows': []}
    own = method.own_sigma(run_input.setups) if method.uses_sigma else None
    if own is not None:
        summary['sigma_a_estimate'] = {'sigma_a': own, 'rule': 'reference'}
    elif recorder is not None and recorder.updates:
        summary['sigma_a_estimate'] = estimate_of_recording(recorder, base_config, args.method)
        print(
            f'rpm-ros tune: sigma_a '
            f'{"of the reference" if own else "estimated from the data (no ground truth)"}: '
            f'{summary["sigma_a_estimate"]["sigma_a"]:.3g} ADC counts',
            file=sys.stderr,
        )
        if args.param == 'occupancy.seen_sigma_a':
            summary['seen_echoes'] = seen_echoes_of_recording(recorder, base_config)
    fan = Fanout(args.workers, args.scheduler, progress=not args.quiet)
    show = fan.serial and not args.quiet
    scored = []
    for text, config in sweep:
        folder = str(out / f'{args.param}={text}')
        if replayable:  # a replay takes a second here; the evaluations are the tasks
            # with the method's own settings, as map_run recorded and maps them
            write_replayed(
                folder, recorder, method.configured(base_config), method.configured(config)
            )
            mapped = {'map': folder}
        else:
            mapped = fan.submit(
                f'{args.param}={text}',
                tasks.map_input,
                args.input,
                folder,
                [*args.set, f'{args.param}={text}'],
                args.method,
                None,
                show,
                f'{args.param}={text}',
            )
        scored.append(
            (
                config.flat()[args.param],
                fan.submit(
                    f'{args.param}={text} evaluate',
                    tasks.evaluate_map,
                    mapped,
                    args.gt,
                    args.pairs,
                    0,
                ),
            )
        )
    results = fan.run()
    failed = failures(results)
    for value, handle in scored:
        result = results[handle.name]
        if not isinstance(result, TaskFailure):
            summary['rows'].append(
                {'value': value, **{k: result[k] for k in ROW_KEYS if k in result}}
            )
    summary['failed'] = [f.to_dict() for f in failed]
    if summary['rows']:
        summary['plateau'] = plateau(summary['rows'])
    out.mkdir(parents=True, exist_ok=True)
    (out / 'tune.json').write_text(json_report.dumps(summary))
    text = _table(summary)
    (out / 'tune.md').write_text(text)
    if summary['rows'] and all(
        isinstance(r['value'], (int, float)) and not isinstance(r['value'], bool)
        for r in summary['rows']
    ):
        from rpm_ros.io.figures import sweep_figure

        estimate = summary.get('sigma_a_estimate') if args.param == 'occupancy.sigma_a' else None
        sweep_figure(
            out / 'tune.png',
            args.param,
            summary['rows'],
            summary.get('plateau'),
            estimate['sigma_a'] if estimate else None,
        )
    print(text)
    return 1 if failed else 0


# what a sweep's row reports of each value's evaluation
ROW_KEYS = (
    'chamfer',
    'hausdorff',
    'precision',
    'recall',
    'fscore',
    'n_map',
    'n_gt',
    'rol',
    'lor',
    'false_free',
)


def _sweep(base: dict, param: str, values: str | None) -> list[tuple[str, MapperConfig]]:
    """
    ``(text, MapperConfig)`` per ``--values`` item.

    Each checked (type, range) before anything is mapped.
    """
    configs = []
    for text in values.split(',') if values else []:
        value = typed_value(base[param], text, f'--values {param}')
        configs.append((text, from_flat({**base, param: value}, '--param/--values')))
    return configs


PLATEAU_F = 0.02  # the best-F plateau: values whose F-score is within this of the sweep's best


def plateau(rows: list[dict]) -> dict:
    """
    Return the sweep's best F-score, its value, and the values within :data:`PLATEAU_F` of it.

    Keys ``best_fscore``, ``best_value``, ``values`` (the plateau) and ``floor`` (its lowest F).
    """
    best = max(rows, key=lambda r: r['fscore'])
    inside = [r['value'] for r in rows if r['fscore'] >= best['fscore'] - PLATEAU_F]
    return {
        'best_fscore': best['fscore'],
        'best_value': best['value'],
        'values': inside,
        'floor': best['fscore'] - PLATEAU_F,
    }


def _table(summary: dict) -> str:
    rows, lines = summary['rows'], []
    if rows:
        keys = [
            k
            for k in (
                'fscore',
                'precision',
                'recall',
                'chamfer',
                'hausdorff',
                'rol',
                'lor',
                'false_free',
            )
            if k in rows[0]
        ]
        lines = [
            f'| {summary["param"]} | ' + ' | '.join(keys) + ' |',
            '|---' * (len(keys) + 1) + '|',
        ]
        lines += [
            f'| {r["value"]} | ' + ' | '.join(f'{r[k]:.3f}' for k in keys) + ' |' for r in rows
        ]
    flat = summary.get('plateau')
    if flat:
        lines.append(
            f'\nbest F {flat["best_fscore"]:.3f} at {flat["best_value"]:g}; plateau (F >= '
            f'{flat["floor"]:.3f}): {", ".join(f"{v:g}" for v in flat["values"])}'
        )
    est = summary.get('sigma_a_estimate')
    if est:
        lines.append(f'\nsigma_a estimate (no ground truth): {describe(est)}')
    seen = summary.get('seen_echoes')
    if seen:
        lines.append(
            f"\nthe recent image's echoes: median ray peak {seen['median_ray_peak']:.3g}, "
            f"median blur {seen['median_blur']:.3g} ADC counts, {seen['rays']} rays; its cells "
            f'back free evidence above {HALF_AT:.3g} x seen_sigma_a'
        )
    return '\n'.join(lines) + '\n'
