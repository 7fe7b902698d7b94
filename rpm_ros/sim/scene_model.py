"""
What a scene describes (docs/simulator.md): its surfaces, ceiling, path, radars and effects.

Frozen dataclasses in metres and degrees, world frame z up; :mod:`rpm_ros.sim.scene` reads them
from a scene file and checks every key.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rpm_ros.errors import SceneError


@dataclass(frozen=True)
class Wall:
    points: np.ndarray  # (k, 2) [m]
    material: str = 'drywall'
    thickness: float | None = None  # one sheet [m]; None: the material's (rpm_ros.sim.materials)
    sheets: int | None = None  # sheets in the wall; None: the material's (a stud partition: 2)
    studs: float | None = None  # metal stud spacing inside the wall [m]; None: 0.4 for drywall


@dataclass(frozen=True)
class Box:
    center: np.ndarray  # (2,) [m]
    size: np.ndarray  # (2,) length along yaw, width [m]
    yaw_deg: float = 0.0
    material: str = 'wood'


@dataclass(frozen=True)
class Circle:
    center: np.ndarray
    radius: float
    material: str = 'metal'


@dataclass(frozen=True)
class Light:
    center: np.ndarray  # (2,) [m]
    size: np.ndarray  # (2,) along x, along y [m]


@dataclass(frozen=True)
class Duct:
    points: np.ndarray  # (k, 2) its axis [m]
    radius: float  # [m]
    height: float | None = None  # its axis above the floor [m]; None: just below the ceiling;
    # above the ceiling's height: above the tiles, seen through them


@dataclass(frozen=True)
class Ceiling:
    height: float = 2.7  # above the floor [m]
    material: str = 'ceiling_board'  # its tiles
    grid: float = 0.6  # metal T-bar grid spacing [m] (0: none)
    lights: tuple[Light, ...] = ()  # metal light fittings set in the grid
    ducts: tuple[Duct, ...] = ()  # metal ducts below it

    def duct_height(self, duct: Duct) -> float:
        """Return the height of ``duct``'s axis above the floor [m]."""
        return self.height - duct.radius if duct.height is None else duct.height


@dataclass(frozen=True)
class Trajectory:
    waypoints: np.ndarray  # (k, 2) [m]
    speed: float = 1.0  # [m/s]
    start_time: float = 1.7e9  # [s]
    turn_radius: float = 0.6  # [m] largest fillet at a corner (Ackermann-like turns)


@dataclass(frozen=True)
class RadarMount:
    name: str
    xyz: np.ndarray  # radar position in the body frame [m]
    rpy_deg: np.ndarray  # radar orientation in the body frame [deg]


@dataclass(frozen=True)
class Odometry:
    rate: float = 10.0  # [Hz]
    # a FAST-LIO-class odometry's drift, under the median of an indoor LiDAR-inertial odometry
    # benchmark (docs/simulator.md, odometry.drift)
    drift_xy_per_m: float = 0.005  # position error per metre travelled [m/m]
    drift_yaw_deg_per_m: float = 0.07  # heading error per metre travelled [deg/m]
    jitter_xy: float = 0.0  # white position noise of each odometry pose, per axis [m] (std)
    jitter_yaw_deg: float = 0.0  # white heading noise of each odometry pose [deg] (std)


@dataclass(frozen=True)
class Lidar:
    range: float = 10.0  # noqa: A003 [m] (the scene format's key)
    rate: float = 10.0  # [Hz]
    beams: int = 1440  # per 360 deg scan


