"""Stochastic transition models and failure classifiers behind one interface."""

from beliefjax.models.analytic import EnvTransitionModel, EnvValidityModel
from beliefjax.models.base import BeliefModel, TransitionModel, ValidityModel

__all__ = ["BeliefModel", "EnvTransitionModel", "EnvValidityModel", "TransitionModel", "ValidityModel"]
