"""Physics of the ambex bearing-pedestal-AMB model (Xu, Zhou, Jin), free of any FMI.

The functions here are small and pure; each cites the equation of the paper it implements.
They are bundled into every ambex FMU, so the package name is project-unique.
"""
from .parameters import BearingGeometry, PlantParameters, AmbParameters, Defect, DefectKind
from .kinematics import cage_speed, ball_angles, fault_frequencies, FaultFrequencies
from .defects import dent_depth, dent_arc, clearance_increment
from .contact import contact_deformation, hertz_force, bearing_forces
from .amb import air_gaps, magnet_force, amb_forces
from .dynamics import derivatives, static_pedestal_deflection

__all__ = [
    "BearingGeometry", "PlantParameters", "AmbParameters", "Defect", "DefectKind",
    "cage_speed", "ball_angles", "fault_frequencies", "FaultFrequencies",
    "dent_depth", "dent_arc", "clearance_increment",
    "contact_deformation", "hertz_force", "bearing_forces",
    "air_gaps", "magnet_force", "amb_forces",
    "derivatives", "static_pedestal_deflection",
]
