"""Rocket models behind one interface (:class:`.base.Model`): planar and spatial."""

from .base import Model, substeps_for
from .planar import PLANAR, PlanarModel
from .spatial import SPATIAL, SpatialModel

__all__ = ["Model", "substeps_for", "PLANAR", "PlanarModel", "SPATIAL", "SpatialModel"]
