"""The detector: features, input blocks and presets, the cascade, training, evaluation, model files."""

from propwatch.models.cascade import Cascade, Predictions
from propwatch.models.features import FeatureConfig
from propwatch.models.modelfile import load_model, save_model
from propwatch.models.presets import PRESETS, Design

__all__ = ["PRESETS", "Cascade", "Design", "FeatureConfig", "Predictions", "load_model", "save_model"]
