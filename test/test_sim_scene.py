from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rpm_ros.errors import SceneError
from rpm_ros.sim.ground_truth import build_ground_truth
from rpm_ros.sim.materials import MATERIALS
from rpm_ros.sim.run import check_path_clear, plan, simulate
from rpm_ros.sim.scene import load_scene, parse_scene
from rpm_ros.sim.surfaces import crossings, distance_to_segments, scene_segments, Segments
from rpm_ros.sim.trajectory import body_poses
import yaml


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'
SIMPLE = SCENES / 'simple'  # walls along the path, nothing behind them


def _doc(name='simple/corridor'):
    return yaml.safe_load((SCENES / f'{name}.yaml').read_text())


EXAMPLES = sorted(p.stem for p in SCENES.glob('*.yaml'))
SHIPPED = EXAMPLES + sorted(f'simple/{p.stem}' for p in SIMPLE.glob('*.yaml'))


def test_the_package_ships_five_example_scenes_and_three_simple_ones():
    assert EXAMPLES == ['corridor', 'hall', 'lab', 'office', 'square']
    assert SHIPPED[5:] == ['simple/corridor', 'simple/hall', 'simple/square']


@pytest.mark.parametrize('name', SHIPPED)
def test_example_scenes_load_with_a_path_clear_of_every_surface(name):
    scene = load_scene(SCENES / f'{name}.yaml')
    assert scene.name == name.removeprefix('simple/') and len(scene.radars) == 2
    path, segments = plan(scene).path, scene_segments(scene)
    check_path_clear(path, segments, name)  # raises where the path crosses one
    xy, _ = path.at(np.linspace(0.0, path.length, 200))
    gap = distance_to_segments(xy, segments).min()
    assert gap > 0.3, f'{name}: the path passes {gap:.2f} m from a surface'


def _segments(a, b) -> Segments:
    a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
    n = len(a)
    return Segments(a, b, np.zeros((n, 2)), np.ones(n, bool), np.zeros(n, int), np.ones(n, bool))


def test_distance_to_segments_by_hand():
    wall = _segments([[-1.0, 0.0]], [[1.0, 0.0]])
    np.testing.assert_allclose(
        distance_to_segments(np.array([[0.0, 1.0], [3.0, 0.0], [-2.0, -2.0]]), wall),
        [1.0, 2.0, np.sqrt(5.0)],  # above its middle, past its end, off its corner
    )
    assert np.isinf(distance_to_segments(np.zeros((1, 2)), _segments([], []))).all()


def test_unknown_key_is_named():
    doc = _doc()
    doc['boxes'][0]['colour'] = 'red'
    with pytest.raises(SceneError, match=r'boxes\[0\]\.colour: unknown key'):
        parse_scene(doc, 's.yaml')


def test_negative_radius_is_named():
    doc = _doc()
    doc['circles'][0]['radius'] = -0.1
    with pytest.raises(
        SceneError, match=r'circles\[0\]\.radius: expected a number > 0.0, found -0.1'
    ):
        parse_scene(doc, 's.yaml')


@pytest.mark.parametrize('edit, message', [
    ({'colour': 'white'}, r'ceiling\.colour: unknown key'),
    ({'height': 0.1}, r'ceiling\.height: expected a number in \[0\.5, 20\.0\], found 0\.1'),
    ({'lights': [{'center': [0, 0], 'size': [0.6, -1]}]},
     r'ceiling\.lights\[0\]\.size: expected positive sizes'),
    ({'ducts': [{'points': [[0, 0], [1, 0]], 'radius': 0.2, 'height': 9.0}]},
     r'ceiling\.ducts\[0\]\.height: expected a number in \[0\.2, 4\.7\], found 9\.0'),
    ({'ducts': [{'points': [[0, 0]], 'radius': 0.2}]},
     r'ceiling\.ducts\[0\]\.points: expected a list of at least 2'),
    ({'material': 'cheese'}, r"ceiling\.material: unknown material 'cheese'"),
])
def test_a_bad_ceiling_key_is_named_with_what_was_expected(edit, message):
    doc = _doc('office')
    doc['ceiling'] = {**doc['ceiling'], **edit}
    with pytest.raises(SceneError, match=message):
        parse_scene(doc, 's.yaml')


