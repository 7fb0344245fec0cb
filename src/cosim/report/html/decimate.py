"""Min/max envelope decimation of a time series for display: no peak is lost.

The samples are cut into ``buckets`` runs of equal count; from each run the sample of its smallest and the
sample of its largest value are kept, in time order, with the first and last sample. The line through them
touches every extreme of the full series (each bucket's min and max are exact samples), so the plotted
range equals the data's range; only the path between extremes inside a bucket is simplified. NaN samples
are skipped when choosing (a bucket of NaN keeps one NaN: a gap in the line).
"""

from __future__ import annotations

import numpy as np


def envelope_indices(y: np.ndarray, buckets: int) -> np.ndarray:
    """Sorted indices of the samples kept: all when ``len(y) <= 2 * buckets``, else each bucket's argmin and
    argmax with the first and last sample."""
    n = len(y)
    if n <= 2 * buckets:
        return np.arange(n)
    k = -(-n // buckets)  # samples per bucket (the last bucket may be short: padded with its last sample)
    pad = np.concatenate([y, np.full(buckets * k - n, y[-1])]).reshape(buckets, k)
    low = np.where(np.isnan(pad), np.inf, pad).argmin(axis=1)
    high = np.where(np.isnan(pad), -np.inf, pad).argmax(axis=1)
    base = np.arange(buckets) * k
    idx = np.concatenate([[0, n - 1], base + low, base + high])
    return np.unique(np.minimum(idx, n - 1))


def envelope(t: np.ndarray, y: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """The kept (time, value) samples of :func:`envelope_indices`."""
    idx = envelope_indices(np.asarray(y, dtype=float), buckets)
    return np.asarray(t)[idx], np.asarray(y)[idx]
