"""A study's output folder as the figures and the report read it: its ``metrics.json``, objects and files."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from explauto_bimanual._io import load_json

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["StudyFolder"]


class StudyFolder:
    """The study folder ``out``: its path, its ``metrics.json`` (loaded) and its objects.

    Raises FileNotFoundError when ``out`` holds no ``metrics.json``, FileFormatError when it is damaged.
    """

    def __init__(self, out: str | os.PathLike) -> None:
        self.out = os.fspath(out)
        self.metrics: dict[str, Any] = load_json(self.path("metrics.json"), what="a study's metrics (metrics.json)")
        self.objects: list[str] = list(self.metrics.get("objects", []))

    def path(self, *parts: str) -> str:
        """The path of ``parts`` inside the folder."""
        return os.path.join(self.out, *parts)

    def exists(self, *parts: str) -> bool:
        """Whether the file ``parts`` of the folder exists."""
        return os.path.exists(self.path(*parts))

    def save(self, fig: Figure, name: str) -> str:
        """Save ``fig`` as ``figures/<name>`` (90 dpi); returns the path."""
        path = self.path("figures", name)
        fig.savefig(path, dpi=90)
        return path
