"""Scenarios: validated frozen dataclasses, TOML load/dump, and the shipped presets."""

from apfcheck.scenario import io, model
from apfcheck.scenario.io import *  # noqa: F403
from apfcheck.scenario.model import *  # noqa: F403

__all__ = [*io.__all__, *model.__all__]
