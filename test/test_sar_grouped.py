"""The accelerated (grouped) back-projection maps a run as well as the exact one (issue: real time)."""
from pathlib import Path

import numpy as np
import yaml

from rpm_ros.cli import main as cli
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io.map_files import read_map_server, read_npz

SCENES = Path(__file__).resolve().parents[1] / "rpm_ros" / "data" / "scenes"


def _map(sim: Path, out: Path, backend: str) -> dict:
    config = {"sar": {"backend": backend, "group_loops": 16}}
    (out.parent / f"{backend}.yaml").write_text(yaml.safe_dump(config))
    assert cli(["map", str(sim), "--out", str(out), "--config", str(out.parent / f"{backend}.yaml"),
                "--sigma-a", "10", "--quiet"]) == 0
    gt = read_npz(sim / "gt" / "map.npz")
    return fidelity(gt, read_map_server(out / "map.yaml"))


def test_grouped_back_projection_maps_within_0_02_fscore_and_0_05_m_chamfer_of_exact(tmp_path):
    # 32 loops: two groups of 16 per frame, so the group bookkeeping is exercised, not one group per frame
    assert cli(["simulate", str(SCENES / "corridor.yaml"), "--out", str(tmp_path / "sim"), "--duration", "3",
                "--loops", "32", "--radars", "radar0", "--no-bag", "--quiet"]) == 0
    exact = _map(tmp_path / "sim", tmp_path / "exact", "exact")
    fast = _map(tmp_path / "sim", tmp_path / "grouped", "grouped")
    assert exact["precision"] > 0.8 and exact["n_map"] > 30         # the comparison is between real maps
    assert abs(fast["fscore"] - exact["fscore"]) <= 0.02, (fast, exact)
    assert abs(fast["chamfer"] - exact["chamfer"]) <= 0.05, (fast, exact)
    # cell by cell: the grouped map's walls are the exact map's walls
    same = fidelity(read_map_server(tmp_path / "exact" / "map.yaml"), read_map_server(tmp_path / "grouped" / "map.yaml"))
    assert same["fscore"] >= 0.9, same
    # the SAR images themselves agree (the scores could otherwise match by chance)
    with np.load(tmp_path / "exact" / "map.npz") as a, np.load(tmp_path / "grouped" / "map.npz") as b:
        ea, fa = a["sar_amplitude"], b["sar_amplitude"]
    assert ea.shape == fa.shape
    ser = 10 * np.log10(np.sum(ea ** 2) / np.sum((fa - ea) ** 2))
    assert ser > 25, f"grouped SAR amplitude vs exact: {ser:.1f} dB"
    print(f"exact {exact}\ngrouped {fast}\ngrouped vs exact {same}\nSAR amplitude SER {ser:.1f} dB")
