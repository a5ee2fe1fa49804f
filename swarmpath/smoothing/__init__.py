"""Path smoothing: interchangeable random shortcuts (Hobza 2015, section 4.2)."""

from swarmpath.smoothing.shortcut import ShortcutResult, shortcut

__all__ = ["ShortcutResult", "shortcut"]
