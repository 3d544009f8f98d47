"""Large objects: the typed model every stage shares and the procedural families."""

from collabot.objects.model import BoxPart, ObjectModel
from collabot.objects.table import sample_table

__all__ = ["BoxPart", "ObjectModel", "sample_table"]
