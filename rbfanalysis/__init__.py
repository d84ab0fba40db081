"""rbfanalysis: the RBF neural compensator of Rossomando, Soria and Carelli (2011), derived,
audited, analysed and simulated.

Use as ``import rbfanalysis as rbf``; every public name is re-exported here one by one.
"""

from . import symbolic
from .paper import AuditEntry, AuditResult, audit, audit_table_markdown, audit_table_text
from .controllers import (
    CONTROLLER_KINDS,
    UPDATE_SIGNS,
    ControllerStack,
    InverseDynamicsController,
    KinematicController,
    RBFCompensator,
    init_rbf,
)
from .disturbances import Disturbances, Noise, Payload, Slip, payload_theta
from .experiment import (
    LAP,
    PAPER_DISTURBANCES,
    PAPER_DURATION,
    PAPER_T_ON,
    ReproduceResult,
    paper_scenario,
    reproduce,
)
from .plant import FIDELITIES, Friction, Plant, continuous_rhs, euler_step, rk4_step
from .plots import (
    paper_figures,
    plot_distance_error,
    plot_positions,
    plot_speeds,
    plot_trajectory,
    save_figure,
)
from .simulate import (
    STATE_BOUND,
    BatchSummary,
    DivergenceError,
    Scenario,
    SimulationResult,
    load_scenario,
    scenario_from_dict,
    simulate,
    simulate_batch,
)
from .trajectories import TRAJECTORY_KINDS, Trajectory, circle, figure_eight, line, setpoint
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
    "CONTROLLER_KINDS",
    "UPDATE_SIGNS",
    "ControllerStack",
    "InverseDynamicsController",
    "KinematicController",
    "RBFCompensator",
    "init_rbf",
    "Disturbances",
    "Noise",
    "Payload",
    "Slip",
    "payload_theta",
    "LAP",
    "PAPER_DISTURBANCES",
    "PAPER_DURATION",
    "PAPER_T_ON",
    "ReproduceResult",
    "paper_scenario",
    "reproduce",
    "FIDELITIES",
    "Friction",
    "Plant",
    "continuous_rhs",
    "euler_step",
    "rk4_step",
    "paper_figures",
    "plot_distance_error",
    "plot_positions",
    "plot_speeds",
    "plot_trajectory",
    "save_figure",
    "STATE_BOUND",
    "BatchSummary",
    "DivergenceError",
    "Scenario",
    "SimulationResult",
    "load_scenario",
    "scenario_from_dict",
    "simulate",
    "simulate_batch",
    "TRAJECTORY_KINDS",
    "Trajectory",
    "circle",
    "figure_eight",
    "line",
    "setpoint",
]
