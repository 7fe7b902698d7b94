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

import numpy as np
from rpm_ros import fanout
from rpm_ros.cli import tasks
from rpm_ros.cli.map import parse_sigma_a
from rpm_ros.config import MapperConfig, with_overrides
from rpm_ros.errors import ConfigError
from rpm_ros.evaluation.shares import difference_interval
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
    verdicts = _verdicts(whole) if 'sar' in methods and len(methods) > 1 and whole else {}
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


def _verdicts(rows: list[dict]) -> dict:
    """
    Return, per scene, whether SAR beats both baselines: Chamfer distance below, RoL above.

    With the values behind each verdict, and ``rol_difference``: SAR's RoL minus each
    baseline's with its 95 % interval (``difference_interval``); where the interval holds 0,
    the pairs cannot tell the two maps apart.
    """
    out = {}
    for scene in dict.fromkeys(r['scene'] for r in rows):
        by = {r['method']: r for r in rows if r['scene'] == scene}
        others = [m for m in by if m != 'sar']
        if 'sar' not in by or not others:
            raise ValueError(
                f'scene {scene!r}: a verdict needs SAR and a baseline, found {sorted(by)}'
            )
        sar = (by['sar']['rol_ok'], by['sar']['pairs'])
        out[scene] = {
            'chamfer': all(by['sar']['chamfer'] < by[m]['chamfer'] for m in others),
            'rol': all(by['sar']['rol'] > by[m]['rol'] for m in others),
            'values': {m: {'chamfer': by[m]['chamfer'], 'rol': by[m]['rol']} for m in by},
            'rol_difference': {
                m: list(difference_interval(sar, (by[m]['rol_ok'], by[m]['pairs'])))
                for m in others
            },
        }
    return out


def _verdict_line(scene: str, v: dict) -> str:
    parts = []
    for key, name, fmt in (('chamfer', 'CD', '{:.3f} m'), ('rol', 'RoL', '{:.3f}')):
        vals = ', '.join(f'{m} ' + fmt.format(x[key]) for m, x in v['values'].items())
        others = [x[key] for m, x in v['values'].items() if m != 'sar']
        tied = (
            not v[key]
            and others
            and v['values']['sar'][key] == (min if key == 'chamfer' else max)(others)
        )
        parts.append(f'on {name}: {"yes" if v[key] else "no, tied" if tied else "no"} ({vals})')
    diffs = [
        f'{m} {d:+.3f} (95 %: {lo:+.3f} to '
        f'{hi:+.3f}{", not distinguishable" if lo <= 0 <= hi else ""})'
        for m, (d, lo, hi) in v['rol_difference'].items()
    ]
    return f'- {scene}: SAR best ' + '; '.join(parts) + "; SAR's RoL minus " + ', '.join(diffs)


def tables(rows: list[dict], verdicts: dict) -> str:
    """Return the paper's two tables, fidelity and planning, as Markdown."""
    fid = [
        '| scene | method | sigma_a | CD [m] | HD [m] | F-score | precision | recall |',
        '|---|---|---|---|---|---|---|---|',
    ]
    fid += [
        f'| {r["scene"]} | {r["method"]} | '
        f'{"-" if r["sigma_a"] is None else format(r["sigma_a"], ".3g")} | '
        f'{r["chamfer"]:.3f} | {r["hausdorff"]:.2f} | {r["fscore"]:.3f} | {r["precision"]:.3f} | '
        f'{r["recall"]:.3f} |'
        for r in rows
    ]
    plan = [
        '| scene | method | RoL [95 %] | LoR [95 %] | pairs | no path (radar map) | free cells '
        'not free in GT |',
        '|---|---|---|---|---|---|---|',
    ]
    plan += [
        f'| {r["scene"]} | {r["method"]} | {_share(r, "rol")} | {_share(r, "lor")} | {r["pairs"]} '
        '| '
        f'{r["no_path_radar"]} | {r["false_free"]:.3f} |'
        for r in rows
    ]
    text = 'Obstacle fidelity\n\n' + '\n'.join(fid) + '\n\nPlanning\n\n' + '\n'.join(plan) + '\n'
    if verdicts:
        lines = [_verdict_line(s, v) for s, v in verdicts.items()]
        text += '\nSAR against the baselines\n\n' + '\n'.join(lines) + '\n'
    return text


MEAN_KEYS = ('chamfer', 'fscore', 'rol', 'lor', 'false_free')


