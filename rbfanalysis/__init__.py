"""rbfanalysis: the RBF neural compensator of Rossomando, Soria and Carelli (2011), derived,
audited, analysed and simulated.

Use as ``import rbfanalysis as rbf``; every public name is re-exported here one by one.
"""

from . import symbolic
from .paper import AuditEntry, AuditResult, audit, audit_table_markdown, audit_table_text
from .params import (
    PAPER_GAINS,
    PIONEER_2DX,
    PIONEER_2DX_NO_COMPUTER,
    PIONEER_3DX,
    PIONEER_3DX_LASER,
    ROBOT_PRESETS,
    Gains,
    RobotParams,
    eta_from_eq46,
    omega_from_theta,
)

__version__ = "0.1.0"

__all__ = [
    "symbolic",
    "AuditEntry",
    "AuditResult",
    "audit",
    "audit_table_markdown",
    "audit_table_text",
    "PAPER_GAINS",
    "PIONEER_2DX",
    "PIONEER_2DX_NO_COMPUTER",
    "PIONEER_3DX",
    "PIONEER_3DX_LASER",
    "ROBOT_PRESETS",
    "Gains",
    "RobotParams",
    "eta_from_eq46",
    "omega_from_theta",
]
