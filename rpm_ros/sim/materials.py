"""
Radar properties of the scene materials at the chirp's frequency, from measured data.

A material is its complex relative permittivity, from ITU-R P.2040-3 Table 3 (``eps' = a f^b``,
``sigma = c f^d`` [S/m], f in GHz; ``eps'' = 17.98 sigma / f``, the recommendation's eq. 9b),
and the rms height of its surface [mm]. From these:

- :func:`fresnel`: the reflection coefficient of a half-space (ITU-R P.2040-3 section 2.3) for TE
  (E perpendicular to the plane of incidence; vertical E against vertical walls) or TM.
- :func:`ament_factor`: the coherent (specular) share of the reflected field of a rough surface,
  ``exp(-2 (k sigma_h cos theta)^2)`` (Ament 1953; Beckmann and Spizzichino 1963).
- :func:`lambertian_backscatter`: the incoherent remainder, ``sqrt(1 - rho^2)`` of the reflected
  field, scattered with Degli-Esposti's Lambertian pattern (IEEE TAP 55(1), 2007), which is
  ``cos theta`` in amplitude back towards a monostatic radar.
- :func:`roughened`: the table with every rms height scaled, to sweep what no measurement fixes.
- :func:`slab_transmission`: the field passing through a wall sheet of a given thickness
  (ITU-R P.2040-3 section 2.4, one layer, multiple reflections included).

Metal is a perfect conductor: reflection 1, transmission 0. Brick's coefficients are given for
1-40 GHz only and are extrapolated here. :data:`LEGACY` is the ``clean`` preset's ad-hoc table
(amplitude reflectivity and a specular lobe, no measured source).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from rpm_ros.radar.profile import SPEED_OF_LIGHT


@dataclass(frozen=True)
class Material:
    """
    A building material: ITU-R P.2040-3 coefficients, surface roughness and wall build.

    ``a``, ``b``, ``c``, ``d``: eps' = a f^b, sigma = c f^d [S/m] (f in GHz); ``roughness_mm``:
    rms surface height [mm]; ``thickness_m``: one sheet of a wall made of it [m]; ``sheets``:
    sheets in such a wall (a stud partition has two, with air between); ``conductor``: metal.
    """

    a: float
    b: float
    c: float
    d: float
    roughness_mm: float
    thickness_m: float
    sheets: int = 1
    conductor: bool = False

    def permittivity(self, freq_hz: float) -> complex:
        """Return the complex relative permittivity eps' - j eps'' at ``freq_hz`` [Hz]."""
        f = freq_hz / 1e9
        sigma = self.c * f**self.d
        return complex(self.a * f**self.b, -17.98 * sigma / f)


def fresnel(
    material: Material, cos_theta: np.ndarray, freq_hz: float, polarisation: str = 'te'
) -> np.ndarray:
    """
    Return the complex reflection coefficient of a half-space of ``material``.

    ``cos_theta``: cosine of the incidence angle from the normal; ``polarisation``: 'te' or 'tm'.
    """
    cos_t = np.clip(np.abs(np.asarray(cos_theta, dtype=np.float64)), 0.0, 1.0)
    if material.conductor:
        return np.full(cos_t.shape, -1.0 + 0j)
    eps = material.permittivity(freq_hz)
    root = np.sqrt(eps - (1.0 - cos_t**2) + 0j)
    if polarisation == 'te':
        return (cos_t - root) / (cos_t + root)
    if polarisation == 'tm':
        return (eps * cos_t - root) / (eps * cos_t + root)
    raise ValueError(f"polarisation must be 'te' or 'tm', found {polarisation!r}")


def horizontal_polarisation(polarisation: str) -> str:
    """
    Return the polarisation a horizontal surface sees when the walls see ``polarisation``.

    The plane of incidence on a floor, ceiling or duct holds the vertical: the board's field,
    across the plane of incidence on a wall (TE), lies in it there (TM), and the other way round.
    """
    if polarisation not in ('te', 'tm'):
        raise ValueError(f"polarisation must be 'te' or 'tm', found {polarisation!r}")
    return 'tm' if polarisation == 'te' else 'te'


def ament_factor(roughness_mm: float, cos_theta: np.ndarray, freq_hz: float) -> np.ndarray:
    """Return the coherent share of a rough surface's reflected field, exp(-2 (k s cos)^2) [1]."""
    k = 2.0 * np.pi * freq_hz / SPEED_OF_LIGHT
    g = k * roughness_mm * 1e-3 * np.abs(np.asarray(cos_theta, dtype=np.float64))
    return np.exp(-2.0 * g**2)


