"""Batched physics of the TransBoat (no gymnasium import here).

The paper model: :func:`step` (checked, fast) and the numpy reference in :mod:`.fossen`;
parameters in :mod:`.params`; allocation, propulsion map, thrusters and the scissor mechanism in
their own modules; opt-in effects beyond the paper (quadratic drag, the hull, the sea state and
its loads, current, roll/pitch, sensors) each in its own module, composed by :mod:`.plant`. The
fast kernels live in :mod:`.kernels` (numba is imported only when a kernel is first used).
"""

from .allocation import allocate, allocation_matrix, body_forces
from .api import step, step_plant
from .attitude import (
    AttitudeParams,
    attitude_step,
    natural_frequency,
    restoring_stiffness,
    roll_pitch_inertia,
    thrust_heel,
)
from .current import Current, current_velocity
from .drag import QuadraticDrag
from .fossen import (
    coriolis,
    damping,
    kinetic_energy,
    mass_matrix,
    nu_dot,
    qdot,
    rotation,
    step_reference,
)
from .hull import HULL, Hull
from .identified import (
    IdentifiedBoat,
    IdentifiedPlant,
    load_identified_plant,
    load_realistic_drag,
)
from .mechanism import (
    DEFAULT_EXPANSION_RATE_M_S,
    EXPANSION_RANGE_M,
    ScissorMechanism,
    boat_length,
)
from .mechanism import rate_limit as expansion_rate_limit
from .params import HYDRO_NAMES, PAPER_PARAMS, Hydro, TransBoatParams, load_params
from .plant import Measurement, PlantConfig, PlantState, plant_reset, plant_step
from .propulsion import (
    NEUTRAL_COMMAND,
    NEUTRAL_PULSE_US,
    PWM_PERIOD_US,
    US_PER_COMMAND,
    PropulsionMap,
    command_to_force,
    command_to_pulse_us,
    force_limits,
    force_to_command,
    force_to_pulse_us,
    pulse_us_to_command,
    pulse_us_to_duty,
    pulse_us_to_force,
)
from .sensors import MocapSensor, SensorState, sensor_measure, sensor_reset
from .stability import (
    RK4_REAL_LIMIT,
    NonFiniteStateError,
    StabilityLimit,
    check_stable_dt,
    stability_limit,
    terminal_speeds,
)
from .thrusters import (
    DEFAULT_THRUST_TIME_CONSTANT_S,
    ThrustCalibration,
    ThrusterDynamics,
    ThrusterLimits,
    first_order_lag,
)
from .wave_loads import WaveLoads, mean_drift, oscillating_loads, wave_forces, wave_loads
from .waves import (
    CALM,
    POOL_TURBULENT,
    JonswapSea,
    RegularWave,
    WaveField,
    realise,
    wave_elevation,
    wavenumber,
)

__all__ = [
    "CALM",
    "DEFAULT_EXPANSION_RATE_M_S",
    "DEFAULT_THRUST_TIME_CONSTANT_S",
    "EXPANSION_RANGE_M",
    "HULL",
    "HYDRO_NAMES",
    "NEUTRAL_COMMAND",
    "NEUTRAL_PULSE_US",
    "PAPER_PARAMS",
    "POOL_TURBULENT",
    "PWM_PERIOD_US",
    "RK4_REAL_LIMIT",
    "US_PER_COMMAND",
    "AttitudeParams",
    "Current",
    "Hull",
    "Hydro",
    "IdentifiedBoat",
    "IdentifiedPlant",
    "JonswapSea",
    "Measurement",
    "MocapSensor",
    "NonFiniteStateError",
    "PlantConfig",
    "PlantState",
    "PropulsionMap",
    "QuadraticDrag",
    "RegularWave",
    "ScissorMechanism",
    "SensorState",
    "StabilityLimit",
    "ThrustCalibration",
    "ThrusterDynamics",
    "ThrusterLimits",
    "TransBoatParams",
    "WaveField",
    "WaveLoads",
    "allocate",
    "allocation_matrix",
    "attitude_step",
    "boat_length",
    "body_forces",
    "check_stable_dt",
    "command_to_force",
    "command_to_pulse_us",
    "coriolis",
    "current_velocity",
    "damping",
    "expansion_rate_limit",
    "first_order_lag",
    "force_limits",
    "force_to_command",
    "force_to_pulse_us",
    "kinetic_energy",
    "load_identified_plant",
    "load_params",
    "load_realistic_drag",
    "mass_matrix",
    "mean_drift",
    "natural_frequency",
    "nu_dot",
    "oscillating_loads",
    "plant_reset",
    "plant_step",
    "pulse_us_to_command",
    "pulse_us_to_duty",
    "pulse_us_to_force",
    "qdot",
    "realise",
    "restoring_stiffness",
    "roll_pitch_inertia",
    "rotation",
    "sensor_measure",
    "sensor_reset",
    "stability_limit",
    "step",
    "step_plant",
    "step_reference",
    "terminal_speeds",
    "thrust_heel",
    "wave_elevation",
    "wave_forces",
    "wave_loads",
    "wavenumber",
]
