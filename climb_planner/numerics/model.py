"""The paper's aircraft climb model (Botelho, section 3).

State ``u = (u1, u2, u3, u4) = (h, gamma, V, x)``: altitude h [ft], flight-path
angle gamma [rad], speed V [ft/s], horizontal position x [ft]; time in s.

    h'     = V sin(gamma)
    gamma' = (T sin(e3) + L) / (m_f V) - g cos(gamma) / V
    V'     = (T cos(e3) - D) / m_f - g sin(gamma)
    x'     = V cos(gamma)

with rho = rho0 exp(-h / B9), L = rho V^2 C_L S_f / 2, D = rho V^2 C_D S_f / 2 and
thrust T = D + m_f g sin(gamma). C_L and C_D are the paper's quadratic
polynomials in the angle of attack ``a`` in degrees.
"""

from dataclasses import dataclass, fields
import math

import numpy as np

from . import rules
from .._jit import kernel

#: The states, in the paper's order u1..u4, and their units.
STATE_NAMES = ('h', 'gamma', 'V', 'x')
STATE_UNITS = ('ft', 'rad', 'ft/s', 'ft')


@dataclass(frozen=True)
class AircraftParameters:
    """Constants of the climb model; the defaults are the paper's values.

    Units are the paper's British units. ``mass`` is the paper's
    ``m_f = 120,000 (2.2)`` used directly as the mass in the equations of
    motion. The paper also lists ``R_e = 2.09e7 ft``; its equations do not use
    it, so neither does this model.
    """

    mass: float = 120000.0 * 2.2                  # m_f
    wing_area: float = 260.0 * 3.2 ** 2           # S_f [ft^2]
    angle_of_attack: float = 12.0                 # a [deg], as in C_L, C_D
    thrust_angle: float = 0.19                    # e3 [rad]
    gravity: float = 32.0                         # g [ft/s^2]
    sea_level_density: float = 0.00239            # rho0 [slug/ft^3]
    density_scale_height: float = 26600.0         # B9 [ft]
    lift_a2: float = -0.0005225                   # C_L = lift_a2 a^2
    lift_a1: float = 0.003506                     # ... + lift_a1 a
    lift_a0: float = 0.1577 * 4.5                 # ... + lift_a0
    drag_a2: float = 0.0001432                    # C_D = drag_a2 a^2
    drag_a1: float = 0.0058                       # ... + drag_a1 a
    drag_a0: float = 0.2204 * 1.8                 # ... + drag_a0

    #: The constants that must be > 0; every one must be a finite real number.
    POSITIVE = ('mass', 'wing_area', 'gravity', 'sea_level_density', 'density_scale_height')

    def __post_init__(self):
        for field in fields(self):
            # Stored as a float whatever real number came (numpy scalars too).
            object.__setattr__(self, field.name, self.check(field.name, getattr(self, field.name)))
        object.__setattr__(self, '_kernel_constants', self._pack())

    @classmethod
    def check(cls, name, value):
        """Return ``value`` of constant ``name`` as a float if it obeys its rule, else raise."""
        return (rules.positive if name in cls.POSITIVE else rules.real)(name, value)

    @property
    def lift_coefficient(self):
        """C_L at the angle of attack (dimensionless)."""
        a = self.angle_of_attack
        return self.lift_a2 * a ** 2 + self.lift_a1 * a + self.lift_a0

    @property
    def drag_coefficient(self):
        """C_D at the angle of attack (dimensionless)."""
        a = self.angle_of_attack
        return self.drag_a2 * a ** 2 + self.drag_a1 * a + self.drag_a0

    def as_dict(self):
        """Return the constants as a plain ``{name: value}`` dict."""
        return {field.name: getattr(self, field.name) for field in fields(self)}

    def kernel_constants(self):
        """Return what the compiled model needs, packed into a float64 array (not to be written).

        Packed once, when the parameters are made (a solve reads it every time).

        Returns
        -------
        ndarray, shape (6,)
            ``[rho0 S C_D / (2 m), rho0 S C_L / (2 m), 1 / B9, g, sin e3, cos e3]``.
        """
        return self._kernel_constants

    def _pack(self):
        half_rho_s_over_m = 0.5 * self.sea_level_density * self.wing_area / self.mass
        return np.array([half_rho_s_over_m * self.drag_coefficient,
                         half_rho_s_over_m * self.lift_coefficient,
                         1.0 / self.density_scale_height,
                         self.gravity,
                         math.sin(self.thrust_angle),
                         math.cos(self.thrust_angle)])


