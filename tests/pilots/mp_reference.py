"""High-precision helpers shared by the Padé tests (mpmath)."""


def horner(coeffs, z):
    """Polynomial (coefficients highest power first) at z, in the arithmetic of z."""
    acc = 0
    for c in coeffs:
        acc = acc * z + c
    return acc
