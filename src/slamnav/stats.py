"""χ² quantiles for gates and consistency bands (layer 0).

``scipy.special.chdtri`` instead of ``scipy.stats.chi2``: the same numbers, while
importing scipy.stats costs ~0.9 s in every new worker process of a sweep.
"""

from __future__ import annotations

import numpy as np
from scipy.special import chdtri


def chi2_ppf(prob, dof):
    """Quantile of χ²(dof): the x with P(X ≤ x) = ``prob``.

    Parameters
    ----------
    prob : float or ndarray
        Probability in (0, 1).
    dof : int or ndarray
        Degrees of freedom, > 0.

    Returns
    -------
    float or ndarray

    Examples
    --------
    >>> round(chi2_ppf(0.99, 2), 4)
    9.2103
    """
    out = chdtri(np.asarray(dof, float), 1.0 - np.asarray(prob, float))
    return float(out) if np.ndim(out) == 0 else out
