"""Principal component analysis of joint phase angles (the original's Tables 4.6-4.8).

On the correlation matrix R of J variables observed at N instants (the phase angles of the
nine sagittal joints over one trial): eigenvalues lambda_1 >= ... >= lambda_J of R (they
sum to J, the trace of R), each with the difference to the next, its proportion lambda_k / J
and the cumulative proportion, and the unit eigenvectors (columns ``Prin1`` ...), each
signed so that its components sum to a non-negative number (an eigenvector's sign is
arbitrary; this makes runs comparable). As the original notes, when all responses have the
same shape up to scale one component carries all the variance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import InputError


@dataclass(frozen=True)
class PcaResult:
    """``variables`` names; ``correlation`` (J, J); ``eigenvalues`` (J,) descending;
    ``eigenvectors`` (J, J), column k the k-th component (unit, orthogonal)."""

    variables: tuple[str, ...]
    correlation: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray

    @property
    def proportion(self) -> np.ndarray:
        return self.eigenvalues / self.eigenvalues.sum()

    @property
    def cumulative(self) -> np.ndarray:
        return np.cumsum(self.proportion)

    def correlation_table(self) -> pd.DataFrame:
        """Table 4.6's form."""
        return pd.DataFrame(self.correlation, index=list(self.variables), columns=list(self.variables))

    def eigenvalue_table(self) -> pd.DataFrame:
        """Table 4.7's form: Eigenvalue, Difference (to the next), Proportion, Cumulative."""
        lam = self.eigenvalues
        return pd.DataFrame({"component": np.arange(1, len(lam) + 1), "eigenvalue": lam,
                             "difference": np.append(lam[:-1] - lam[1:], 0.0), "proportion": self.proportion,
                             "cumulative": self.cumulative})

    def eigenvector_table(self) -> pd.DataFrame:
        """Table 4.8's form: a row per variable, a column per component (Prin1 ...)."""
        return pd.DataFrame(self.eigenvectors, index=list(self.variables),
                            columns=[f"Prin{k + 1}" for k in range(len(self.variables))])


def pca(data, variables) -> PcaResult:
    """PCA of ``data`` (N observations, J variables) on its correlation matrix."""
    x = np.asarray(data, float)
    names = tuple(variables)
    if x.ndim != 2 or x.shape[1] != len(names) or x.shape[0] < 3:
        raise InputError("pca data", f"shape {x.shape}", f"(N >= 3, {len(names)}) for {len(names)} variables")
    sd = x.std(axis=0)
    flat = [n for n, s in zip(names, sd) if not s > 1e-12 * max(1.0, np.abs(x).max())]
    if flat:
        raise InputError("pca data", f"{', '.join(flat)} constant (no correlation defined)", "variables that vary")
    z = (x - x.mean(axis=0)) / sd
    r = (z.T @ z) / len(x)
    np.fill_diagonal(r, 1.0)
    lam, vec = np.linalg.eigh(r)
    order = np.argsort(lam)[::-1]
    lam, vec = np.clip(lam[order], 0.0, None), vec[:, order]
    vec = vec * np.where(vec.sum(axis=0) < 0, -1.0, 1.0)
    return PcaResult(names, r, lam, vec)