def scene_means(rows: list[dict]) -> list[dict]:
    """
    Return each method's mean over the scenes of ``rows``: CD [m], F-score, RoL, LoR, false free.

    The figures the paper's table gives over its sequences; one row per method, in the rows'
    order, with the number of scenes behind it.
    """
    out = []
    for method in dict.fromkeys(r['method'] for r in rows):
        mine = [r for r in rows if r['method'] == method]
        out.append(
            {'method': method, 'scenes': len(mine),
             **{k: float(np.mean([r[k] for r in mine])) for k in MEAN_KEYS}}
        )
    return out


def mean_table(means: list[dict]) -> str:
    """Return :func:`scene_means` as Markdown, the figures beside which the paper's stand."""
    lines = [
        '| method | scenes | CD [m] | F-score | RoL | LoR | free cells not free in GT |',
        '|---|---|---|---|---|---|---|',
    ]
    lines += [
        f'| {m["method"]} | {m["scenes"]} | {m["chamfer"]:.3f} | {m["fscore"]:.3f} | '
        f'{m["rol"]:.3f} | {m["lor"]:.3f} | {m["false_free"]:.3f} |'
        for m in means
    ]
    return '\nMean over the scenes\n\n' + '\n'.join(lines) + '\n'


def paired_table(paired: dict) -> str:
    """
    Return a Markdown table per scene: SAR against each baseline on the same planning pairs.

    The pairs as :func:`rpm_ros.evaluation.planning.paired_planning` draws them.
    """
    lines = [
        '| scene | baseline | pairs | RoL SAR / baseline | pairs only SAR / only baseline gets '
        'right | '
        'McNemar p | LoR SAR / baseline | only SAR / only baseline | McNemar p |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for scene, by in paired.items():
        for m, v in by.items():
            lines.append(
                f'| {scene} | {m} | {v["pairs"]} | {v["rol_a"]:.3f} / {v["rol_b"]:.3f} | '
                f'{v["rol_a_only"]} / {v["rol_b_only"]} | {v["rol_p"]:.2g} | {v["lor_a"]:.3f} / '
                f'{v["lor_b"]:.3f} | {v["lor_a_only"]} / {v["lor_b_only"]} | {v["lor_p"]:.2g} |'
            )
    return (
        '\nSAR against each baseline on the same pairs (free in the ground truth and in both '
        'maps)\n\n'
        + '\n'.join(lines)
        + '\n'
    )


def across_seeds(rows: list[dict], verdicts: dict) -> list[dict]:
    """
    Return, per scene and method, its figures over the seeds.

    Mean, sample standard deviation, min and max of CD, F and RoL, and (SAR's rows) in how many
    seeds SAR beat both baselines on CD and on RoL.
    """
    out = []
    groups = dict.fromkeys((r['base_scene'], r['method']) for r in rows)
    for base, method in groups:
        mine = [r for r in rows if (r['base_scene'], r['method']) == (base, method)]
        entry = {'scene': base, 'method': method, 'seeds': [r['scene_seed'] for r in mine]}
        for key in ('chamfer', 'fscore', 'rol'):
            v = np.array(
                [r[key] for r in mine], float
            )  # an empty map's CD is inf: its mean is inf too
            entry[key] = {
                'mean': float(v.mean()),
                'std': float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                'min': float(v.min()),
                'max': float(v.max()),
            }
        if method == 'sar' and verdicts:
            entry['sar_best_chamfer'] = sum(bool(verdicts[r['scene']]['chamfer']) for r in mine)
            entry['sar_best_rol'] = sum(bool(verdicts[r['scene']]['rol']) for r in mine)
        out.append(entry)
    return out


def seed_table(spread: list[dict]) -> str:
    """Markdown: the across-seeds summary (mean +- sample standard deviation, and SAR's wins)."""
    lines = [
        '| scene | method | seeds | CD [m] | F-score | RoL | SAR best on CD / RoL |',
        '|---|---|---|---|---|---|---|',
    ]
    for e in spread:
        cells = [f'{e[k]["mean"]:.3f} +- {e[k]["std"]:.3f}' for k in ('chamfer', 'fscore', 'rol')]
        n = len(e['seeds'])
        wins = (
            f'{e["sar_best_chamfer"]} / {e["sar_best_rol"]} of {n}'
            if 'sar_best_chamfer' in e
            else ''
        )
        lines.append(
            f'| {e["scene"]} | {e["method"]} | {n} | ' + ' | '.join(cells) + f' | {wins} |'
        )
    return '\nAcross seeds (mean +- sample standard deviation)\n\n' + '\n'.join(lines) + '\n'


def _share(row: dict, key: str) -> str:
    """``0.925 [0.880, 0.954]``: a planning share and its 95 % Wilson interval."""
    lo, hi = row[f'{key}_interval']
    return f'{row[key]:.3f} [{lo:.3f}, {hi:.3f}]'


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
