"""
``rpm-ros compare SCENE.yaml... --out DIR``: the paper's comparison of SAR, RA and CFAR maps.

For each scene (a scene YAML, simulated into ``DIR/<name>/sim`` unless that
folder already holds a run, or a folder written by ``rpm-ros simulate``):
map it with each method into ``DIR/<name>/<method>`` (SAR and RA with their
own ``sigma_a`` estimated from the run unless ``--sigma-a`` gives one: their
amplitudes have different scales; ``ra-paper`` with its reference's), evaluate each map
against the run's LiDAR ground truth (fidelity and planning), and draw
``DIR/<name>/compare.png`` (ground truth, then one panel per method, with shared
axes in metres, left to right, or top to bottom for maps wider than tall). Writes the paper's two
tables to ``DIR/compare.md`` and everything to ``DIR/compare.json``, with a
verdict per scene (does SAR beat both baselines on Chamfer distance and on
RoL?), SAR against each baseline on the same planning pairs, and with
``--seeds`` a table across the seeds.
"""

from __future__ import annotations

from pathlib import Path
import sys

from rpm_ros import fanout
from rpm_ros.cli import tasks
from rpm_ros.cli.map import parse_sigma_a
from rpm_ros.config import MapperConfig, with_overrides
from rpm_ros.errors import ConfigError
from rpm_ros.evaluation.comparison import (
    across_seeds,
    mean_table,
    paired_table,
    scene_means,
    seed_table,
    tables,
    verdicts as sar_verdicts,
)
from rpm_ros.fanout import failures, Fanout, TaskFailure
from rpm_ros.io import figures, json_report
from rpm_ros.io.map_files import read_map_server
from rpm_ros.methods import COMPARED, METHODS


def register(sub) -> None:
    p = sub.add_parser(
        'compare',
        help="map scenes with SAR and the baselines (RA, the paper's RA, CFAR) and tabulate the "
        "paper's metrics",
    )
    p.add_argument(
        'scenes',
        nargs='+',
        help='scene YAMLs (simulated into OUT/<name>/sim) or simulated run folders',
    )
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument(
        '--methods',
        default=','.join(COMPARED),
        help=f'comma-separated subset of {",".join(METHODS)} (default {",".join(COMPARED)})',
    )
    p.add_argument(
        '--loops',
        type=int,
        help="chirp loops per frame when simulating (default: the scene's, 64)",
    )
    p.add_argument('--duration', type=float, help='simulate only the first S seconds [s]')
    p.add_argument(
        '--effect',
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='override a simulator effect of every scene, e.g. preset=clean or transmission=false '
        'or odometry.jitter.xy=0.001 (repeatable; docs/simulator.md)',
    )
    p.add_argument(
        '--seeds',
        help='comma-separated scene seeds: simulate each scene YAML once per seed (surface '
        'roughness, noise, clutter) into OUT/<name>_s<seed> and add a table across seeds',
    )
    p.add_argument(
        '--sigma-a',
        default='auto',
        help="sigma_a for sar and ra [ADC counts], or 'auto' (default): each method's own "
        "estimate from the run (the two methods' amplitudes have different scales)",
    )
    p.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='PARAM=VALUE',
        help='override a mapper parameter for every method, e.g. occupancy.sigma_a=10 '
        '(repeatable)',
    )
    p.add_argument('--pairs', type=int, default=200, help='planning start/goal pairs per map')
    p.add_argument('--seed', type=int, default=0, help='seed of the start/goal generator')
    fanout.add_arguments(p)
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(run=run)


