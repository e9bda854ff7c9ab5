"""Drawing Gaussians."""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Ellipse


def draw_ellipses(ax, means: np.ndarray, covariances: np.ndarray, n_std: float = 2.0, **style) -> None:
    """Draw the ``n_std`` contour of each 2-D Gaussian ``means (K, 2)``, ``covariances (K, 2, 2)``."""
    style = {"alpha": 0.3, **style}
    for mean, cov in zip(means, covariances, strict=True):
        values, vectors = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(vectors[1, -1], vectors[0, -1]))
        width, height = 2.0 * n_std * np.sqrt(np.maximum(values[::-1], 0.0))
        ax.add_patch(Ellipse(mean, width, height, angle=angle, **style))
