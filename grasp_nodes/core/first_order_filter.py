"""First-order IIR filter y[k] = b0 x[k] - a1 y[k-1] over the rows of an array, bit-identical
to ``scipy.signal.lfilter([b0], [1, a1], x, axis=0, zi=zi)``.

Why not lfilter itself: importing scipy.signal costs ~2 s per process (it pulls in scipy.stats),
the largest part of a trial process' start-up (issue #17), and the per-tick batches the piezo
pipeline filters are ~10 rows. Short batches run the recursion here, with lfilter's own
arithmetic (its transposed direct form II: y = z + b0 x, z = 0 x - a1 y = -(a1 y)), so results
are the same to the bit; long ones (offline reprocessing) use lfilter, imported only then.
"""

from __future__ import annotations

import numpy as np

LFILTER_FROM_ROWS = 256  # from this many rows the compiled lfilter is faster than the loop


def first_order_iir(b0: float, a1: float, x: np.ndarray,
                    zi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Filter ``x`` [n, ...] along axis 0 from state ``zi`` [1, ...] -> (y [n, ...], zf [1, ...]),
    as ``lfilter([b0], [1.0, a1], x, axis=0, zi=zi)``."""
    x = np.asarray(x, dtype=float)
    z = np.array(zi, dtype=float).reshape((1, *x.shape[1:]))
    if x.shape[0] >= LFILTER_FROM_ROWS:
        from scipy.signal import lfilter  # lazy: buys ~2 s of process start-up (module doc)

        return lfilter([b0], [1.0, a1], x, axis=0, zi=z)
    if x.ndim <= 2:  # the pipelines' case: per column in scalar floats (~4x faster at 10 x 8)
        cols = [x.tolist()] if x.ndim == 1 else x.T.tolist()
        y_cols, z_end = first_order_iir_columns(float(b0), float(a1), cols, z.ravel().tolist())
        y = np.array(y_cols, dtype=float).T.reshape(x.shape) if cols else np.empty_like(x)
        return np.ascontiguousarray(y), np.array(z_end).reshape(z.shape)
    y = np.empty_like(x)
    state = z[0]
    for k in range(x.shape[0]):
        yk = state + b0 * x[k]
        y[k] = yk
        state = -(a1 * yk)
    return y, state[np.newaxis, ...]


def first_order_iir_columns(b0: float, a1: float, columns: list[list[float]],
                            states: list[float]) -> tuple[list[list[float]], list[float]]:
    """`first_order_iir` of each column (a list of samples) from its state, in scalar floats:
    the same two IEEE operations per sample as the array recursion (y = z + b0 x, z = -(a1 y)),
    so the same bits. Returns (filtered columns, final states)."""
    out: list[list[float]] = []
    ends: list[float] = []
    for col, z in zip(columns, states, strict=True):
        ys = []
        for v in col:
            y = z + b0 * v
            ys.append(y)
            z = -(a1 * y)
        out.append(ys)
        ends.append(z)
    return out, ends