def run(args) -> int:
    methods = tasks.parse_methods(args.methods)
    sigma = 'auto' if args.sigma_a == 'auto' else parse_sigma_a(args.sigma_a)
    with_overrides(
        MapperConfig(), args.set
    )  # a bad --set fails now, not after simulating the scenes
    seeds = _seeds(args.seeds, args.scenes)
    out = Path(args.out)
    fan = Fanout(args.workers, args.scheduler, progress=not args.quiet)
    show = fan.serial and not args.quiet  # a worker's own bars would garble the terminal
    scenes = []  # (name, seed, run folder, {method: task}, {baseline: task})
    named = {}  # name in the tables: the argument it came from
    for scene_arg, seed in [(s, seed) for s in args.scenes for seed in seeds]:
        name, sim, scene_path = _run_folder(scene_arg, out, args, seed)
        if name in named:
            raise ConfigError(
                f'{named[name]} and {scene_arg} would both be named {name!r} in the tables: '
                'give each run a folder of its own name'
            )
        named[name] = scene_arg
        source = (
            sim
            if scene_path is None
            else fan.submit(
                f'{name} simulate',
                tasks.simulate_scene,
                scene_path,
                seed,
                str(sim),
                args.duration,
                args.loops,
                show,
                args.effect,
            )
        )
        gt = str(sim / 'gt' / 'map.yaml')
        mapped = {
            m: fan.submit(
                f'{name} {m}',
                tasks.map_input,
                source,
                str(out / name / m),
                args.set,
                m,
                sigma,
                show,
                f'{name} {m}',
            )
            for m in methods
        }
        scored = {
            m: fan.submit(f'{name} {m} evaluate', tasks.evaluate_map, h, gt, args.pairs, args.seed)
            for m, h in mapped.items()
        }
        pairs = {
            m: fan.submit(
                f'{name} sar against {m}',
                tasks.paired,
                gt,
                scored['sar'],
                scored[m],
                args.pairs,
                args.seed,
            )
            for m in methods
            if m != 'sar' and 'sar' in methods
        }
        scenes.append((name, seed, sim, scored, pairs))
    results = fan.run()
    failed = failures(results)
    rows, paired, complete = [], {}, set()
    for name, seed, sim, scored, pairs in scenes:
        done = {
            m: results[h.name]
            for m, h in scored.items()
            if not isinstance(results[h.name], TaskFailure)
        }
        for method, result in done.items():
            result = dict(result)
            result.pop('map')
            rows.append(
                {
                    'scene': name,
                    'method': method,
                    'sigma_a': result.pop('sigma_a'),
                    **result,
                    **(
                        {}
                        if seed is None
                        else {'base_scene': name[: -len(f'_s{seed}')], 'scene_seed': seed}
                    ),
                }
            )
        if len(done) == len(methods):
            complete.add(name)
            gt = read_map_server(sim / 'gt' / 'map.yaml')
            _figure(
                out / name / 'compare.png',
                gt,
                {m: read_map_server(out / name / m / 'map.yaml') for m in methods},
            )
        if pairs and all(not isinstance(results[h.name], TaskFailure) for h in pairs.values()):
            paired[name] = {m: results[h.name] for m, h in pairs.items()}
    whole = [r for r in rows if r['scene'] in complete]  # verdicts need every method of a scene
    verdicts = sar_verdicts(whole) if 'sar' in methods and len(methods) > 1 and whole else {}
    spread = across_seeds(whole, verdicts) if seeds != [None] and whole else []
    summary = {
        'methods': methods,
        'loops': args.loops,
        'duration': args.duration,
        'set': args.set,
        'sigma_a': args.sigma_a,
        'seeds': [s for s in seeds if s is not None],
        'pairs': args.pairs,
        'seed': args.seed,
        'rows': rows,
        'sar_beats_baselines': verdicts,
        'paired_with_sar': paired,
        'across_seeds': spread,
        'means': scene_means(whole),
        'failed': [f.to_dict() for f in failed],
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / 'compare.json').write_text(json_report.dumps(summary))
    text = tables(rows, verdicts) + (paired_table(paired) if paired else '')
    text += mean_table(summary['means']) if len(summary['means']) and len(complete) > 1 else ''
    text += seed_table(spread) if spread else ''
    text += fanout.failed_table(failed) if failed else ''
    (out / 'compare.md').write_text(text)
    print(text)
    return 1 if failed else 0


