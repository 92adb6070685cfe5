"""Progress bars on stderr, shown by default only when stderr is a terminal.

The closed-loop simulation, the Monte Carlo of the threshold policies and the sweeps each show
one; a run whose stderr is a file or a pipe (a test, a batch job, a worker) shows none unless it
is asked to.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["progress_bar"]


def progress_bar(total: int, show: bool | None, unit: str, desc: str, **options: Any):
    """A ``tqdm`` bar of ``total`` steps, disabled where it is not to be shown.

    Parameters
    ----------
    total : int
        Number of updates the bar expects.
    show : bool or None
        Whether to show it; ``None`` shows it when stderr is a terminal.
    unit : str
        What an update counts (``"step"``, ``"pt"``).
    desc : str
        The bar's label.
    **options
        Further ``tqdm`` options (``leave``, ``mininterval``, ...).

    Returns
    -------
    tqdm.tqdm
        The bar (a disabled bar still accepts ``update`` and ``close``).
    """
    from tqdm import tqdm

    if show is None:
        show = sys.stderr.isatty()
    return tqdm(total=total, disable=not show, unit=unit, desc=desc, **options)
