"""
Back-projection on a GPU: speed at the paper's configuration and agreement with the CPU map.

Two parts, on the ``--device`` given (``cuda`` on a machine with a GPU; ``cpu`` for a dry run):

- the map of a short recorded run (``--run``, from ``bench/gpu.sh prepare``) made with
  ``sar.backend`` exact and grouped on the device and on this machine's CPU: seconds per frame
  and the device map's F-score and Chamfer distance against the CPU map's occupied cells;
- two radars at ``--loops`` (the paper: 64) on simulated frames: the real-time factor of the
  whole mapper (processing time per frame times the two radars' 20 frames a second), exact and
  grouped. ``bench/backprojection.py --device cuda`` gives the kernel's cell-updates per second.

Last line: key=value figures.

    python bench/gpu_check.py --run .gpu/run [--device cuda] [--loops 64] [--frames 12]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import importlib
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def agreement(run: Path, device: str, backend: str, work: Path) -> dict:
    """Map ``run`` on ``device`` and on the CPU; return their seconds per frame and agreement."""
    from rpm_ros.evaluation.fidelity import fidelity
    from rpm_ros.io.map_files import read_npz
    from rpm_ros.io.run_input import open_input
    from rpm_ros.offline import map_run

    base = open_input(run).params.config
    seconds, grids = {}, {}
    for where in dict.fromkeys(('cpu', device)):  # a dry run on the CPU maps once
        config = replace(base, sar=replace(base.sar, backend=backend, device=where))
        out = work / f'{backend}_{where}'
        stats = map_run(run, out, config)
        seconds[where] = stats['seconds_per_frame']
        grids[where] = read_npz(out / 'map.npz')
    against = fidelity(grids['cpu'], grids[device])
    return {
        'cpu_s': seconds['cpu'],
        'device_s': seconds[device],
        'f': against['fscore'],
        'cd': against['chamfer'],
    }


def two_radar_speed(device: str, backend: str, loops: int, frames: int) -> dict:
    """Return seconds per frame and the real-time factor of the whole mapper, two radars."""
    from rpm_ros.config import MapperConfig
    from rpm_ros.methods.sar import SarMethod
    from rpm_ros.radar.profile import ChirpProfile
    from rpm_ros.radar.setup import RadarSetup

    sys.path.insert(0, str(REPO / 'bench'))
    simulated_frame = importlib.import_module('backprojection').frame  # the bench folder's own

    profile = ChirpProfile(num_loops=loops)
    config = MapperConfig()
    config = replace(config, sar=replace(config.sar, backend=backend, device=device))
    setups = [RadarSetup(name, profile, np.eye(4)) for name in ('radar0', 'radar1')]
    mapper = SarMethod(config, setups)
    raw, _, _, _ = simulated_frame(profile)
    iq = raw.astype(np.complex64)
    t = profile.chirp_start_times()
    times = []
    for k in range(frames + 2):
        shift = 0.1 * k
        poses = np.broadcast_to(np.eye(4), t.shape + (4, 4)).copy()
        poses[..., 0, 3] = t + shift
        start = time.perf_counter()
        mapper.integrate(setups[k % 2].name, iq, poses)
        if device == 'cuda':
            import torch

            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    per_frame = float(np.median(times[2:]))  # after the first two: compilation, caches
    return {'per_frame_s': per_frame, 'rtf': per_frame * 2 / profile.frame_period}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--run', required=True, help='a run folder (bench/gpu.sh prepare)')
    ap.add_argument('--device', default='cuda', choices=('cuda', 'cpu'))
    ap.add_argument('--loops', type=int, default=64, help='chirp loops of the speed part')
    ap.add_argument('--frames', type=int, default=12, help='frames timed per backend')
    args = ap.parse_args()
    if args.device == 'cuda':
        import torch

        if not torch.cuda.is_available():
            raise SystemExit('gpu_check: torch sees no CUDA device; run with --device cpu here')
        print(f'device: {torch.cuda.get_device_name(0)}, torch {torch.__version__}', flush=True)
    figures = {}
    with tempfile.TemporaryDirectory(prefix='rpm_gpu_') as tmp:
        for backend in ('exact', 'grouped'):
            a = agreement(Path(args.run), args.device, backend, Path(tmp))
            print(
                f'{backend}: the run mapped in {a["device_s"]:.3f} s/frame on {args.device}, '
                f'{a["cpu_s"]:.3f} on the CPU; against the CPU map F {a["f"]:.4f}, '
                f'CD {a["cd"]:.4f} m',
                flush=True,
            )
            s = two_radar_speed(args.device, backend, args.loops, args.frames)
            print(
                f'{backend}: two radars at {args.loops} loops: {s["per_frame_s"]:.4f} s/frame, '
                f'real-time factor {s["rtf"]:.3f}',
                flush=True,
            )
            figures.update({
                f'{backend}_map_f_vs_cpu': f'{a["f"]:.4f}',
                f'{backend}_map_cd_vs_cpu_m': f'{a["cd"]:.4f}',
                f'{backend}_two_radar_rtf': f'{s["rtf"]:.4f}',
                f'{backend}_s_per_frame': f'{s["per_frame_s"]:.5f}',
            })
    print(f'device={args.device} loops={args.loops} '
          + ' '.join(f'{k}={v}' for k, v in figures.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
