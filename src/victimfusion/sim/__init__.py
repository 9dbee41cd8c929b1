"""The victim simulator (thesis 5.6): scenarios, the simulated world and the simulation.

from victimfusion.sim import load_scenario, simulate
result = simulate(load_scenario("moving-robot"), seed=1)
result.messages      # the FeatureBatch stream (features.jsonl lines)
result.ground_truth  # objects, false features, per-feature labels
"""

from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario, scenario_from_mapping
from .simulator import SimResult, make_caster, simulate
from .world import RobotPath, build_grid, rasterise_walls

__all__ = [
    "BUILTIN_SCENARIOS",
    "RobotPath",
    "Scenario",
    "SimResult",
    "build_grid",
    "load_scenario",
    "make_caster",
    "rasterise_walls",
    "scenario_from_mapping",
    "simulate",
]
