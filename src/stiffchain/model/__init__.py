"""The chain and what it is made of: links, joints, kinematics, shape names, reach and model files."""

from __future__ import annotations

from stiffchain.model.chain import TIP_CONDITIONS, Chain, TipCondition, as_scalar, as_vector
from stiffchain.model.files import ModelFile, bundled_models, load_model
from stiffchain.model.kinematics import joint_positions, tip_position, unloaded_tip

__all__ = [
    "TIP_CONDITIONS",
    "Chain",
    "ModelFile",
    "TipCondition",
    "as_scalar",
    "as_vector",
    "bundled_models",
    "joint_positions",
    "load_model",
    "tip_position",
    "unloaded_tip",
]
