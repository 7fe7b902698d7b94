"""``rpm-ros capture-info DIR``: a JSON summary of an MMWCAS capture folder."""

from __future__ import annotations

import json
import warnings

from rpm_ros.radar.capture import Capture
from rpm_ros.radar.profile import ChirpProfile


def register(sub) -> None:
    p = sub.add_parser('capture-info', help='print a JSON summary of an MMWCAS capture folder')
    p.add_argument('folder', help='capture folder holding master_0000_data.bin, ...')
    p.add_argument('--config', help='mmWave Studio *.mmwave.json (default: the one in the folder)')
    p.add_argument(
        '--start-time',
        type=float,
        help='ROS time of the first frame [s] (default: start_time.txt)',
    )
    p.set_defaults(run=run)


def run(args) -> int:
    profile = ChirpProfile.from_mmwave_json(args.config) if args.config else None
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # the same messages are listed under "problems"
        capture = Capture(  # a chip missing is reported under "problems", not refused
            args.folder, profile=profile, start_time=args.start_time, allow_missing_chips=True
        )
    print(json.dumps(capture.summary(), indent=2))
    return 0
