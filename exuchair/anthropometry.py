"""Body segment data of the user's arm: the rigid link type and Winter's anthropometry.

Winter, D. A. (2009), *Biomechanics and Motor Control of Human Movement*, 4th ed., Table 4.1:
mass fraction, CoM location and radius of gyration per segment length; segment length per body
height. Both sides together (bilateral symmetry). No CasADi, no OpenSim.
"""

from __future__ import annotations

from dataclasses import dataclass

# Winter (2009) Table 4.1: (length / height, mass / body mass, CoM from proximal / length,
# radius of gyration about CoM / length).
WINTER_UPPER_ARM = (0.186, 0.028, 0.436, 0.322)
WINTER_FOREARM_HAND = (0.146, 0.022, 0.682, 0.468)  # elbow to ulnar styloid; CoM of forearm+hand
WINTER_HAND_LENGTH = 0.108  # wrist axis to knuckle II, / height
WINTER_HAND_COM = 0.506  # hand CoM from the wrist, / hand length (taken as the grip centre)


@dataclass(frozen=True)
class Segment:
    """A rigid link: mass [kg], length [m] joint to joint, com [m] from the proximal joint
    along the link, inertia [kg m^2] about the CoM (both sides together)."""

    mass: float
    length: float
    com: float
    inertia: float


def winter_upper_arm(height: float, mass: float) -> Segment:
    """Upper arm of both sides from Winter (2009) Table 4.1."""
    lf, mf, cf, rf = WINTER_UPPER_ARM
    length = lf * height
    m = 2.0 * mf * mass
    return Segment(mass=m, length=length, com=cf * length, inertia=m * (rf * length) ** 2)


def winter_forearm(height: float, mass: float) -> Segment:
    """Forearm + hand of both sides, elbow to grip centre, from Winter (2009) Table 4.1."""
    lf, mf, cf, rf = WINTER_FOREARM_HAND
    forearm = lf * height
    m = 2.0 * mf * mass
    length = forearm + WINTER_HAND_COM * WINTER_HAND_LENGTH * height
    return Segment(mass=m, length=length, com=cf * forearm, inertia=m * (rf * forearm) ** 2)
