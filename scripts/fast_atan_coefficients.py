#!/usr/bin/env python3
"""Coefficients and error bound of libplanet's FastAtan polynomial (libplanet/src/fast_sigmoid.h).

atan on [-A, A] has the Chebyshev series (b = (sqrt(1 + A^2) - 1) / A = tan(atan(A) / 2))

    atan(A t) = sum_k c_k T_{2k+1}(t),   c_k = 2 (-1)^k b^(2k+1) / (2k + 1),   |t| <= 1.

Truncating after k = N leaves E(q) = sum_{k>N} c_k T_{2k+1}(q / A). Since |T_m(t)| <= m |t| for odd m,
|E(q)| <= |q| / A * sum_{k>N} 2 b^(2k+1) = |q| 2 b^(2N+3) / (A (1 - b^2)), and atan(q) >= |q| atan(A) / A
on [-A, A], so the relative truncation error is at most 2 b^(2N+3) / ((1 - b^2) atan(A)).

This script expands the truncated series into monomials q, q^3, ..., q^(2N+1) in 60-digit decimal
arithmetic, prints them to 17 significant digits (they read back as the nearest double), and prints
the bound. Standard library only: python3 scripts/fast_atan_coefficients.py
"""
from decimal import Decimal, getcontext

getcontext().prec = 60
A = Decimal("0.4143")  # a little above tan(pi/8) = 0.41421356..., the reduced argument's range
N = 10                 # terms k = 0..N: degree 2N + 1 = 21


def atan(x):
    # Taylor series after halving twice (atan x = 2 atan(x / (1 + sqrt(1 + x^2)))); |x| < 0.11.
    for _ in range(2):
        x = x / (1 + (1 + x * x).sqrt())
    s, term, k = Decimal(0), x, 0
    while abs(term) > Decimal(10) ** -58:
        s += term / (2 * k + 1) * (-1) ** k
        term *= x * x
        k += 1
    return 4 * s


def chebyshev_t(m):
    """Integer monomial coefficients of T_m (index = power)."""
    t0, t1 = [1], [0, 1]
    if m == 0:
        return t0
    for _ in range(m - 1):
        t2 = [0] * (len(t1) + 1)
        for i, c in enumerate(t1):
            t2[i + 1] += 2 * c
        for i, c in enumerate(t0):
            t2[i] -= c
        t0, t1 = t1, t2
    return t1


b = ((1 + A * A).sqrt() - 1) / A
mono = [Decimal(0)] * (2 * N + 2)
for k in range(N + 1):
    c = 2 * (-1) ** k * b ** (2 * k + 1) / (2 * k + 1)
    for i, t in enumerate(chebyshev_t(2 * k + 1)):
        mono[i] += c * t / A ** i
bound = 2 * b ** (2 * N + 3) / ((1 - b * b) * atan(A))

print("b = %s" % b)
print("relative truncation error bound on |q| <= %s: %.3e" % (A, bound))
for i in range(1, 2 * N + 2, 2):
    print("q^%-2d %s" % (i, format(float(mono[i]), ".17g")))

# Sanity check: the polynomial with the double coefficients against atan, in decimal arithmetic.
coef = [Decimal(float(mono[i])) for i in range(len(mono))]
worst = Decimal(0)
for j in range(1, 2001):
    q = A * j / 2000
    p = sum(coef[i] * q ** i for i in range(1, 2 * N + 2, 2))
    worst = max(worst, abs(p / atan(q) - 1))
print("max relative error of the double coefficients at 2000 points: %.3e" % worst)
