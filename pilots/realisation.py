"""State-space realisation of a transfer function, in numpy.

The one place pitl turns ``num(s)/den(s)`` into (A, B, C, D): the pilot's equaliser
(:func:`pilots.models.equaliser_block`), the analysed plant and the equaliser of the
open loop (:mod:`pilots.analysis`). It is :func:`scipy.signal.tf2ss` (controllable
canonical form) written out, with the same floating-point operations in the same order,
so that its matrices are bit for bit scipy's (``tests/pilots/test_realisation.py``);
``scipy.signal`` costs about a second to import, and pulls in ``scipy.stats``.
"""

from __future__ import annotations

import warnings

import numpy as np


class BadCoefficients(UserWarning):
    """A leading numerator coefficient is below 1e-14 of the denominator's and was dropped.

    The same case and message as :class:`scipy.signal.BadCoefficients`.
    """


def tf2ss(num: object, den: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of ``num(s)/den(s)`` in controllable canonical form (scipy's convention).

    Leading zeros of ``den`` are dropped and both polynomials are divided by its leading
    coefficient; leading numerator coefficients of magnitude ≤ 1e-14 after that are dropped
    (with a :class:`BadCoefficients` warning; one is always kept). A proper system has the
    feedthrough ``D = num[0]`` (after padding ``num`` to the length of ``den``) and
    ``C = num[1:] - num[0]·den[1:]``; a strictly proper one has ``D = 0``. The first row of
    A is ``-den[1:]``, the rows below it shift the state; ``B`` is the first unit vector.

    Parameters
    ----------
    num : array_like
        Numerator coefficients, highest power first (1-D, or 2-D with one row per output).
    den : array_like
        Denominator coefficients, highest power first (1-D).

    Returns
    -------
    A, B, C, D : numpy.ndarray
        Shapes (n, n), (n, 1), (p, n), (p, 1) for ``n = len(den) - 1`` states and ``p``
        outputs; a static gain (``len(den) == 1``) has ``A = B = C = 0`` of shape (1, 1).

    Raises
    ------
    ValueError
        If ``den`` is not 1-D or all zero, ``num`` has more than two dimensions, or ``num``
        is longer than ``den`` (an improper transfer function); scipy's messages.

    Examples
    --------
    >>> A, B, C, D = tf2ss([1.0, 3.0], [1.0, 2.0, 5.0])
    >>> A.tolist(), B.tolist(), C.tolist(), D.tolist()
    ([[-2.0, -5.0], [1.0, 0.0]], [[1.0], [0.0]], [[1.0, 3.0]], [[0.0]])
    """
    num_2d, den_1d = _normalize(num, den)
    M = num_2d.shape[1]
    K = len(den_1d)
    if M > K:
        raise ValueError("Improper transfer function. `num` is longer than `den`.")
    if M == 0 or K == 0:  # null system
        return (np.array([], float), np.array([], float), np.array([], float), np.array([], float))
    # pad the numerator to as many columns as the denominator
    num_2d = np.hstack((np.zeros((num_2d.shape[0], K - M), dtype=num_2d.dtype), num_2d))
    D = np.atleast_2d(num_2d[:, 0])
    if K == 1:
        D = D.reshape(num_2d.shape)
        outputs, inputs = num_2d.shape  # D has the numerator's shape
        return (np.zeros((1, 1)), np.zeros((1, inputs)), np.zeros((outputs, 1)), D)
    frow = -np.array([den_1d[1:]])
    A = np.r_[frow, np.eye(K - 2, K - 1)]
    B = np.eye(K - 1, 1)
    C = num_2d[:, 1:] - np.outer(num_2d[:, 0], den_1d[1:])
    D = D.reshape((C.shape[0], B.shape[1]))
    return A, B, C, D


def _normalize(num: object, den: object) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.normalize`` for real coefficients: (num as 2-D, den), both divided by den[0]."""
    den_1d = np.atleast_1d(np.asarray(den))
    num_2d = np.atleast_2d(np.asarray(num))
    if den_1d.ndim != 1:
        raise ValueError("Denominator polynomial must be rank-1 array.")
    if num_2d.ndim > 2:
        raise ValueError("Numerator polynomial must be rank-1 or rank-2 array.")
    if np.all(den_1d == 0):
        raise ValueError("Denominator must have at least on nonzero element.")
    first = 0
    for c in den_1d:  # leading zeros of the denominator
        if c != 0.0:
            break
        first += 1
    den_1d = den_1d[first:]
    num_2d, den_1d = num_2d / den_1d[0], den_1d / den_1d[0]
    leading_zeros = 0
    for j in range(num_2d.shape[-1]):
        if np.all(np.abs(num_2d[:, j]) <= 1e-14):
            leading_zeros += 1
        else:
            break
    if leading_zeros > 0:
        warnings.warn(
            "Badly conditioned filter coefficients (numerator): the results may be meaningless",
            BadCoefficients,
            stacklevel=3,
        )
        if leading_zeros == num_2d.shape[1]:  # keep at least one column
            leading_zeros -= 1
        num_2d = num_2d[:, leading_zeros:]
    return num_2d, den_1d
