"""The synthetic robot recordings of the tests: :mod:`victimfusion.sim.recordings`.

They live in the package (``victimfusion demo`` writes one); the tests import them from here.
"""

from victimfusion.sim.recordings import *  # noqa: F403
from victimfusion.sim.recordings import _Messages, ros1_store  # noqa: F401
