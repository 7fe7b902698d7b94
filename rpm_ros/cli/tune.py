"""``rpm-ros tune INPUT --param occupancy.sigma_a --values 2,5,10 --gt GT.yaml --out DIR``: a parameter sweep.

Maps the run once per value (the whole pipeline: occupancy updates depend on
the SAR map at their own time) and reports fidelity and planning metrics per
value, as JSON and as a Markdown table.
"""
from __future__ import annotations

import json
from pathlib import Path

from rpm_ros.cli.progress import progress_for
from rpm_ros.config import from_flat
from rpm_ros.errors import ConfigError
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.evaluation.planning import planning_metrics
from rpm_ros.io.map_files import read_map_server
from rpm_ros.io.run_input import open_input
from rpm_ros.offline import map_run


def register(sub) -> None:
    p = sub.add_parser("tune", help="sweep one mapper parameter and report the metrics per value")
    p.add_argument("input", help="run folder or bag (as for 'rpm-ros map')")
    p.add_argument("--param", default="occupancy.sigma_a", help="dotted parameter name (default occupancy.sigma_a)")
    p.add_argument("--values", required=True, help="comma-separated values")
    p.add_argument("--gt", required=True, help="ground truth map (map_server YAML or .npz)")
    p.add_argument("--out", required=True, help="output folder (one map per value, tune.json, tune.md)")
    p.add_argument("--method", choices=("sar", "ra"), default="sar")
    p.add_argument("--pairs", type=int, default=100, help="planning pairs per value (0: skip planning)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(run=run)


def run(args) -> int:
    from rpm_ros.cli.evaluate import read_map

    base = open_input(args.input).params.config.flat()
    if args.param not in base:
        raise ConfigError(f"--param {args.param!r} is not a mapper parameter (known: {', '.join(sorted(base))})")
    kind = type(base[args.param])
    gt = read_map(args.gt)
    rows = []
    for text in args.values.split(","):
        value = kind(text) if kind is not bool else text.lower() in ("1", "true", "yes")
        config = from_flat({**base, args.param: value}, "--param/--values")
        out = Path(args.out) / f"{args.param}={text}"
        map_run(args.input, out, config, method=args.method, progress=progress_for(f"{args.param}={text}", args.quiet))
        est = read_map_server(out / "map.yaml")
        row = {"value": value, **fidelity(gt, est)}
        if args.pairs:
            plan = planning_metrics(gt, est, args.pairs)
            plan.pop("_examples")
            row.update({k: plan[k] for k in ("rol", "lor")})
        rows.append(row)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "tune.json").write_text(json.dumps({"param": args.param, "rows": rows}, indent=2))
    keys = [k for k in ("fscore", "precision", "recall", "chamfer", "hausdorff", "rol", "lor") if k in rows[0]]
    table = [f"| {args.param} | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    table += [f"| {r['value']} | " + " | ".join(f"{r[k]:.3f}" for k in keys) + " |" for r in rows]
    (Path(args.out) / "tune.md").write_text("\n".join(table) + "\n")
    print("\n".join(table))
    return 0