def test_the_office_ceiling_loads_with_its_lights_and_ducts_above_the_tiles_the_hall_bare():
    ceiling = load_scene(SCENES / 'office.yaml').ceiling
    assert (ceiling.height, ceiling.material, ceiling.grid) == (2.7, 'ceiling_board', 0.6)
    assert len(ceiling.lights) == 9 and len(ceiling.ducts) == 2
    assert all(ceiling.duct_height(d) > ceiling.height for d in ceiling.ducts)
    assert load_scene(SCENES / 'hall.yaml').ceiling.material == 'concrete'  # a bare slab


def test_unknown_material_is_named():
    doc = _doc()
    doc['walls'][1]['material'] = 'cheese'
    with pytest.raises(SceneError, match=r"walls\[1\]\.material: unknown material 'cheese'"):
        parse_scene(doc, 's.yaml')


def test_trajectory_through_a_wall_is_rejected(tmp_path):
    doc = _doc()
    doc['trajectory']['waypoints'] = [[0, 0], [5, 0], [5, 3]]  # crosses the wall at y = 1.2
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(SceneError, match=r'bad.yaml: trajectory passes through walls\[1\]'):
        simulate(load_scene(path), tmp_path / 'out', duration=1.0, loops=1)


def test_radar_config_that_does_not_parse_is_named(tmp_path):
    (tmp_path / 'broken.mmwave.json').write_text('{"mmWaveDevices": []}')
    doc = _doc()
    doc['radar_config'] = 'broken.mmwave.json'
    path = tmp_path / 's.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(SceneError, match=r'radar_config: .*broken.mmwave.json.*mmWaveDevices'):
        plan(load_scene(path))


def test_missing_required_key_is_named():
    doc = _doc()
    del doc['trajectory']
    with pytest.raises(SceneError, match='trajectory: required key is missing'):
        parse_scene(doc, 's.yaml')


