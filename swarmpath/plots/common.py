"""Matplotlib set-up shared by the figures."""

from __future__ import annotations

from pathlib import Path

from swarmpath.errors import SwarmpathError


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend, or a clear error."""
    try:
        import matplotlib
    except ImportError:
        raise SwarmpathError("figures need matplotlib: pip install 'swarmpath[plots]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path) -> Path:
    """Save a figure atomically (PNG) and close it."""
    import os
    import tempfile

    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        fig.clear()
        import matplotlib.pyplot as plt

        plt.close(fig)
    return path
