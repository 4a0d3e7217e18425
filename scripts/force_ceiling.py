#!/usr/bin/env python3
"""Bayes ceilings of the two-factor case (assets/scenarios/mass-friction.toml) for an action
whose response reads only the cube's Coulomb friction force, mu * m * g (what a slow push
against friction feels), against the ceilings of reading each factor itself.

Monte Carlo over the case's draws (peaks, sigma, clipping as in the scenario file): the Bayes
accuracy of a one-dimensional observation x for a class c is sum over fine bins of
max(P(x, c = 0), P(x, c = 1)). Usage: scripts/force_ceiling.py [DRAWS] (default 4,000,000).
"""
import sys

import numpy as np


def bayes(x, c, bins=2000):
    """Bayes accuracy of classifying c from x (histogram estimate)."""
    edges = np.linspace(np.percentile(x, 0.01), np.percentile(x, 99.99), bins)
    h0, _ = np.histogram(x[c == 0], edges)
    h1, _ = np.histogram(x[c == 1], edges)
    return np.maximum(h0, h1).sum() / len(x)


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 4_000_000
    rng = np.random.default_rng(0)
    mc, fc = rng.integers(0, 2, n), rng.integers(0, 2, n)
    m = np.maximum(np.where(mc, 50.0, 25.0) + rng.normal(0, 25 / 3, n), 1.0)
    mu = np.maximum(np.where(fc, 0.6, 0.4) + rng.normal(0, 0.2 / 3, n), 0.05)
    force = m * mu
    print("| observation | mass | friction |")
    print("| --- | --- | --- |")
    print(f"| the factor itself | {bayes(m, mc):.3f} | {bayes(mu, fc):.3f} |")
    print(f"| the friction force mu m g, all four kinds | {bayes(force, mc):.3f} | {bayes(force, fc):.3f} |")
    within = [bayes(force[fc == k], mc[fc == k]) for k in (0, 1)]
    print(f"| mu m g within one class of the other factor (0 / 1) | {within[0]:.3f} / {within[1]:.3f} |", end="")
    within = [bayes(force[mc == k], fc[mc == k]) for k in (0, 1)]
    print(f" {within[0]:.3f} / {within[1]:.3f} |")


if __name__ == "__main__":
    main()