PAPER_AIRCRAFT = AircraftParameters()


def checked_aircraft(aircraft):
    """Return ``aircraft`` (None: ``PAPER_AIRCRAFT``); ValueError if it is not one."""
    if aircraft is None:
        return PAPER_AIRCRAFT
    if not isinstance(aircraft, AircraftParameters):
        raise ValueError(f'aircraft must be an AircraftParameters, got {type(aircraft).__name__}')
    return aircraft


#: What each constant is, with its unit (for parameter descriptions and --help).
AIRCRAFT_DESCRIPTIONS = {
    'mass': 'm_f, mass as the paper uses it in the equations of motion (> 0)',
    'wing_area': 'S_f [ft^2] (> 0)',
    'angle_of_attack': 'a [deg], the argument of the C_L and C_D polynomials',
    'thrust_angle': 'e3 [rad], angle of the thrust to the velocity',
    'gravity': 'g [ft/s^2] (> 0)',
    'sea_level_density': 'rho0 [slug/ft^3] (> 0)',
    'density_scale_height': 'B9 [ft] in rho = rho0 exp(-h / B9) (> 0)',
    'lift_a2': 'C_L coefficient of a^2 [1/deg^2]',
    'lift_a1': 'C_L coefficient of a [1/deg]',
    'lift_a0': 'C_L constant term',
    'drag_a2': 'C_D coefficient of a^2 [1/deg^2]',
    'drag_a1': 'C_D coefficient of a [1/deg]',
    'drag_a0': 'C_D constant term',
}


@kernel
def rhs_and_jacobian(h, gamma, V, constants):
    """Return f(u) and df/du at one state.

    Parameters
    ----------
    h, gamma, V : float
        Altitude [ft], flight-path angle [rad], speed [ft/s] (f does not
        depend on x).
    constants : ndarray, shape (6,)
        ``AircraftParameters.kernel_constants()``.

    Returns
    -------
    (tuple, tuple)
        ``f = (h', gamma', V', x')`` and ``jac``, the rows of df/du over the
        columns h, gamma, V: ``jac[k][j] = d f_k / d u_j``; the x column is
        zero. Tuples: LLVM inlines this kernel into each compiled caller,
        which keeps them in registers (one that uses only f does not compute
        the Jacobian). An ordinary kernel, not IR-inlined: numba compiles it
        once, not again inside each of the eight kernels that call it.
    """
    drag_k, lift_k, inv_b9, g, sin_e3, cos_e3 = (
        constants[0], constants[1], constants[2], constants[3], constants[4], constants[5])
    sin_g = math.sin(gamma)
    cos_g = math.cos(gamma)
    inv_v = 1.0 / V
    rho_v2 = math.exp(-h * inv_b9) * V * V
    drag = drag_k * rho_v2          # D / m_f
    lift = lift_k * rho_v2          # L / m_f
    thrust = drag + g * sin_g       # T / m_f
    f2 = (thrust * sin_e3 + lift) * inv_v - g * cos_g * inv_v
    f = (V * sin_g, f2, thrust * cos_e3 - drag - g * sin_g, V * cos_g)

    # d/dh and d/dV of D and L (both are proportional to exp(-h/B9) V^2).
    drag_h = -drag * inv_b9
    lift_h = -lift * inv_b9
    drag_v = 2.0 * drag * inv_v
    lift_v = 2.0 * lift * inv_v
    jac = ((0.0, V * cos_g, sin_g),
           ((drag_h * sin_e3 + lift_h) * inv_v, g * (cos_g * sin_e3 + sin_g) * inv_v,
            (drag_v * sin_e3 + lift_v - f2) * inv_v),
           (drag_h * (cos_e3 - 1.0), g * cos_g * (cos_e3 - 1.0), drag_v * (cos_e3 - 1.0)),
           (0.0, -V * sin_g, cos_g))
    return f, jac