def lambertian_backscatter(cos_theta: np.ndarray, patch_m: float, freq_hz: float) -> np.ndarray:
    """
    Return the diffuse backscatter amplitude of a patch per unit scattered field [1].

    A patch ``patch_m`` long scatters its diffuse power with the Lambertian pattern (amplitude
    ``cos theta`` back to the radar); the peak is set so that this power over the half plane
    equals what the patch's specular lobe (:func:`specular_lobe`) carries, so one field splits
    between the two without gain: D0^2 pi / 2 = lambda / (2 patch).
    """
    wavelength = SPEED_OF_LIGHT / freq_hz
    d0 = np.sqrt(wavelength / (np.pi * patch_m))
    return d0 * np.clip(np.abs(np.asarray(cos_theta, dtype=np.float64)), 0.0, 1.0)


def specular_lobe(cos_theta: np.ndarray, patch_m: float, freq_hz: float) -> np.ndarray:
    """
    Return the monostatic pattern of a flat patch ``patch_m`` long, sinc(k l sin theta) [1].

    1 at normal incidence; first null where sin theta = lambda / (2 l).
    """
    k = 2.0 * np.pi * freq_hz / SPEED_OF_LIGHT
    cos_t = np.clip(np.abs(np.asarray(cos_theta, dtype=np.float64)), 0.0, 1.0)
    return np.abs(np.sinc(k * patch_m * np.sqrt(1.0 - cos_t**2) / np.pi))


def piece_lobe(cos_theta: np.ndarray, patch_m: float, freq_hz: float) -> np.ndarray:
    """
    Return a flat piece's signed monostatic pattern, ``sinc(k l sin theta)`` [1].

    The integral of ``exp(-2 j k x sin theta)`` over the piece ``patch_m`` long, over its
    length: contiguous pieces, each at its own path phase, sum to the physical optics of the
    whole surface (its specular lobe, its edges), so the sign of each sidelobe matters.
    """
    k = 2.0 * np.pi * freq_hz / SPEED_OF_LIGHT
    cos_t = np.clip(np.abs(np.asarray(cos_theta, dtype=np.float64)), 0.0, 1.0)
    return np.sinc(k * patch_m * np.sqrt(1.0 - cos_t**2) / np.pi)


def backscatter(
    material: Material,
    cos_theta: np.ndarray,
    freq_hz: float,
    patch_m: np.ndarray | float,
    polarisation: str,
    coherent_scale: np.ndarray | float,
    diffuse_scale: np.ndarray | float,
    diffuse_phasor: np.ndarray,
) -> np.ndarray:
    """
    Return a surface piece's complex field back to the radar per unit incident field [1].

    ``Gamma(theta) rho lobe(theta) c + |Gamma| sqrt(1 - rho^2) D(theta) d s``: the coherent part
    with the reflection's own phase and the piece's signed lobe (:func:`piece_lobe`), at the
    piece's path phase, so that a surface's pieces add into its physical optics; the diffuse part
    Lambertian, times ``diffuse_phasor`` s (its speckle: a random amplitude and phase per piece,
    so that it decorrelates with the view angle as a rough surface's does). ``coherent_scale`` c
    and ``diffuse_scale`` d [1]: what the piece's column adds to each part (rpm_ros.sim.height;
    1 for the piece alone).
    """
    gamma = fresnel(material, cos_theta, freq_hz, polarisation)
    rho = ament_factor(material.roughness_mm, cos_theta, freq_hz)
    diffuse = np.sqrt(np.maximum(1.0 - rho**2, 0.0))
    return gamma * rho * piece_lobe(cos_theta, patch_m, freq_hz) * coherent_scale + (
        np.abs(gamma) * diffuse * lambertian_backscatter(cos_theta, patch_m, freq_hz)
        * diffuse_scale * diffuse_phasor
    )


def slab_transmission(
    material: Material,
    cos_theta: np.ndarray,
    freq_hz: float,
    thickness_m: float | None = None,
    polarisation: str = 'te',
) -> np.ndarray:
    """
    Return |T| of one sheet ``thickness_m`` thick (default: the material's) [1].

    ITU-R P.2040-3 eqs. 37-38: ``T = (1 - G^2) e^{-jq} / (1 - G^2 e^{-2jq})`` with
    ``q = 2 pi d / lambda sqrt(eps - sin^2 theta)`` and G the half-space coefficient.
    """
    cos_t = np.clip(np.abs(np.asarray(cos_theta, dtype=np.float64)), 1e-6, 1.0)
    if material.conductor:
        return np.zeros(cos_t.shape)
    d = material.thickness_m if thickness_m is None else thickness_m
    eps = material.permittivity(freq_hz)
    g = fresnel(material, cos_t, freq_hz, polarisation)
    q = 2.0 * np.pi * freq_hz / SPEED_OF_LIGHT * d * np.sqrt(eps - (1.0 - cos_t**2) + 0j)
    return np.abs((1.0 - g**2) * np.exp(-1j * q) / (1.0 - g**2 * np.exp(-2j * q)))


