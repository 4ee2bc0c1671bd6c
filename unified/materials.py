"""Materials of the material point phase (constraints/material_point.py): what a user passes
to Scene.add_mpm_block. Host-side only: each checks its numbers and packs them into one row
of the phase's material table, which the MPM kernels read by the particle's material index.

Row layout (ROW floats): kind, shear modulus G [Pa], bulk modulus K [Pa] (NeoHookean: the
Lame lambda), yield stress tau_y [Pa], consistency eta [Pa s^n], power n.
"""
import numpy as np

from .checks import positive

NEO_HOOKEAN, HERSCHEL_BULKLEY = 0, 1
ROW = 6


class Material:
    """A material model of the MPM phase."""

    kind = None

    def row(self):
        raise NotImplementedError

    def wave_speed(self, density):
        """[m/s] the fastest elastic wave in it: the explicit step must not outrun it."""
        raise NotImplementedError


class NeoHookean(Material):
    """Compressible Neo-Hookean solid (an elastic jelly), Kirchhoff stress
    tau = mu (F F^T - I) + lambda ln(J) I (Bonet & Wood, "Nonlinear Continuum Mechanics",
    eq. 5.29), from Young's modulus E [Pa] and Poisson's ratio nu."""

    kind = NEO_HOOKEAN

    def __init__(self, youngs_modulus=1e5, poisson_ratio=0.3):
        self.youngs_modulus = positive(youngs_modulus, "youngs_modulus")
        nu = positive(poisson_ratio, "poisson_ratio", allow_zero=True)
        if nu >= 0.5:
            raise ValueError(f"poisson_ratio={poisson_ratio!r}: must be in [0, 0.5)")
        self.poisson_ratio = nu
        E = self.youngs_modulus
        self.mu = E / (2 * (1 + nu))
        self.lam = E * nu / ((1 + nu) * (1 - 2 * nu))

    def row(self):
        return [self.kind, self.mu, self.lam, 0.0, 0.0, 1.0]

    def wave_speed(self, density):
        return float(np.sqrt((self.lam + 2 * self.mu) / density))

    def __repr__(self):
        return f"NeoHookean(youngs_modulus={self.youngs_modulus:g}, " \
               f"poisson_ratio={self.poisson_ratio:g})"


class HerschelBulkley(Material):
    """Elasto-viscoplastic Herschel-Bulkley material (foam, cream, paste, paint; Yue et al.
    2015, "Continuum foam"): elastic with shear modulus `shear` and bulk modulus `bulk` [Pa]
    below the yield stress `yield_stress` [Pa]; above it the shear stress flows as
    tau = tau_y + consistency * rate^power (consistency [Pa s^power]). yield_stress = 0 and
    power = 1 is a Newtonian liquid of viscosity `consistency` (a Maxwell fluid, whose
    relaxation time consistency / shear should be short against the flow's)."""

    kind = HERSCHEL_BULKLEY

    def __init__(self, yield_stress=50.0, consistency=10.0, power=1.0, bulk=2e4, shear=2e3):
        self.yield_stress = positive(yield_stress, "yield_stress", allow_zero=True)
        self.consistency = positive(consistency, "consistency")
        self.power = positive(power, "power")
        if not 0.1 <= self.power <= 2.0:
            raise ValueError(f"power={power!r}: expected a flow index in [0.1, 2]")
        self.bulk = positive(bulk, "bulk")
        self.shear = positive(shear, "shear")

    def row(self):
        return [self.kind, self.shear, self.bulk, self.yield_stress, self.consistency,
                self.power]

    def wave_speed(self, density):
        return float(np.sqrt((self.bulk + 4.0 * self.shear / 3.0) / density))

    def __repr__(self):
        return f"HerschelBulkley(yield_stress={self.yield_stress:g}, consistency=" \
               f"{self.consistency:g}, power={self.power:g}, bulk={self.bulk:g}, " \
               f"shear={self.shear:g})"


def check_material(material):
    if not isinstance(material, Material):
        raise ValueError(f"material={material!r}: expected unified.NeoHookean(...) or "
                         f"unified.HerschelBulkley(...)")
    return material