def _seeds(text: str | None, scenes: list[str]) -> list[int | None]:
    """
    ``--seeds`` as integers ([None]: each scene's own seed).

    Seeds re-simulate, so scenes must be YAMLs.
    """
    if text is None:
        return [None]
    try:
        seeds = [int(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise ConfigError(f'--seeds must be comma-separated integers, found {text!r}') from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f'--seeds must name at least one seed, each once, found {text!r}')
    folders = [s for s in scenes if Path(s).is_dir()]
    if folders:
        raise ConfigError(
            '--seeds simulates each scene anew: give scene YAMLs, not run folders '
            f'({", ".join(folders)})'
        )
    return seeds


def _run_folder(
    scene_arg: str, out: Path, args, seed: int | None = None
) -> tuple[str, Path, str | None]:
    """
    (scene name, run folder, scene YAML to simulate into it or None when the folder holds the run).

    A folder written by ``rpm-ros simulate`` is used as it is, under its own name, or its
    parent's when it is a comparison's ``OUT/<name>/sim``. A scene YAML goes to
    ``OUT/<name>/sim``; a run already there is reused when it was made as asked
    (:func:`_check_reused`). With ``seed`` the scene is simulated with that seed under the name
    ``<name>_s<seed>``.
    """
    path = Path(scene_arg)
    if path.is_dir():
        if not (path / 'params.yaml').is_file() or not (path / 'gt' / 'map.yaml').is_file():
            raise ConfigError(
                f"{path}: not a folder written by 'rpm-ros simulate' (needs params.yaml and "
                'gt/map.yaml)'
            )
        name = path.resolve().parent.name if path.name == 'sim' else path.name
        return name, path, None
    scene = tasks.scene_variant(str(path), seed, args.effect)
    sim = out / scene.name / 'sim'
    if (sim / 'params.yaml').is_file() and (sim / 'gt' / 'map.yaml').is_file():
        _check_reused(sim, scene, args.loops, args.duration)
        print(f'rpm-ros compare: {scene.name}: reusing the run in {sim}', file=sys.stderr)
        return scene.name, sim, None
    return scene.name, sim, str(path)


def _check_reused(sim: Path, scene, loops: int | None, duration: float | None) -> None:
    """
    Refuse to reuse a run simulated with other chirp loops, duration or scene description.

    The scene and duration are checked where the run has its ``simulated.json`` (a run
    without one is checked on its loops only); the loops always, where ``--loops`` is given.
    """
    from rpm_ros.radar.capture import Capture
    from rpm_ros.sim.run import read_run_record, scene_fingerprint

    wrong = []
    if loops is not None:
        found = Capture(sim / scene.radars[0].name).profile.num_loops
        if found != loops:
            wrong.append(f'at {found} chirp loops, --loops asks for {loops}')
    record = read_run_record(sim)
    if record is not None:
        if record.get('duration') != duration:
            wrong.append(
                f'of --duration {record.get("duration")} s, this call asks for {duration}'
            )
        if record.get('scene_fingerprint') != scene_fingerprint(scene):
            wrong.append(
                f'of another description of the scene (simulated with seed {record.get("seed")}; '
                'this '
                f"call's scene, from {scene.source}, has seed {scene.seed}, and other keys may "
                'differ)'
            )
    if wrong:
        raise ConfigError(
            f'{sim} holds a run of {scene.name} '
            + '; '.join(wrong)
            + ': remove that folder, or give the options it was made with'
        )


def _figure(path: Path, gt, maps: dict) -> Path:
    """
    Draw the ground truth and each method's map, one panel each with shared axes; return the path.

    The panels are cropped to the ground truth.
    """
    return figures.panels_figure(
        path,
        {'LiDAR ground truth': gt, **{m.upper(): g for m, g in maps.items()}},
        crop_to=gt,
        suptitle=path.parent.name,
    )
