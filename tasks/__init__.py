"""Task families (MJX scenes behind a Brax env API) and their registry."""

from tasks.registry import FAMILIES, make

__all__ = ["FAMILIES", "make"]
