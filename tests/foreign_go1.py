"""The foreign Go1 model of the tests: a thin import of the package's menagerie-style soft-foot
model (:mod:`proprio_safe.sim.foreign_model`)."""

from proprio_safe.sim.foreign_model import menagerie_like_mjcf as menagerie_like_mjcf
from proprio_safe.sim.foreign_model import write_menagerie_like_mjcf as write_menagerie_like_mjcf
