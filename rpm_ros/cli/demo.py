"""``rpm-ros demo``: the main job, end to end on a simulated corridor."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from rpm_ros.cli.progress import progress_for
from rpm_ros.radar.capture import Capture
from rpm_ros.sim.run import simulate
from rpm_ros.sim.scene import load_scene

SCENES = Path(__file__).resolve().parents[1] / "data" / "scenes"


def register(sub) -> None:
    p = sub.add_parser("demo", help="simulate the example corridor and run it through rpm_ros end to end")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.add_argument("--duration", type=float, default=8.0, help="seconds of corridor to simulate [s]")
    p.add_argument("--loops", type=int, default=16, help="chirp loops per frame (the paper uses 64)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    start = time.monotonic()
    scene = load_scene(SCENES / "corridor.yaml")
    _step(f"1/2 simulating {args.duration:g} s of the corridor ({args.loops} loops, both radars) into {out}")
    simulate(scene, out / "sim", duration=args.duration, loops=args.loops, progress=progress_for("simulate", args.quiet))
    _step("2/2 reading the radar0 capture back")
    info = Capture(out / "sim" / "radar0").summary()
    print(json.dumps({k: info[k] for k in ("chips", "frames", "first_stamp", "last_stamp", "frame_period", "problems")},
                     indent=2))
    _step(f"done in {time.monotonic() - start:.0f} s; pictures: {out / 'sim' / 'scene.png'}")
    return 0


def _step(text: str) -> None:
    print(f"[rpm-ros demo] {text}", file=sys.stderr, flush=True)
