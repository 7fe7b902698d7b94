"""
The independent tasks that ``compare``, ``tune`` and ``batch`` fan out (:mod:`rpm_ros.fanout`).

Each takes paths and small settings and opens what it reads itself, so a
Dask worker needs only the package and the data path. Each records what it
made and from what (:func:`rpm_ros.fanout.once`), so a rerun skips the tasks
whose outputs are complete.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil

import rpm_ros
from rpm_ros.errors import ConfigError
from rpm_ros.fanout import once
from rpm_ros.methods import method_class, METHODS
from rpm_ros.progress import progress_for


MAPPED = 'mapped.json'  # a map folder's record: input, method and configuration it was mapped from
# its evaluation's record: the map, the ground truth, the planning settings
EVALUATED = 'evaluated.json'


def parse_methods(text: str) -> list[str]:
    """
    Return a ``--methods`` list (comma-separated subset of :data:`METHODS`).

    Refused by name when it is not one.
    """
    methods = [m for m in text.split(',') if m]
    if not methods or set(methods) - set(METHODS):
        raise ConfigError(
            f'--methods must be a comma-separated subset of {",".join(METHODS)}, found {text!r}'
        )
    return methods


def input_fingerprint(path: str | Path) -> dict:
    """
    Return what identifies an input's contents cheaply.

    Every file's relative path, size and modification time (a simulated run's files change whenever
    it is simulated again).
    """
    path = Path(path).resolve()
    if path.is_file():
        st = path.stat()
        return {'path': str(path), 'files': [[path.name, st.st_size, st.st_mtime_ns]]}
    files = []
    for root, dirs, names in os.walk(path):
        dirs.sort()
        for name in sorted(names):
            st = (Path(root) / name).stat()
            files.append([str((Path(root) / name).relative_to(path)), st.st_size, st.st_mtime_ns])
    return {'path': str(path), 'files': files}


def scene_variant(scene_path: str, seed: int | None = None, effects: list[str] = ()):
    """
    Return the scene of ``scene_path`` as a comparison simulates it.

    With ``seed``, that seed under the name ``<name>_s<seed>``; ``effects``: ``KEY=VALUE``
    overrides of its effects (:func:`rpm_ros.sim.scene.with_effects`).
    """
    from dataclasses import replace

    from rpm_ros.sim.scene import load_scene, with_effects

    scene = with_effects(load_scene(scene_path), list(effects))
    if seed is not None:
        scene = replace(scene, seed=seed, name=f'{scene.name}_s{seed}')
    return scene


def simulate_scene(
    scene_path: str,
    seed: int | None,
    sim: str,
    duration: float | None,
    loops: int | None,
    show_progress: bool,
    effects: list[str] = (),
) -> str:
    """
    Simulate :func:`scene_variant` of ``scene_path`` into ``sim``.

    A folder left by a simulation that stopped halfway (no ``params.yaml`` or ground truth yet) is
    this task's own output: it is removed and simulated anew. Returns ``sim``.
    """
    from rpm_ros.sim.run import simulate

    scene = scene_variant(scene_path, seed, effects)
    folder = Path(sim)
    if folder.exists() and not (
        (folder / 'params.yaml').is_file() and (folder / 'gt' / 'map.yaml').is_file()
    ):
        shutil.rmtree(folder)
    simulate(
        scene,
        folder,
        duration=duration,
        loops=loops,
        write_bag=False,  # the comparison reads the captures and odometry.csv
        progress=progress_for(f'{scene.name} simulate', not show_progress),
    )
    return sim


def map_input(
    source: str,
    folder: str,
    overrides: list[str],
    method: str,
    sigma_a: float | str | None,
    show_progress: bool,
    label: str,
    params_path: str | None = None,
    allow_pickle: bool = False,
) -> dict:
    """
    Map ``source`` with ``method`` into ``folder``: the run's configuration with ``overrides``.

    ``overrides``: ``PARAM=VALUE`` strings; SAR and RA with ``sigma_a`` [ADC counts], with
    their own estimate from the run (``"auto"``) or as configured (None). Returns ``{"map":
    folder, "sigma_a": used, "seconds_per_frame": ...}``; skipped when ``folder`` already holds
    this very map.
    """
    from dataclasses import replace

    from rpm_ros.config import with_overrides
    from rpm_ros.io.run_input import open_input
    from rpm_ros.offline import map_run, map_run_estimating_sigma

    config = with_overrides(
        open_input(source, params_path, allow_pickle=allow_pickle).params.config, overrides
    )
    uses_sigma = method_class(method).uses_sigma
    estimate = uses_sigma and sigma_a == 'auto'
    if uses_sigma and sigma_a not in (None, 'auto'):
        config = replace(config, occupancy=replace(config.occupancy, sigma_a=float(sigma_a)))
    key = {
        'version': rpm_ros.__version__,
        'input': input_fingerprint(source),
        'method': method,
        'config': config.flat(),
        'sigma_a_estimated': estimate,
    }

    def make() -> dict:
        progress = progress_for(label, not show_progress)
        kwargs = {'params_path': params_path, 'allow_pickle': allow_pickle}
        if estimate:
            stats = map_run_estimating_sigma(
                source, folder, config, method=method, progress=progress, **kwargs
            )
            used = stats['sigma_a_estimate']['sigma_a']
        else:
            stats = map_run(source, folder, config, method=method, progress=progress, **kwargs)
            used = config.occupancy.sigma_a if uses_sigma else None
        return {'map': folder, 'sigma_a': used, 'seconds_per_frame': stats['seconds_per_frame']}

    return once(folder, key, make, MAPPED)


def evaluate_map(
    mapped: dict, gt_path: str, pairs: int, seed: int, allow_pickle: bool = False
) -> dict:
    """
    Score ``mapped["map"]`` against the ground truth ``gt_path``.

    Fidelity, and planning when ``pairs`` > 0: ``mapped`` with the metrics added. Skipped when the
    same map was evaluated the same way.
    """
    folder = Path(mapped['map'])
    key = {
        'version': rpm_ros.__version__,
        'map': input_fingerprint(folder / 'map.npz'),
        'gt': input_fingerprint(gt_path),
        'pairs': pairs,
        'seed': seed,
    }

    def make() -> dict:
        from rpm_ros.evaluation.fidelity import fidelity
        from rpm_ros.evaluation.planning import planning_metrics

        gt, est = read_ground_truth(gt_path, allow_pickle), _read(folder)
        row = fidelity(gt, est)
        if pairs:
            plan = planning_metrics(gt, est, pairs, seed)
            plan.pop('_examples')
            row.update(plan)
        return row

    return {**mapped, **once(folder, key, make, EVALUATED)}


def paired(gt_path: str, a: dict, b: dict, pairs: int, seed: int) -> dict:
    """
    Return two maps' RoL and LoR on the same planning pairs (:func:`paired_planning`).

    ``a`` and ``b`` are :func:`map_input` results.
    """
    from rpm_ros.evaluation.planning import paired_planning

    return paired_planning(
        read_ground_truth(gt_path), _read(Path(a['map'])), _read(Path(b['map'])), pairs, seed
    )


def read_ground_truth(path: str, allow_pickle: bool = False):
    """
    Return a ground-truth map.

    map_server YAML, rpm_ros .npz, or a dataset's ``map/lidar.pkl``.
    """
    from rpm_ros.cli.evaluate import read_map

    if Path(path).suffix == '.pkl':
        from rpm_ros.io.dataset import read_lidar_pickle

        return read_lidar_pickle(Path(path), allow_pickle)[0]
    return read_map(path)


def _read(folder: Path):
    from rpm_ros.io.map_files import read_map_server

    return read_map_server(folder / 'map.yaml')