def _headings(path) -> np.ndarray:
    """Heading of the path every 0.1 m [rad] (unwrapped)."""
    xy, _ = path.at(np.arange(0.0, path.length, 0.1))
    d = np.diff(xy, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def _oblique_walls(scene, path, reach=4.0) -> list[str]:
    """Walls with a segment 20-70 deg to a straight part of the path within ``reach`` [m]."""
    xy, _ = path.at(np.arange(0.0, path.length, 0.1))
    heading = _headings(path)
    straight = np.abs(np.convolve(np.gradient(heading), np.ones(11), 'same')) < np.radians(1.0)
    found = []
    for k, wall in enumerate(scene.walls):
        for p, q in zip(wall.points[:-1], wall.points[1:]):
            one = _segments([p], [q])
            near = (distance_to_segments(xy[:-1], one) < reach) & straight
            angle = np.degrees(np.arctan2(q[1] - p[1], q[0] - p[0]) - heading[near])
            angle = np.abs((angle + 90.0) % 180.0 - 90.0)  # 0-90 deg between two lines
            if np.any((angle > 20.0) & (angle < 70.0)):
                found.append(f'walls[{k}]')
    return found


def _rooms_behind(scene, path) -> int:
    """Count of rays from the path through a drywall or glass wall that meet another surface."""
    segments = scene_segments(replace(scene, effects=replace(scene.effects, studs=False)))
    xy, _ = path.at(np.arange(0.0, path.length, 0.5))
    ang = np.radians(np.arange(0.0, 360.0, 5.0))
    ends = (xy[:, None] + 10.0 * np.stack([np.cos(ang), np.sin(ang)], 1)[None]).reshape(-1, 2)
    t, hit = crossings(np.repeat(xy, len(ang), axis=0), ends, segments)
    t = np.where(hit, t, np.inf)
    first = np.argmin(t, axis=1)
    seen = np.isfinite(t[np.arange(len(t)), first])
    passes = seen & segments.is_wall[first] & np.isin(
        np.array(list(MATERIALS))[segments.material[first]], ['drywall', 'glass']
    )
    label = np.array(segments.label)
    behind = np.where(label[None, :] == label[first][:, None], np.inf, t).min(axis=1)
    return int(np.sum(passes & np.isfinite(behind)))


@pytest.mark.parametrize('name', EXAMPLES)
def test_each_example_scene_holds_what_real_rooms_do(name):
    scene = load_scene(SCENES / f'{name}.yaml')
    path = plan(scene).path
    assert scene.ceiling is not None and scene.ceiling.lights
    assert _oblique_walls(scene, path), f'{name}: no wall oblique to the path'
    assert _rooms_behind(scene, path) > 100, f'{name}: nothing behind its partitions'
    assert np.degrees(np.ptp(_headings(path))) > 25.0, f'{name}: the path never turns'


def test_the_simple_scenes_run_their_walls_along_the_path_with_nothing_behind():
    for name in ('corridor', 'hall', 'square'):
        scene = load_scene(SIMPLE / f'{name}.yaml')
        assert not _oblique_walls(scene, plan(scene).path), name
    scene = load_scene(SIMPLE / 'corridor.yaml')
    assert _rooms_behind(scene, plan(scene).path) == 0


def _gt(name):
    scene = load_scene(SCENES / f'{name}.yaml')
    p = plan(scene)
    t = np.arange(p.t0, p.t_end, 0.2)
    world = body_poses(p.path, p.arc_length(t))
    return scene, build_ground_truth(world, scene_segments(scene), 720, scene.lidar.range), world


def _value(grid, world0, x, y):
    """
    Probability of the cell holding world point (x, y).

    (ground truth is in the odometry frame).
    """
    from rpm_ros.poses.se3 import apply, invert

    p = apply(invert(world0), np.array([x, y, 0.0]))
    r, c = grid.cell_of(p[:2])
    return grid.probability[r, c]


def test_corridor_ground_truth_matches_its_geometry():
    scene, grid, world = _gt('simple/corridor')
    for x in (2.0, 8.0, 14.0):
        assert _value(grid, world[0], x, 1.25) > 0.6  # wall cells (y = 1.2 lies on a cell edge)
        assert _value(grid, world[0], x, -1.25) > 0.6
        assert _value(grid, world[0], x, 0.4) < 0.3  # corridor interior
        assert np.isnan(_value(grid, world[0], x, 2.5))  # behind the walls
        assert np.isnan(_value(grid, world[0], x, -2.5))


def test_square_ground_truth_keeps_the_central_block_unknown():
    scene, grid, world = _gt('simple/square')
    assert np.isnan(_value(grid, world[0], 6.0, 5.0))  # inside the block: never seen
    assert _value(grid, world[0], 6.0, -0.5) < 0.3  # the loop corridor
    assert _value(grid, world[0], 6.0, 1.05) > 0.6  # the block's wall


def test_hall_ground_truth_sees_the_furniture():
    scene, grid, world = _gt('simple/hall')
    assert (
        _value(grid, world[0], 7.0, -1.3 + 0.35) > 0.6
        or _value(grid, world[0], 7.0, -1.3 + 0.25) > 0.6
    )
    assert _value(grid, world[0], 7.0, 1.0) < 0.3


def test_ground_truth_scans_are_placed_where_the_odometry_puts_them():
    """
    The paper's LiDAR ground truth shares the odometry's error: each scan at the odometry's pose.

    The simple corridor's walls at y = +-1.2 m: with every pose estimated 0.35 m to the left (+y)
    the walls come out 0.35 m to the left; with a heading 2 deg off at the start pose, the wall
    8 m ahead comes out 8 m x tan(2 deg) = 0.28 m to the left (to a cell, 0.1 m).
    """
    from rpm_ros.poses.se3 import invert, rot_z, transform

    scene, grid, world = _gt('simple/corridor')
    rel = invert(world[0])[None] @ world
    segments = scene_segments(scene)
    shifted = build_ground_truth(
        world, segments, 720, scene.lidar.range,
        odometry_poses=transform(np.eye(3), np.array([0.0, 0.35, 0.0])) @ rel,
    )
    turned = build_ground_truth(
        world, segments, 720, scene.lidar.range,
        odometry_poses=transform(rot_z(np.radians(2.0)), np.zeros(3)) @ rel,
    )

    def wall_y(g, x, y0):  # mean y of the occupied cells within 0.5 m of y0, 0.5 m about x [m]
        pts = g.occupied_points()  # odometry frame; the corridor runs along its x
        near = (np.abs(pts[:, 0] - x) <= 0.5) & (np.abs(pts[:, 1] - y0) <= 0.5)
        return float(pts[near, 1].mean())

    for x in (2.0, 8.0):
        for y0 in (1.25, -1.25):
            got = wall_y(shifted, x, y0 + 0.35) - wall_y(grid, x, y0)
            assert got == pytest.approx(0.35, abs=0.1)
    left = wall_y(turned, 8.0, 1.25 + 0.28) - wall_y(grid, 8.0, 1.25)
    assert left == pytest.approx(8.0 * np.tan(np.radians(2.0)), abs=0.1)
    assert wall_y(turned, 2.0, 1.25) - wall_y(grid, 2.0, 1.25) < 0.1  # near the start: little


def test_simulating_into_a_folder_that_holds_a_run_is_refused_before_any_work(tmp_path):
    from rpm_ros.errors import ConfigError

    scene = load_scene(SIMPLE / 'corridor.yaml')
    out = simulate(scene, tmp_path / 'run', duration=0.3, loops=1, radars=['radar0'])
    before = {p: p.stat().st_mtime_ns for p in out.rglob('*') if p.is_file()}
    left = r'params.yaml, odometry.csv, gt, run, simulated.json, radar0'
    with pytest.raises(ConfigError, match=rf'run already holds a run \({left}\)'):
        simulate(scene, out, duration=0.3, loops=1, radars=['radar0'])
    assert {p: p.stat().st_mtime_ns for p in out.rglob('*') if p.is_file()} == before


def test_a_second_demo_removes_only_what_the_first_one_wrote(tmp_path):
    from rpm_ros.cli.demo import clear_previous, OUTPUTS

    out = tmp_path / 'demo'
    (out / 'sim' / 'gt').mkdir(parents=True)
    (out / 'ros_map').mkdir()
    (out / 'ros_map' / 'map.yaml').write_text('stale')
    (out / 'report.json').write_text('{}')
    (out / 'notes.txt').write_text("the user's")
    removed = clear_previous(out)
    assert sorted(p.name for p in removed) == ['report.json', 'ros_map', 'sim']
    assert sorted(p.name for p in out.iterdir()) == ['notes.txt']
    assert set(OUTPUTS) >= {'sim', 'ros_map', 'offline', 'report.json'}


def test_a_simulated_bag_carries_the_parameter_file_the_readme_passes_to_run(corridor_run):
    from rpm_ros.io.params import load_params

    beside = load_params(corridor_run / 'sim' / 'params.yaml')
    inside = load_params(corridor_run / 'sim' / 'run' / 'params.yaml')  # BAG/params.yaml
    for a, b in zip(beside.radars, inside.radars, strict=True):
        assert a.name == b.name and b.capture.resolve() == a.capture.resolve()
        assert b.capture.resolve().is_dir()
        np.testing.assert_array_equal(a.body_T_radar, b.body_T_radar)
    assert inside.config == beside.config
