"""
The antenna ablation.

One run mapped with the first 1, 2, 3 and all 4 cascade chips (``sar.devices``), each with its own
``sigma_a`` estimate, evaluated against the run's ground truth; writes ``ablation.md``,
``ablation.json`` and ``ablation.png`` (F-score, Chamfer distance and LoR against the chips used).

    .venv/bin/python bench/antenna_ablation.py [--run RUN_DIR | --scene simple/corridor --loops 8]
        [--out out/ablation]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rpm_ros.cli import main as cli
from rpm_ros.cli import tasks
from rpm_ros.fanout import failures, Fanout
from rpm_ros.io.figures import bars_figure


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument(
        '--run',
        help='a run folder written by rpm-ros simulate (default: simulate --scene into OUT/sim)',
    )
    ap.add_argument(
        '--scene', default='simple/corridor', help='a shipped scene: simple/corridor, lab, ...'
    )
    ap.add_argument('--loops', type=int, default=8)
    ap.add_argument('--duration', type=float, help='simulate only the first S seconds')
    ap.add_argument('--pairs', type=int, default=200)
    ap.add_argument(
        '--effect', action='append', default=[], metavar='KEY=VALUE',
        help='a simulator effect for the scene (as rpm-ros simulate --effect)',
    )
    ap.add_argument(
        '--set', action='append', default=[], metavar='PARAM=VALUE',
        help='override a mapper parameter for every map (as rpm-ros compare --set)',
    )
    ap.add_argument(
        '--workers', type=int, default=None, help='local Dask workers (1: one after another)'
    )
    ap.add_argument('--out', default='out/ablation')
    args = ap.parse_args()
    out = Path(args.out)
    run = Path(args.run) if args.run else out / 'sim'
    if not (run / 'simulated.json').is_file():
        sim = [
            'simulate',
            str(SCENES / f'{args.scene}.yaml'),
            '--out',
            str(run),
            '--loops',
            str(args.loops),
            '--no-bag',
            '--quiet',
        ]
        if args.duration:
            sim += ['--duration', str(args.duration)]
        for item in args.effect:
            sim += ['--effect', item]
        if cli(sim) != 0:
            raise SystemExit('simulation failed')
    fan = Fanout(args.workers, progress=True)
    gt = str(run / 'gt' / 'map.yaml')
    handles = {}
    for chips in (1, 2, 3, 4):
        mapped = fan.submit(
            f'{chips} chips',
            tasks.map_input,
            str(run),
            str(out / f'devices{chips}'),
            [*args.set, f'sar.devices={chips}'],
            'sar',
            'auto',
            False,
            f'{chips} chips',
        )
        handles[chips] = fan.submit(
            f'{chips} chips evaluate', tasks.evaluate_map, mapped, gt, args.pairs, 0
        )
    results = fan.run()
    if failures(results):
        raise SystemExit('; '.join(f'{f.name}: {f.error}' for f in failures(results)))
    rows = [{'devices': c, **results[h.name]} for c, h in handles.items()]
    lines = [
        '| chips | sigma_a | F-score | CD [m] | precision | recall | RoL | LoR | false_free |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    lines += [
        f'| {r["devices"]} | {r["sigma_a"]:.3g} | {r["fscore"]:.3f} | {r["chamfer"]:.3f} | '
        f'{r["precision"]:.3f} '
        f'| {r["recall"]:.3f} | {r["rol"]:.3f} | {r["lor"]:.3f} | {r["false_free"]:.3f} |'
        for r in rows
    ]
    text = '\n'.join(lines) + '\n'
    out.mkdir(parents=True, exist_ok=True)
    (out / 'ablation.md').write_text(text)
    (out / 'ablation.json').write_text(json.dumps(rows, indent=1))
    bars_figure(
        out / 'ablation.png',
        'cascade chips used',
        [str(r['devices']) for r in rows],
        {
            'F-score': [r['fscore'] for r in rows],
            'Chamfer distance [m]': [r['chamfer'] for r in rows],
            'LoR': [r['lor'] for r in rows],
        },
        f'Antenna ablation: {run.name}',
    )
    print(text)
    print(
        ' '.join(f'f_{r["devices"]}chips={r["fscore"]:.3f}' for r in rows)
        + f' f_ratio_4_vs_1={rows[-1]["fscore"] / max(rows[0]["fscore"], 1e-9):.3f}'
    )


if __name__ == '__main__':
    main()
