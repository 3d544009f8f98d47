"""Large objects: the typed model every stage shares and the procedural families."""

from collabot.objects.families import FAMILIES, Family, family_ranges, sample_family
from collabot.objects.model import BoxPart, ObjectModel
from collabot.objects.parts import CylinderPart
from collabot.objects.table import sample_table

__all__ = [
    "FAMILIES",
    "BoxPart",
    "CylinderPart",
    "Family",
    "ObjectModel",
    "family_ranges",
    "sample_family",
    "sample_table",
]
