"""``rpm-ros evaluate MAP.yaml --gt GT.yaml``: obstacle fidelity against a ground-truth map."""
from __future__ import annotations

import json
from pathlib import Path

from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io.map_files import read_map_server, read_npz


def register(sub) -> None:
    p = sub.add_parser("evaluate", help="Chamfer, Hausdorff and F-score (0.2 m) of a map against ground truth")
    p.add_argument("map", help="map_server YAML (or .npz) to evaluate")
    p.add_argument("--gt", required=True, help="ground truth map_server YAML (or .npz)")
    p.add_argument("--json", help="also write the metrics to this file")
    p.add_argument("--allow-pickle", action="store_true", help="allow a dataset's map/lidar.pkl ground truth")
    p.add_argument("--gt-axis-order", choices=("xy", "yx"), help="axis order of a pickled ground truth grid")
    p.set_defaults(run=run)


def read_map(path: str):
    """A map from a map_server YAML or an rpm_ros .npz."""
    return read_npz(path) if Path(path).suffix == ".npz" else read_map_server(path)


def run(args) -> int:
    if Path(args.gt).suffix == ".pkl":
        from rpm_ros.io.dataset import read_lidar_pickle
        gt, order = read_lidar_pickle(Path(args.gt), args.allow_pickle, args.gt_axis_order)
    else:
        gt, order = read_map(args.gt), None
    metrics = fidelity(gt, read_map(args.map))
    if order:
        metrics["gt_axis_order"] = order
    text = json.dumps(metrics, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text)
    return 0
