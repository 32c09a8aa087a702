"""Progress bars: tqdm's, a notebook widget where ipywidgets is installed, else text.

Every long computation of the package (workspace sweeps, singularity searches, the DGM census,
calibration) takes its bar from here. Where Jupyter runs without ipywidgets, ``tqdm.auto``
warns (``TqdmWarning: IProgress not found``) on every import and falls back to a text bar:
the fallback is fine, so the warning is silenced here, once.

Start-up: ``tqdm.auto`` (which imports asyncio) loads with the first bar, not with the package.
"""

from __future__ import annotations

import warnings
from typing import Any

_BAR: Any = None


def tqdm(*args: Any, **kwargs: Any) -> Any:
    """``tqdm.auto.tqdm(*args, **kwargs)``: a progress bar (tqdm imported on the first call)."""
    global _BAR
    if _BAR is None:
        from tqdm import TqdmWarning

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TqdmWarning)
            from tqdm.auto import tqdm as bar
        _BAR = bar
    return _BAR(*args, **kwargs)


__all__ = ["tqdm"]
