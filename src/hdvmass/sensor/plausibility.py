"""Guards on the virtual sensor's ``reliable`` flag: an estimate the method calls good but physics does not.

Each estimator has its own notion of reliable (the RLS's covariance, the
supervisor's flag, the learned network's excited windows). None of them sees
that its input was wrong: a dead or kN m torque channel drives the RLS to its
100 t clip with the supervisor still saying "excitation is good", and a
network trained on 6.8-10.8 t answers ~10.8 t for a 12 t truck, confidently.
These rules are the last word before a number is called reliable, shared by
the batch and the streaming paths so both agree sample by sample:

* the mass must be one the vehicle can have: within
  ``VEHICLE_MARGIN`` of its unladen..maximum mass (an overload a little above
  the legal maximum stays possible);
* the supervised RLS's std must be at most ``SUPERVISED_MAX_REL_STD`` of the
  mass (the supervisor judges the excitation, not the RLS's own spread);
* a learned network's estimate must lie inside its training range by more
  than ``NETWORK_EDGE_MARGIN``: at the edge its output cannot tell the edge
  from anything beyond it.

Not among them: a check of a network's inputs against the spread of its
training inputs. With the few training windows of a small profile that
spread is narrow, and such a rule refused every window of logs drawn over
the very ranges the network was trained on; gross input errors are the
log check's (:mod:`hdvmass.sensor.log_check`), in physical units.
"""

from __future__ import annotations

import numpy as np

from hdvmass.physics.vehicle import VehicleParams

__all__ = ["NETWORK_EDGE_MARGIN", "SUPERVISED_MAX_REL_STD", "VEHICLE_MARGIN", "implausible_mass_note",
           "inside_network_range", "vehicle_mass_plausible", "vehicle_mass_range"]

VEHICLE_MARGIN = 0.10
SUPERVISED_MAX_REL_STD = 0.10
NETWORK_EDGE_MARGIN = 0.01


def vehicle_mass_range(vehicle: VehicleParams) -> tuple[float, float]:
    """(lo, hi) kg: the vehicle's unladen..maximum mass widened by VEHICLE_MARGIN."""
    return (1.0 - VEHICLE_MARGIN) * vehicle.body.mass_unladen_kg, (1.0 + VEHICLE_MARGIN) * vehicle.body.mass_max_kg


def vehicle_mass_plausible(mass_kg: np.ndarray | float, vehicle: VehicleParams) -> np.ndarray:
    """mass within vehicle_mass_range(vehicle)."""
    lo, hi = vehicle_mass_range(vehicle)
    m = np.asarray(mass_kg, dtype=float)
    return (m >= lo) & (m <= hi)


def implausible_mass_note(mass_kg: float, vehicle: VehicleParams) -> str:
    """The user-facing reason an estimate outside vehicle_mass_range is not reliable."""
    lo, hi = vehicle_mass_range(vehicle)
    return (f"{mass_kg:.0f} kg lies outside the masses vehicle '{vehicle.name}' can have ({lo:.0f}..{hi:.0f} kg): "
            "not reliable; check the torque channel (dead, or in another unit) and the vehicle")


def inside_network_range(mass_kg: np.ndarray | float, lo_kg: float, hi_kg: float) -> np.ndarray:
    """mass inside [lo, hi] of a network's training labels, NETWORK_EDGE_MARGIN away from both ends."""
    m = np.asarray(mass_kg, dtype=float)
    return (m > lo_kg * (1.0 + NETWORK_EDGE_MARGIN)) & (m < hi_kg * (1.0 - NETWORK_EDGE_MARGIN))
