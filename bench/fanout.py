"""
``rpm-ros compare`` of the three simple example scenes, serially and on a local Dask cluster.

The comparison (simulation, mapping with SAR, RA and CFAR, evaluation) runs serially
(``--workers 1``, the reference) and on ``--workers`` Dask workers, in fresh folders each;
prints each wall time, the speed-up, and whether the tables are the same to the last digit.

    .venv/bin/python bench/fanout.py [--duration 10] [--loops 8] [--workers 2]
        [--scenes simple/corridor,simple/hall,simple/square] [--out out/bench_fanout]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import time

from rpm_ros.cli import main as cli


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'


def timed_compare(
    out: Path, workers: int, duration: float | None, loops: int, pairs: int, scenes: list[str]
) -> float:
    """Return the wall time [s] of one ``rpm-ros compare`` of ``scenes`` into a fresh ``out``."""
    shutil.rmtree(out, ignore_errors=True)
    args = [
        'compare',
        *(str(SCENES / f'{s}.yaml') for s in scenes),
        '--out',
        str(out),
        '--loops',
        str(loops),
        '--pairs',
        str(pairs),
        '--workers',
        str(workers),
        '--quiet',
    ]
    if duration is not None:
        args += ['--duration', str(duration)]
    start = time.monotonic()
    code = cli(args)
    if code != 0:
        raise SystemExit(f'rpm-ros compare --workers {workers} exited {code}')
    return time.monotonic() - start


def tables(out: Path) -> dict:
    """compare.json without the per-frame timings (the one thing a rerun may change)."""
    summary = json.loads((out / 'compare.json').read_text())
    for row in summary['rows']:
        row.pop('seconds_per_frame')
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument(
        '--duration', type=float, default=10.0, help='seconds of each scene (0: whole runs)'
    )
    ap.add_argument('--loops', type=int, default=8)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--pairs', type=int, default=200)
    ap.add_argument(
        '--scenes', default='simple/corridor,simple/hall,simple/square',
        help='comma-separated shipped scenes (simple/: walls along the path)',
    )
    ap.add_argument('--out', default='out/bench_fanout')
    args = ap.parse_args()
    duration = args.duration or None
    out = Path(args.out)
    scenes = [s for s in args.scenes.split(',') if s]
    serial = timed_compare(out / 'serial', 1, duration, args.loops, args.pairs, scenes)
    print(f'serial (--workers 1): {serial:.1f} s', flush=True)
    fanned = timed_compare(out / 'fanned', args.workers, duration, args.loops, args.pairs, scenes)
    print(f'local cluster (--workers {args.workers}): {fanned:.1f} s', flush=True)
    same = tables(out / 'serial') == tables(out / 'fanned')
    print(
        f'serial_s={serial:.1f} workers={args.workers} fanned_s={fanned:.1f} '
        f'speedup={serial / fanned:.2f} '
        f'identical_tables={same}'
    )


if __name__ == '__main__':
    main()
