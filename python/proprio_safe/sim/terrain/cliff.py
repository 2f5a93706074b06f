"""Cliff feature: a raised box plateau whose drop edges the scene declares."""

from __future__ import annotations

from .box import BoxFeature
from .feature import Common, Segment
from .fields import Fields
from .frame import PlanarFrame

# Side name -> the two footprint corners (indices into rectangle_uv order: back-right,
# front-right, front-left, back-left) that bound it.
SIDES = {"front": (1, 2), "left": (2, 3), "back": (3, 0), "right": (0, 1)}


class CliffFeature(BoxFeature):
    """A box plateau (keys as ``box``) plus ``drop_edges``: sides declared as cliff edges.

    ``drop_edges`` lists sides of the plateau in its own frame: ``front`` (+heading), ``back``,
    ``left`` (+90 deg from heading), ``right``. They become :attr:`Scene.cliff_edges` in the
    order given.
    """

    kind = "cliff"

    def __init__(
        self,
        common: Common,
        frame: PlanarFrame,
        length: float,
        width: float,
        top: float,
        base: float,
        drop_edges: list[str],
    ) -> None:
        super().__init__(common, frame, length, width, top, base)
        self.drop_edges = drop_edges

    @classmethod
    def parse(cls, fields: Fields, common: Common) -> CliffFeature:
        """Build from a validated ``[[feature]]`` table."""
        geometry = cls.read_geometry(fields)
        drop_edges = fields.str_list("drop_edges", list(SIDES))
        return cls(common, *geometry, drop_edges)

    def cliff_edges(self) -> list[Segment]:
        corners = self.footprint()
        return [(corners[SIDES[s][0]], corners[SIDES[s][1]]) for s in self.drop_edges]