@dataclass(frozen=True)
class Effects:
    """
    Switchable effects that make simulated radar data look like real indoor data.

    Defaults are on at moderate levels: thermal noise at the cascade's link budget
    (:mod:`rpm_ros.sim.link_budget`: a metal wall 3 m away as far above it as on the board),
    first-order multipath off the walls, floor clutter seen at grazing
    angles, and small clutter objects. Saturation, channel mismatch and
    timing error are off by default because they need calibration or
    configuration on the mapper's side to be undone.

    Materials (``fresnel``) reflect as their measured permittivity and roughness say, and walls
    pass what their sheets let through (``transmission``); ``preset: clean`` turns both off
    (the ad-hoc material table and opaque walls) unless the file sets them.
    """

    noise_std: float = 20.0  # thermal noise per I and Q [ADC counts] (sim/link_budget.py)
    signal_scale: float = 4.0e4  # ADC counts of a unit-reflectivity patch at 1 m x 1 m
    multipath: bool = True  # first-order ghosts off walls
    multipath_gain: float = 0.35  # amplitude of a bounce relative to the direct return [1]
    floor_clutter: float = 1.5  # floor scatterers per square metre (0: off)
    floor_height: float = -0.45  # floor below the radar [m]
    floor_strength: float = 0.15  # floor scatterer reflectivity [1]
    clutter_objects: float = 0.08  # small objects (legs, cables) per square metre (0: off)
    saturation: float | None = None  # ADC clip level [counts]; None: int16 limits only
    channel_mismatch: bool = False  # per-channel gain/phase/delay error (writes calib.mat)
    # what a calibrated cascade keeps (docs/simulator.md): channel phase and gain drift over
    # temperature within +-3 deg and +-1 dB (TI E2E 654592), as the std of a uniform spread
    residue_aoa_deg: float = 0.0  # angle-of-arrival bias left after calibration [deg]
    residue_chip_phase_deg: float = 1.7  # std of a phase step per chip left after it [deg]
    residue_phase_deg: float = 1.7  # std of each channel's phase left after it [deg]
    residue_gain_db: float = 0.58  # std of each channel's gain left after it [dB]
    # radar clock minus odometry clock [s]: software-stamped sensors synchronised by estimating
    # their offset keep up to 10 ms (SNAIL-Radar's calibration notes); half of that
    timing_offset: float = 0.005
    timing_jitter: float = 0.0  # std of per-frame stamp error [s]
    preset: str = 'realistic'  # realistic | clean: the defaults of the switches below
    fresnel: bool = True  # reflection from ITU-R P.2040 permittivity, Fresnel and roughness
    transmission: bool = True  # walls pass power (slab transmission); off: opaque
    polarisation: str = 'te'  # te (vertical E on vertical walls) | tm
    roughness_scale: float = 1.0  # every material's rms roughness times this [1] (to sweep)
    solid_mirrors: bool = True  # boxes and circles mirror bright returns too (walls always do)
    studs: bool = True  # metal studs inside drywall walls, seen through one sheet
    ceiling: bool = True  # the scene's ceiling, its T-bar grid, lights and ducts (if it has one)
    faint_paths: bool = False  # also synthesise paths that stay far below the noise (below)
    face_ghost: bool = True  # radar-wall-radar ghost: a wall's return mirrored by the radar's face
    face_reflectivity: float = 0.5  # amplitude reflection of the radar's face [1] (a choice)
    face_width: float = 0.2  # width of that face in the scan plane [m] (the board's)
    vertical_extent: bool = True  # surfaces stand floor to ceiling: returns sum their column


@dataclass(frozen=True)
class Scene:
    name: str
    seed: int
    walls: tuple[Wall, ...]
    boxes: tuple[Box, ...]
    circles: tuple[Circle, ...]
    trajectory: Trajectory
    radars: tuple[RadarMount, ...]
    radar_config: str = 'default'
    odometry: Odometry = field(default_factory=Odometry)
    lidar: Lidar = field(default_factory=Lidar)
    effects: Effects = field(default_factory=Effects)
    source: str = '<memory>'
    ceiling: Ceiling | None = None

    def radar(self, name: str) -> RadarMount:
        """Return the radar called ``name``."""
        for r in self.radars:
            if r.name == name:
                return r
        raise SceneError(
            f'{self.source}: no radar named {name!r}; the scene has '
            f'{[r.name for r in self.radars]}'
        )


PRESETS = {
    'realistic': {},
    'clean': {
        'fresnel': False, 'transmission': False, 'solid_mirrors': False, 'studs': False,
        'face_ghost': False, 'ceiling': False, 'faint_paths': True, 'residue_chip_phase_deg': 0.0,
        'residue_phase_deg': 0.0, 'residue_gain_db': 0.0, 'timing_offset': 0.0, 'noise_std': 6.0,
        'vertical_extent': False,
    },
}
