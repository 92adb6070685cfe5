"""Text forms shared by the results' ``format()`` methods."""

from __future__ import annotations

import numpy as np

__all__ = ["format_matrix"]


def format_matrix(M: np.ndarray, indent: str = "    ") -> str:
    """Rows of ``M`` as text, 8 significant digits."""
    return "\n".join(indent + "  ".join(f"{v: .8g}" for v in row) for row in np.atleast_2d(M))
