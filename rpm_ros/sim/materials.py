"""
Radar properties of the scene materials.

``reflectivity``: amplitude reflectivity of a surface patch [1]; ``specular``:
share of the return in the lobe about the surface normal [0..1];
``lobe_deg``: width of that lobe [deg]. Rough surfaces (wood, concrete)
return at all angles; smooth ones (glass, metal, painted drywall) mostly near
normal incidence. Values are chosen so that metal dominates, glass is weak
off-normal, and drywall and concrete sit in between, as in indoor radar data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    reflectivity: float
    specular: float
    lobe_deg: float

    def gain(self, cos_incidence: np.ndarray) -> np.ndarray:
        """Amplitude gain for the cosine of the incidence angle (0 = grazing, 1 = normal) [1]."""
        cos_incidence = np.clip(np.abs(cos_incidence), 0.0, 1.0)
        angle = np.degrees(np.arccos(cos_incidence))
        lobe = np.exp(-0.5 * (angle / self.lobe_deg) ** 2)
        diffuse = cos_incidence  # Lambert-like amplitude falloff
        return self.reflectivity * (self.specular * 3.0 * lobe + (1.0 - self.specular) * diffuse)


MATERIALS = {
    'drywall': Material(0.35, 0.6, 12.0),
    'concrete': Material(0.6, 0.35, 18.0),
    'glass': Material(0.3, 0.9, 6.0),
    'metal': Material(1.0, 0.8, 8.0),
    'wood': Material(0.4, 0.25, 25.0),
}
