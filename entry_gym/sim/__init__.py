"""Pure physics of the deboost-plus-entry simulator (SI units, numba kernels).

Public API::

    from entry_gym.sim import us76, deboost_impulsive, EntryState, simulate_entry, simulate_mission
"""

from entry_gym.sim.aero import AeroTable
from entry_gym.sim.atmosphere import us76
from entry_gym.sim.mission import (
    Dispersion,
    EntryState,
    Integrator,
    MissionSpec,
    SimulationError,
    Vehicle,
    fly_to_interface,
    simulate_entry,
    simulate_mission,
)
from entry_gym.sim.propulsion import deboost_impulsive
from entry_gym.sim.trajectory import Trajectory

__all__ = [
    "AeroTable",
    "Dispersion",
    "EntryState",
    "Integrator",
    "MissionSpec",
    "SimulationError",
    "Trajectory",
    "Vehicle",
    "deboost_impulsive",
    "fly_to_interface",
    "simulate_entry",
    "simulate_mission",
    "us76",
]