def wall_transmission(
    material: Material, cos_theta: np.ndarray, freq_hz: float, polarisation: str = 'te'
) -> np.ndarray:
    """Return the one-way |T| of a wall of ``material``: its sheets' in turn [1]."""
    return slab_transmission(material, cos_theta, freq_hz, None, polarisation) ** material.sheets


def bulk_loss_db_per_m(material: Material, freq_hz: float) -> float:
    """
    Return the plane-wave attenuation inside ``material`` [dB/m] (ITU-R P.2040-3 section 2.2).

    ``8.686 alpha`` with ``alpha = (2 pi f / c) sqrt(eps' / 2 (sqrt(1 + (eps''/eps')^2) - 1))``.
    """
    eps = material.permittivity(freq_hz)
    ratio = -eps.imag / eps.real
    alpha = (
        2.0 * np.pi * freq_hz / SPEED_OF_LIGHT
        * np.sqrt(eps.real / 2.0 * (np.sqrt(1.0 + ratio**2) - 1.0))
    )
    return 8.686 * alpha


# ITU-R P.2040-3 Table 3 (a, b, c, d); roughness: rms height [mm], within the ranges measured on
# indoor finishes (docs/simulator.md, Materials); thickness: one sheet [m].
MATERIALS = {
    'drywall': Material(2.73, 0.0, 0.0085, 0.9395, 0.05, 0.0125, sheets=2),
    'concrete': Material(5.24, 0.0, 0.0462, 0.7822, 0.5, 0.15),
    'glass': Material(6.31, 0.0, 0.0036, 1.3394, 0.005, 0.006),
    'metal': Material(1.0, 0.0, 1e7, 0.0, 0.02, 0.002, conductor=True),
    'wood': Material(1.99, 0.0, 0.0047, 1.0718, 0.1, 0.04),
    'brick': Material(3.91, 0.0, 0.0238, 0.16, 1.0, 0.1),
    'ceiling_board': Material(1.48, 0.0, 0.0011, 1.075, 0.5, 0.015),
    'chipboard': Material(2.58, 0.0, 0.0217, 0.78, 0.1, 0.018),
}


@lru_cache(maxsize=8)
def roughened(scale: float) -> tuple[Material, ...]:
    """
    Return :data:`MATERIALS`' values in order, each rms roughness times ``scale`` [1].

    1 gives the table as it stands; 0 makes every surface a mirror (no diffuse part).
    """
    if scale < 0.0:
        raise ValueError(f'roughness scale: expected >= 0, found {scale}')
    return tuple(replace(m, roughness_mm=m.roughness_mm * scale) for m in MATERIALS.values())


@dataclass(frozen=True)
class LegacyMaterial:
    """
    The ``clean`` preset's material: an ad-hoc amplitude reflectivity and specular lobe.

    ``reflectivity`` [1]; ``specular``: share of the return in the lobe about the normal;
    ``lobe_deg``: that lobe's width [deg].
    """

    reflectivity: float
    specular: float
    lobe_deg: float

    def gain(self, cos_incidence: np.ndarray) -> np.ndarray:
        """Return the amplitude gain for the cosine of the incidence angle (1 = normal) [1]."""
        cos_incidence = np.clip(np.abs(cos_incidence), 0.0, 1.0)
        angle = np.degrees(np.arccos(cos_incidence))
        lobe = np.exp(-0.5 * (angle / self.lobe_deg) ** 2)
        diffuse = cos_incidence  # Lambert-like amplitude falloff
        return self.reflectivity * (
            self.specular * 3.0 * lobe + (1.0 - self.specular) * diffuse
        )


LEGACY = {
    'drywall': LegacyMaterial(0.35, 0.6, 12.0),
    'concrete': LegacyMaterial(0.6, 0.35, 18.0),
    'glass': LegacyMaterial(0.3, 0.9, 6.0),
    'metal': LegacyMaterial(1.0, 0.8, 8.0),
    'wood': LegacyMaterial(0.4, 0.25, 25.0),
    'brick': LegacyMaterial(0.5, 0.3, 20.0),
    'ceiling_board': LegacyMaterial(0.2, 0.3, 20.0),
    'chipboard': LegacyMaterial(0.35, 0.3, 20.0),
}
