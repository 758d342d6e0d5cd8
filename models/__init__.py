"""Plants (ship models), published parameter sets and identification.

Every plant is defined once, symbolically, in CasADi (:mod:`models.base`); the simulation step,
the NMPC prediction model, identification residuals and linearisation Jacobians all derive
from that one definition.
"""
from models.actuators import ActuatorLimits
from models.base import Observation, SymbolicPlant
from models.nomoto import NomotoParams, NomotoPlant, PAPER_NOMOTO, PAPER_NOMOTO_RAD_READING
from models.abkowitz import AbkowitzPlant
from models.esso_osaka import EssoOsakaCoefficients, ESSO_OSAKA, froude_scaled_particulars

__all__ = [
    "ActuatorLimits", "Observation", "SymbolicPlant", "NomotoParams", "NomotoPlant",
    "PAPER_NOMOTO", "PAPER_NOMOTO_RAD_READING", "AbkowitzPlant", "EssoOsakaCoefficients",
    "ESSO_OSAKA", "froude_scaled_particulars",
]
