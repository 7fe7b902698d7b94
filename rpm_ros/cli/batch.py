"""
``rpm-ros batch INPUT... --out DIR``: map many recordings with one or more methods, evaluate them.

Inputs are run folders written by ``rpm-ros simulate``, dataset sequences or
rosbag2 recordings, given as paths, shell-style globs (quoted, so that
rpm-ros expands them: ``'runs/*'``) or ``@LIST`` files that name one input a
line (relative to the list's folder; ``#`` starts a comment). Each input and
method is one task (:mod:`rpm_ros.fanout`), mapped into
``DIR/<input name>/<method>`` and evaluated against the input's own ground
truth where it has one (a simulated run's ``gt/map.yaml``; a sequence's
``map/lidar.pkl`` with ``--allow-pickle``). Writes ``DIR/batch.json`` and
``DIR/batch.md``. A rerun skips the tasks whose outputs are complete.
"""

from __future__ import annotations

import glob
from pathlib import Path

from rpm_ros import fanout
from rpm_ros.cli import tasks
from rpm_ros.cli.map import parse_sigma_a
from rpm_ros.config import MapperConfig, with_overrides
from rpm_ros.errors import ConfigError
from rpm_ros.fanout import failures, Fanout, TaskFailure
from rpm_ros.io import json_report
from rpm_ros.methods import METHODS


def register(sub) -> None:
    p = sub.add_parser(
        'batch',
        help='map many recordings (run folders, dataset sequences, bags) and evaluate them',
    )
    p.add_argument(
        'inputs',
        nargs='+',
        help="run folders, dataset sequences or bags; globs ('runs/*'); @LIST files",
    )
    p.add_argument(
        '--out',
        required=True,
        help='output folder: OUT/<input name>/<method>, batch.json, batch.md',
    )
    p.add_argument(
        '--methods',
        default='sar',
        help=f'comma-separated subset of {",".join(METHODS)} (default sar)',
    )
    p.add_argument(
        '--sigma-a',
        default=None,
        help="sigma_a for sar and ra [ADC counts], or 'auto': each method's own estimate from "
        "each input (default: as each input's configuration says)",
    )
    p.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='PARAM=VALUE',
        help='override a mapper parameter for every input, e.g. sar.backend=grouped (repeatable)',
    )
    p.add_argument('--params', help='parameter file for bags without a params.yaml beside them')
    p.add_argument(
        '--allow-pickle', action='store_true', help="allow dataset sequences' pickled files"
    )
    p.add_argument(
        '--pairs',
        type=int,
        default=200,
        help='planning start/goal pairs per map (0: skip planning)',
    )
    p.add_argument('--seed', type=int, default=0, help='seed of the start/goal generator')
    fanout.add_arguments(p)
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(run=run)


def expand_inputs(items: list[str]) -> list[Path]:
    """
    Expand paths, globs and ``@LIST`` files into one list of input paths, each once, in order.

    Paths come back resolved. Refuses a glob that matches nothing, a missing path or list, a list
    that names no input, and two inputs of the same name (their outputs would share
    ``OUT/<name>``), each by name.
    """
    paths: list[Path] = []
    for item in items:
        if item.startswith('@'):
            listing = Path(item[1:])
            if not listing.is_file():
                raise ConfigError(f'{item}: no list file {listing}')
            lines = [ln.split('#', 1)[0].strip() for ln in listing.read_text().splitlines()]
            found = [p if Path(p).is_absolute() else str(listing.parent / p) for p in lines if p]
            if not found:
                raise ConfigError(f'{listing}: the list names no input')
            paths += expand_inputs(found)
        elif glob.has_magic(item):
            matched = sorted(glob.glob(item))
            if not matched:
                raise ConfigError(f'{item}: the pattern matches no file or folder')
            paths += [Path(m) for m in matched]
        elif not Path(item).exists():
            raise ConfigError(f'{item}: no such file or folder')
        else:
            paths.append(Path(item))
    unique = list(dict.fromkeys(p.resolve() for p in paths))
    names: dict[str, Path] = {}
    for p in unique:
        clash = names.setdefault(input_name(p), p)
        if clash != p:
            raise ConfigError(
                f'{clash} and {p} have the same name {input_name(p)!r}: their maps would share '
                'OUT/<name>; rename one, or map them in two batches'
            )
    return unique


def input_name(path: Path) -> str:
    """
    Return the name an input's outputs go under.

    Its folder's name, or a bag file's name without its suffix.
    """
    return path.stem if path.is_file() else path.name


def ground_truth_of(path: Path, allow_pickle: bool) -> str | None:
    """
    Return the input's own ground truth, or None.

    A run's ``gt/map.yaml``, a sequence's ``map/lidar.pkl``.
    """
    if (path / 'gt' / 'map.yaml').is_file():
        return str(path / 'gt' / 'map.yaml')
    if allow_pickle and (path / 'map' / 'lidar.pkl').is_file():
        return str(path / 'map' / 'lidar.pkl')
    return None


def run(args) -> int:
    methods = tasks.parse_methods(args.methods)
    sigma = (
        None
        if args.sigma_a is None
        else 'auto'
        if args.sigma_a == 'auto'
        else parse_sigma_a(args.sigma_a)
    )
    with_overrides(MapperConfig(), args.set)  # a bad --set fails before anything is mapped
    inputs = expand_inputs(args.inputs)
    out = Path(args.out)
    fan = Fanout(args.workers, args.scheduler, progress=not args.quiet)
    show = fan.serial and not args.quiet
    planned = []
    for path in inputs:
        name, gt = input_name(path), ground_truth_of(path, args.allow_pickle)
        for method in methods:
            handle = fan.submit(
                f'{name} {method}',
                tasks.map_input,
                str(path),
                str(out / name / method),
                args.set,
                method,
                sigma,
                show,
                f'{name} {method}',
                args.params,
                args.allow_pickle,
            )
            if gt is not None:
                handle = fan.submit(
                    f'{name} {method} evaluate',
                    tasks.evaluate_map,
                    handle,
                    gt,
                    args.pairs,
                    args.seed,
                    args.allow_pickle,
                )
            planned.append((name, str(path), method, gt, handle))
    results = fan.run()
    failed = failures(results)
    rows = [
        {'input': name, 'path': path, 'method': method, 'gt': gt, **results[h.name]}
        for name, path, method, gt, h in planned
        if not isinstance(results[h.name], TaskFailure)
    ]
    out.mkdir(parents=True, exist_ok=True)
    summary = {
        'methods': methods,
        'set': args.set,
        'sigma_a': args.sigma_a,
        'pairs': args.pairs,
        'seed': args.seed,
        'rows': rows,
        'failed': [f.to_dict() for f in failed],
    }
    (out / 'batch.json').write_text(json_report.dumps(summary))
    text = table(rows)
    if failed:
        text += fanout.failed_table(failed)
    (out / 'batch.md').write_text(text)
    print(text)
    return 1 if failed else 0


def table(rows: list[dict]) -> str:
    """Markdown: one row per input and method (metrics where the input has ground truth)."""
    lines = [
        '| input | method | sigma_a | CD [m] | F-score | RoL | LoR | s/frame |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        cells = [f'{r[k]:.3f}' if k in r else '-' for k in ('chamfer', 'fscore', 'rol', 'lor')]
        sigma = '-' if r.get('sigma_a') is None else format(r['sigma_a'], '.3g')
        lines.append(
            f'| {r["input"]} | {r["method"]} | {sigma} | '
            + ' | '.join(cells)
            + f' | {r["seconds_per_frame"]:.3f} |'
        )
    return '\n'.join(lines) + '\n'
