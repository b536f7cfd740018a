"""The equation-level check: each analytic model's equations of motion against MuJoCo's own,
state by state, with the differing term named.

A system describes its models and their state maps (:mod:`.spec`); the core projects
MuJoCo's joint-space equations onto each model's admissible motions (:mod:`.probe`), splits
the residual into terms at structured states (:mod:`.structured`), judges and names them
(:mod:`.attribution`, :mod:`.kinematics`) and returns records (:mod:`.records`).
"""
from .check import ALONG, SEED, STATES, check_equations
from .records import EquationRecord, EquationReport, EquationTerm
from .spec import (RELATIVE_TOLERANCE, EquationModel, EquationSpec, ExpectedDefect, ExpectedTerm,
                   Sample, TwinMap, evenly, uniform)

__all__ = ["ALONG", "SEED", "STATES", "check_equations", "EquationRecord", "EquationReport",
           "EquationTerm", "RELATIVE_TOLERANCE", "EquationModel", "EquationSpec",
           "ExpectedDefect", "ExpectedTerm", "Sample", "TwinMap", "evenly", "uniform"]
