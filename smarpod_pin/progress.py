"""Progress bars: tqdm's, a notebook widget where ipywidgets is installed, else text.

Every long computation of the package (workspace sweeps, singularity searches, the DGM census,
calibration) takes its bar from here. Where Jupyter runs without ipywidgets, ``tqdm.auto``
warns (``TqdmWarning: IProgress not found``) on every import and falls back to a text bar:
the fallback is fine, so the warning is silenced here, once.
"""

from __future__ import annotations

import warnings

from tqdm import TqdmWarning

with warnings.catch_warnings():
    warnings.simplefilter("ignore", TqdmWarning)
    from tqdm.auto import tqdm

__all__ = ["tqdm"]
