"""The character: anthropometric tables, joints, and the generated MuJoCo model."""

from pushrecovery.body.character import Character, make_character
from pushrecovery.body.model import BodyConfig, PhysicsConfig, build_model, build_spec, model_xml

__all__ = ["BodyConfig", "Character", "PhysicsConfig", "build_model", "build_spec", "make_character", "model_xml"]
