#!/usr/bin/env python3
"""How often the label-free choices of the number of kinds find the true k when they see the
factor itself instead of a trial's series: batches of the case's held-out size drawn from its
peaks (stratified, sigma and clipping as in the scenario), each clustered by 1-D k-means
(k-means++ starts, 4 restarts) at k = 2..4 and k chosen by the highest mean silhouette and by
the gap statistic (10 uniform reference sets over the batch's range, the smallest k with
Gap(k) >= Gap(k+1) - s(k+1), k >= 2), as the harness chooses on series (docs/results.md, "Beyond
the paper: more than two kinds"). Usage: scripts/kinds_ceiling.py PEAK,PEAK[,...] SIGMA [BATCHES] [SIZE]
e.g. scripts/kinds_ceiling.py 20,40,60 6.6667
"""
import sys

import numpy as np


def kmeans_1d(x, k, rng, restarts=4, iters=50):
    best = (np.inf, None)
    for _ in range(restarts):
        c = [x[rng.integers(len(x))]]
        for _ in range(k - 1):
            d = np.min((x[:, None] - np.array(c)[None, :]) ** 2, axis=1)
            c.append(x[rng.choice(len(x), p=d / d.sum())] if d.sum() > 0 else x[rng.integers(len(x))])
        c = np.array(c, dtype=float)
        for _ in range(iters):
            lab = np.argmin((x[:, None] - c[None, :]) ** 2, axis=1)
            new = np.array([x[lab == j].mean() if np.any(lab == j) else c[j] for j in range(k)])
            if np.allclose(new, c):
                break
            c = new
        lab = np.argmin((x[:, None] - c[None, :]) ** 2, axis=1)
        w = ((x - c[lab]) ** 2).sum()
        if w < best[0]:
            best = (w, lab)
    return best


def silhouette(x, lab):
    d = np.abs(x[:, None] - x[None, :])
    s = []
    for i in range(len(x)):
        own = lab == lab[i]
        if own.sum() <= 1:
            s.append(0.0)
            continue
        a = d[i, own].sum() / (own.sum() - 1)
        b = min(d[i, lab == j].mean() for j in set(lab) if j != lab[i])
        s.append((b - a) / max(a, b) if max(a, b) > 0 else 0.0)
    return float(np.mean(s))


def main():
    peaks = [float(p) for p in sys.argv[1].split(",")]
    sigma = float(sys.argv[2])
    batches = int(sys.argv[3]) if len(sys.argv) > 3 else 400
    size = int(sys.argv[4]) if len(sys.argv) > 4 else 64
    rng = np.random.default_rng(0)
    k_true = len(peaks)
    picks = {"silhouette": [0, 0, 0], "gap": [0, 0, 0]}
    for _ in range(batches):
        cls = np.array([sum(i >= c * size // k_true for c in range(1, k_true)) for i in range(size)])
        x = np.maximum(np.array(peaks)[cls] + rng.normal(0, sigma, size), 1.0)
        sil = {k: silhouette(x, kmeans_1d(x, k, rng)[1]) for k in (2, 3, 4)}
        picks["silhouette"][max(sil, key=sil.get) - 2] += 1
        logw = {k: np.log(kmeans_1d(x, k, rng)[0]) for k in (1, 2, 3, 4, 5)}
        ref = {k: [] for k in logw}
        for _ in range(10):
            z = rng.uniform(x.min(), x.max(), size)
            for k in ref:
                ref[k].append(np.log(kmeans_1d(z, k, rng)[0]))
        gap = {k: np.mean(ref[k]) - logw[k] for k in logw}
        sd = {k: np.std(ref[k]) * np.sqrt(1.1) for k in logw}
        chosen = next((k for k in (2, 3) if gap[k] >= gap[k + 1] - sd[k + 1]), 4)
        picks["gap"][chosen - 2] += 1
    for name, p in picks.items():
        print(f"{name}: k = 2 / 3 / 4 in {p[0]} / {p[1]} / {p[2]} of {batches} batches of {size}; "
              f"the true k = {k_true} in {100 * p[k_true - 2] / batches:.0f}%")


if __name__ == "__main__":
    main()
