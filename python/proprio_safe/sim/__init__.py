"""MuJoCo simulation: Go1 model, scenes (terrain as data), simulator adapter, ground truth."""

from .go1_model import TOTAL_MASS_URDF as TOTAL_MASS_URDF
from .go1_model import build_model as build_model
from .go1_model import go1_spec as go1_spec
from .go1_model import pose_q as pose_q
from .go1sim import Go1Sim as Go1Sim
from .sensors import SENSOR_PRESETS as SENSOR_PRESETS
from .sensors import SensorConfig as SensorConfig
from .sensors import sensor_preset as sensor_preset
from .stand import run_stand as run_stand
from .truth import GroundTruth as GroundTruth
