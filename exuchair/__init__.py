"""exuchair: predictive simulation and multibody validation of lever-propelled wheelchairs.

Data path: params -> kinematics -> ema -> dynamics -> (ocp) -> result -> exudyn replay.
Submodules are imported explicitly; importing the package pulls in neither CasADi nor OpenSim.
"""

__version__ = "0.1.0"
