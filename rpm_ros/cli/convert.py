"""``rpm-ros convert SEQUENCE_DIR --out BAG``: a dataset sequence becomes a rosbag2 to replay."""

from __future__ import annotations

import heapq
from pathlib import Path
import sys

from rpm_ros.errors import ConfigError
from rpm_ros.io.bag import RunBagWriter
from rpm_ros.io.dataset import is_sequence, open_sequence_radars, read_lio_trajectory
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.progress import progress_for
from rpm_ros.topics import DEFAULT_ODOMETRY_TOPIC
import yaml


def register(sub) -> None:
    p = sub.add_parser(
        'convert', help='write a dataset sequence as a rosbag2 (/Odometry + raw radar topics)'
    )
    p.add_argument('sequence', help='sequence folder (radar0/, radar1/, config/, stamp/, pose/)')
    p.add_argument(
        '--out', required=True, help='rosbag2 folder to create (params.yaml is written inside)'
    )
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p.add_argument('--quiet', action='store_true')
    p.set_defaults(run=run)


def run(args) -> int:
    folder, out = Path(args.sequence), Path(args.out)
    if not is_sequence(folder):
        raise ConfigError(
            f'{folder}: not a dataset sequence (expected radar0/ and stamp/radar_start.txt)'
        )
    if out.exists():
        raise ConfigError(f'{out}: already exists; choose a new folder for the bag')
    radars = open_sequence_radars(folder)
    track = read_lio_trajectory(folder / 'pose' / 'pose_imu_lio.txt')
    events = [(float(t), 0, '', i) for i, t in enumerate(track.stamps)]
    events += [
        (float(r.capture.timestamps[i]), 1, r.name, i)
        for r in radars
        for i in range(len(r.capture))
    ]
    by_name = {r.name: r for r in radars}
    heapq.heapify(events)
    progress, total, done = progress_for('convert', args.quiet), len(events), 0
    with RunBagWriter(out, storage=args.storage) as bag:
        for r in radars:
            bag.chirp_config(
                r.name,
                float(track.stamps[0]),
                chirp_config_json(r.capture.profile, r.capture.chips),
            )
        while events:
            t, kind, name, i = heapq.heappop(events)
            if kind == 0:
                bag.odometry(t, track.positions[i], track.quaternions[i])
            else:
                bag.radar_frame(name, t, by_name[name].capture.frame_iq(i))
            done += 1
            progress(done, total)
    params = {'radars': [r.name for r in radars], 'odometry_topic': DEFAULT_ODOMETRY_TOPIC}
    for r in radars:
        T = r.body_T_radar
        calib = folder / 'config' / f'{r.name}_calib.mat'
        params[r.name] = {
            'extrinsic_T': [float(v) for v in T[:3, 3]],
            'extrinsic_R': [float(v) for v in T[:3, :3].reshape(-1)],
            'frame_id': r.name,
            'calibration': str(calib.resolve()) if calib.exists() else '',
        }
    (out / 'params.yaml').write_text(
        yaml.safe_dump({'/**': {'ros__parameters': params}}, sort_keys=False)
    )
    print(f'wrote {out} ({total} messages) and {out / "params.yaml"}', file=sys.stderr)
    return 0
