#!/usr/bin/env python3
"""Bayes ceilings of the reward R = (1 - alpha) F1 + alpha S for the shipped cases (docs/ceiling.md).

For every case (assets/scenarios/{mass,friction,gravity}.toml), sensor (the file's [sensor], the
paper profile's exact positions, a candidate 0.5 mm noise + 1 mm rounding) and batch size N (the
file's [learning] environments and heldout_environments): the Bayes error of telling an object's
class from its true factor, the expected F1 of the oracle that thresholds the factor at the Bayes
boundary (scored as core/src/score.rs does), R with S = 1 and its sd over batches, and R of a step
and of a linear response read through the sensor. Closed forms (exact binomial sums) beside a
seeded Monte Carlo of the harness's draws (sim-harness/src/bench/mod.rs). Python 3.11+ stdlib only.
"""
import argparse, json, math, os, random, sys, tempfile, time, tomllib
from bisect import bisect_left, bisect_right
from itertools import accumulate
from pathlib import Path

VERSION = "1.0"
ROOT = Path(__file__).resolve().parent.parent
CASES = ["mass", "friction", "gravity"]


HELDOUT_BATCH = 64


class Refused(Exception):
    """A scenario file or flag the script cannot use: the message names file and field."""


def field(doc, path, name, length=None):
    """`section.name` of a parsed TOML file as a float (or a list of `length` floats)."""
    section, key = name.split(".")
    if not isinstance(doc.get(section), dict) or key not in doc[section]:
        raise Refused(f"{path}: field `{name}` is missing")
    value = doc[section][key]
    items = value if isinstance(value, list) else [value]
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items) or \
            (length is None) == isinstance(value, list) or (length and len(items) != length):
        want = f"a list of {length} numbers" if length else "a number"
        raise Refused(f"{path}: field `{name}` = {value!r} is not {want}")
    return [float(v) for v in items] if length else float(value)


def load_case(folder, name):
    """The numbers of one scenario file that the ceilings depend on, read as the harness reads them."""
    path = Path(folder) / f"{name}.toml"
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise Refused(f"{path}: cannot read the scenario file ({e})") from None
    f = lambda n, k=None: field(doc, path, n, k)
    c = {"name": name, "file": str(path), "peaks": f("case.peaks", 2), "sigma": f("case.sigma"),
         "minimum": f("case.minimum"), "alpha": f("learning.alpha"), "resolution": f("sensor.resolution"),
         "noise": f("sensor.noise_sigma"), "start": f("world.cube_start", 3)}
    if c["peaks"][0] == c["peaks"][1] or c["sigma"] < 0:
        raise Refused(f"{path}: field `case.peaks` / `case.sigma`: the peaks must differ and sigma be >= 0")
    hz, hold = f("trial.sample_hz"), f("trial.hold_seconds")
    c["samples"] = round((f("trial.waypoints") * f("trial.segment_seconds") + hold) * hz)   # T = 50
    c["held"] = min(round(hold * hz), c["samples"])                                       # 20 held samples
    # A scored action's batch, and a held-out batch: the held-out objects are scored in batches
    # of at most 64 (sim-harness/src/lib.rs HELDOUT_BATCH; the score is the batches' mean).
    c["envs"] = [int(f("learning.environments")), min(int(f("learning.heldout_environments")), HELDOUT_BATCH)]
    return c


def phi(x):
    """Standard normal CDF, by erfc so that the far tail keeps its relative precision."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def class_errors(c, shift=0.0):
    """Threshold and each class's error (class 0, class 1) under the clipped draw
    max(peak + sigma z, minimum), for a threshold `shift` sigmas from the midpoint towards class 1.

    Equal sigma and equal class counts make the Bayes boundary the midpoint (shift 0); clipping
    piles mass on `minimum`, which reads on the lower peak's side while minimum <= threshold.
    """
    (p0, p1), s, m = c["peaks"], c["sigma"], c["minimum"]
    up = 1.0 if p1 > p0 else -1.0
    t = 0.5 * (p0 + p1) + up * shift * s
    if s == 0:
        return t, 0.0, 0.0
    above = lambda p: 1.0 if m > t else phi((p - t) / s)       # P(max(x, m) > t)
    e0, e1 = (above(p0), 1 - above(p1)) if up > 0 else (1 - above(p0), above(p1))
    return t, e0, e1


def f1_best(tp, fp, n1, n0):
    """score.rs f1_best_mapping from counts: binary F1 of class 1 under the better mapping."""
    direct = 2 * tp / (tp + n1 + fp) if tp + n1 + fp else 0.0
    stp, sfp = n1 - tp, n0 - fp                   # swapped: the other cluster predicts class 1
    swapped = 2 * stp / (stp + n1 + sfp) if stp + n1 + sfp else 0.0
    return max(direct, swapped)


def f1_exact(n, c, shift=0.0):
    """Mean and sd of a threshold's F1 over stratified batches of n: TP ~ Bin(n1, 1 - e1) and
    FP ~ Bin(n0, e0) are independent, so the expectation is a finite double sum."""
    n0, n1 = n // 2, n - n // 2                   # bench.rs draw: environment i >= n/2 is class 1
    _, e0, e1 = class_errors(c, shift)
    binom = lambda k, p: [math.comb(k, j) * p ** j * (1 - p) ** (k - j) for j in range(k + 1)]
    m1 = m2 = 0.0
    for tp, a in enumerate(binom(n1, 1 - e1)):
        for fp, b in enumerate(binom(n0, e0)):
            f = f1_best(tp, fp, n1, n0)
            m1, m2 = m1 + a * b * f, m2 + a * b * f * f
    return m1, math.sqrt(max(m2 - m1 * m1, 0.0))


def best_fixed_threshold(n, c):
    """The fixed threshold that maximises E[F1] rather than the accuracy (F1 of class 1 is not
    symmetric in the classes): golden-section search of the shift, in sigmas."""
    lo, hi, g = -1.0, 1.0, (math.sqrt(5) - 1) / 2
    while hi - lo > 1e-6 and class_errors(c)[1] > 0:   # gravity: nothing to trade
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        lo, hi = (lo, b) if f1_exact(n, c, a)[0] > f1_exact(n, c, b)[0] else (a, hi)
    return (0.5 * (lo + hi), f1_exact(n, c, 0.5 * (lo + hi))[0]) if hi - lo <= 1e-6 else (None, f1_exact(n, c)[0])


def draw_batch(rng, c, n):
    """A batch as SimBench::draw: n//2 of class 0 then the rest, each factor drawn as
    draw_factor does (Box-Muller cosine branch on 24-bit uniforms, clipped up to the minimum)."""
    out = []
    for i in range(n):
        k, u1 = int(i >= n // 2), 1.0 - rng.getrandbits(24) / 16777216.0
        z = math.sqrt(-2.0 * math.log(u1)) * math.cos(math.tau * rng.getrandbits(24) / 16777216.0)
        out.append((max(c["peaks"][k] + c["sigma"] * z, c["minimum"]), k))
    return out


def oracle_labels(batch, c):
    """The Bayes decision per object: cluster 1 when the factor lies on class 1's side."""
    t, up = class_errors(c)[0], c["peaks"][1] > c["peaks"][0]
    return [int((f > t) == up) for f, _ in batch]


def f1_of(labels, classes):
    """F1 as score.rs computes it on one batch: counts of the direct mapping, better of two."""
    tp = sum(1 for l, k in zip(labels, classes) if l == 1 and k == 1)
    fp = sum(1 for l, k in zip(labels, classes) if l == 1 and k == 0)
    return f1_best(tp, fp, sum(classes), len(classes) - sum(classes))


def mean_silhouette(sums, labels):
    """score.rs silhouette's last pass, from each sample's summed distance to each cluster: mean
    of (b - a) / max(a, b); a singleton or a sample with max(a, b) = 0 scores 0, one cluster 0."""
    sizes, total = [labels.count(0), labels.count(1)], 0.0
    if min(sizes) == 0:
        return 0.0
    for (s0, s1), l in zip(sums, labels):
        if sizes[l] > 1:
            a, b = (s0, s1)[l] / (sizes[l] - 1), (s0, s1)[1 - l] / sizes[1 - l]
            total += (b - a) / max(a, b) if max(a, b) > 0 else 0.0
    return total / len(labels)


def silhouette_1d(values, labels):
    """Silhouette of series that differ along one fixed direction (distance = |x - y| times a
    constant the silhouette ignores), in O(n log n) by sorted prefix sums."""
    groups = [sorted(v for v, l in zip(values, labels) if l == k) for k in (0, 1)]
    pre, sums = [[0.0, *accumulate(g)] for g in groups], []
    for v in values:
        ij = [(bisect_left(g, v), bisect_right(g, v)) for g in groups]
        sums.append([v * i - p[i] + (p[-1] - p[j]) - v * (len(g) - j) for g, p, (i, j) in zip(groups, pre, ij)])
    return mean_silhouette(sums, labels)


def silhouette_series(series, labels):
    """Silhouette on whole series, Euclidean (math.dist), every pair once: for noisy sensors."""
    sums = [[0.0, 0.0] for _ in series]
    for i, a in enumerate(series):
        for j in range(i + 1, len(series)):
            d = math.dist(a, series[j])
            sums[i][labels[j]] += d
            sums[j][labels[i]] += d
    return mean_silhouette(sums, labels)


def measure(v, res, noise, rng):
    """SensorModel::measure on one coordinate: Gaussian noise, then rounding half away from 0."""
    if noise > 0:
        v += rng.gauss(0.0, noise)
    return math.copysign(math.floor(abs(v) / res + 0.5), v) * res if res > 0 else v


def response(c, f, kind, gap):
    """True held x of the cube: a step of `gap` at the Bayes boundary, or a line through the peaks
    (0 at class 0's peak, `gap` at class 1's)."""
    (p0, p1), x0 = c["peaks"], c["start"][0]
    if kind == "step":
        return x0 + gap * ((f > 0.5 * (p0 + p1)) == (p1 > p0))
    return x0 + gap * (f - p0) / (p1 - p0)


def rest_readings(c, sensor):
    """The at-rest coordinates of a series (x before the hold, y and z throughout), each with the
    cumulative law of its rounded noisy reading (measure()'s law, for random.choices: 10x faster)."""
    rest = [(c["start"][0], c["samples"] - c["held"]), (c["start"][1], c["samples"]), (c["start"][2], c["samples"])]
    res, noise, w = sensor["resolution"], sensor["noise"], math.ceil(8 * sensor["noise"] / (sensor["resolution"] or 1))
    if res == 0 or noise == 0:
        return [(v, None, k) for v, k in rest]
    ks = lambda v: range(math.floor(v / res + 0.5) - w - 1, math.floor(v / res + 0.5) + w + 2)
    return [([j * res for j in ks(v)], [phi(((j + 0.5) * res - v) / noise) for j in ks(v)], k) for v, k in rest]


def series_of(c, x, sensor, rng, rest):
    """One series through a noisy sensor: `held` x readings carry the response, the others sit at
    the cube's start; every reading has its own noise."""
    res, noise, out = sensor["resolution"], sensor["noise"], []
    for v, cum, k in rest:
        out += rng.choices(v, cum_weights=cum, k=k) if cum else [measure(v, res, noise, rng) for _ in range(k)]
    return out + [measure(x, res, noise, rng) for _ in range(c["held"])]


def mean_sd(xs):
    """Mean and sample sd of a non-empty list."""
    m = sum(xs) / len(xs)
    return m, math.sqrt(sum((x - m) ** 2 for x in xs) / max(len(xs) - 1, 1))


def mc_factor(c, n, batches, rng):
    """Monte Carlo of the oracle: error rate, F1 mean and sd, and F1 of the median split (the n1
    largest factors called class 1: a batch-aware rule that knows the n0 + n1 stratification)."""
    err, f1, rank, up = [], [], [], c["peaks"][1] > c["peaks"][0]
    for _ in range(batches):
        batch = draw_batch(rng, c, n)
        classes, labels = [k for _, k in batch], oracle_labels(batch, c)
        err.append(sum(l != k for l, k in zip(labels, classes)) / n)
        f1.append(f1_of(labels, classes))
        top = set(sorted(range(n), key=lambda i: batch[i][0], reverse=up)[: n - n // 2])
        rank.append(f1_of([int(i in top) for i in range(n)], classes))
    (m, sd), (r, r_sd) = mean_sd(f1), mean_sd(rank)
    return {"bayes_error_mc": mean_sd(err)[0], "f1_mc": m, "f1_sd_mc": sd, "f1_median_split_mc": r,
            "f1_median_split_se": r_sd / math.sqrt(batches)}


def mc_response(c, n, sensor, kind, gap, batches, rng):
    """Mean S (and its standard error) of a step or linear response read through `sensor`,
    clustered as the oracle clusters; noise-free readings differ along one line only."""
    s, rest = [], rest_readings(c, sensor)
    for _ in range(batches):
        batch = draw_batch(rng, c, n)
        labels, xs = oracle_labels(batch, c), [response(c, f, kind, gap) for f, _ in batch]
        if sensor["noise"] > 0:
            s.append(silhouette_series([series_of(c, x, sensor, rng, rest) for x in xs], labels))
        else:
            s.append(silhouette_1d([measure(x, sensor["resolution"], 0.0, rng) for x in xs], labels))
    m, sd = mean_sd(s)
    return {"s": m, "s_se": sd / math.sqrt(batches)}


def sensors(c):
    """The sensors compared: the file's (default profile), the paper profile's (exact positions,
    Scenario::apply_profile), and the candidate noisy one."""
    return [{"name": f"default ({c['resolution'] * 1e3:g} mm, noise {c['noise'] * 1e3:g} mm)",
             "resolution": c["resolution"], "noise": c["noise"]},
            {"name": "paper (exact)", "resolution": 0.0, "noise": 0.0},
            {"name": "noisy (0.5 mm sd, then 1 mm)", "resolution": 1e-3, "noise": 5e-4}]


def rows_for(c, args):
    """Every (N, sensor) row of one case: the closed forms, then the Monte Carlo estimates."""
    rows, (t, e0, e1), a = [], class_errors(c), c["alpha"]
    d = abs(c["peaks"][1] - c["peaks"][0]) / c["sigma"] if c["sigma"] else None
    r = lambda f1, s: (1 - a) * f1 + a * s
    for n in args.environments or c["envs"]:
        f1, f1sd = f1_exact(n, c)
        shift, f1_shifted = best_fixed_threshold(n, c)
        mc = mc_factor(c, n, args.samples, random.Random(f"{args.seed}:{c['name']}:{n}:factor"))
        for s in sensors(c):
            b = args.noisy_samples if s["noise"] > 0 else args.series_samples
            rng = lambda k: random.Random(f"{args.seed}:{c['name']}:{n}:{s['name']}:{k}")
            step, lin = (mc_response(c, n, s, k, args.gap_mm * 1e-3, b, rng(k)) for k in ("step", "linear"))
            rows.append({"case": c["name"], "file": c["file"], "sensor": s["name"], "resolution_m": s["resolution"],
                         "noise_sigma_m": s["noise"], "environments": n, "threshold": t, "separation_sigmas": d,
                         "bayes_error": 0.5 * (e0 + e1),
                         **mc, "f1_oracle": f1, "f1_oracle_sd": f1sd, "f1_best_threshold_shift_sigmas": shift,
                         "f1_best_threshold": f1_shifted, "r_ceiling": r(f1, 1.0), "r_ceiling_sd": (1 - a) * f1sd,
                         "r_ceiling_mc": r(mc["f1_mc"], 1.0), "r_ceiling_sd_mc": (1 - a) * mc["f1_sd_mc"],
                         "s_step": step["s"], "s_step_se": step["s_se"], "r_step": r(f1, step["s"]),
                         "s_linear": lin["s"], "s_linear_se": lin["s_se"], "r_linear": r(f1, lin["s"]),
                         "series_batches": b})
    return rows


def table(rows):
    """The Markdown table of docs/ceiling.md (MC = Monte Carlo; S in parentheses)."""
    out = ["| case | sensor | N | Bayes error (exact / MC) | oracle F1 (exact / MC) | R ceiling, S=1 | sd | "
           "F1, median split | step R (S) | linear R (S) |", "|" + " --- |" * 10]
    for r in rows:
        out.append(f"| {r['case']} | {r['sensor']} | {r['environments']} | {100 * r['bayes_error']:.3f}% / "
                   f"{100 * r['bayes_error_mc']:.3f}% | {r['f1_oracle']:.4f} / {r['f1_mc']:.4f} | "
                   f"{r['r_ceiling']:.4f} | {r['r_ceiling_sd']:.4f} | {r['f1_median_split_mc']:.4f} | "
                   f"{r['r_step']:.3f} ({r['s_step']:.3f}) | {r['r_linear']:.3f} ({r['s_linear']:.3f}) |")
    return "\n".join(out)


def write_json(path, doc):
    """Writes `doc` atomically: a temporary file in the same folder, then os.replace."""
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except OSError as e:
        raise Refused(f"{path}: cannot write the JSON ({e})") from None


def sizes(text):
    """`16,64` as [16, 64] (argparse names this function when the text is not integers)."""
    return [int(x) for x in text.split(",")]


def parse():
    """The command line (argparse itself exits 2 on a malformed flag)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--samples", type=int, default=200_000, help="batches of the factor Monte Carlo (error, F1)")
    p.add_argument("--series-samples", type=int, default=20_000, help="batches of the silhouette Monte Carlo")
    p.add_argument("--noisy-samples", type=int, default=2_000, help="same, for a noisy sensor (whole series)")
    p.add_argument("--seed", type=int, default=0, help="seed of every Monte Carlo stream")
    p.add_argument("--environments", type=sizes, help="batch sizes N, e.g. 16,64 "
                   "(default: each file's learning.environments and learning.heldout_environments)")
    p.add_argument("--gap-mm", type=float, default=10.0, help="response difference between the two peaks, mm")
    p.add_argument("--cases", type=lambda s: s.split(","), default=CASES, help="mass,friction,gravity")
    p.add_argument("--scenarios", type=Path, default=ROOT / "assets" / "scenarios", help="folder of the files")
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the rows as JSON")
    return p.parse_args()


def main():
    """Checks the flags, computes every case's rows, prints the table, writes the JSON."""
    args = parse()
    try:
        for bad, why in [(min(args.samples, args.series_samples, args.noisy_samples) < 2, "--samples, "
                          "--series-samples and --noisy-samples must be at least 2"),
                         (min(args.environments or [2]) < 2, "--environments: each N must be at least 2 (check_draw)"),
                         (not args.gap_mm > 0, f"--gap-mm {args.gap_mm}: must be positive"),
                         (args.json and not args.json.parent.is_dir(), f"--json {args.json}: no such folder"),
                         (not set(args.cases) <= set(CASES), f"--cases {args.cases}: mass, friction, gravity")]:
            if bad:
                raise Refused(why)
        start, cases = time.time(), [load_case(args.scenarios, k) for k in args.cases]
        rows = [row for c in cases for row in rows_for(c, args)]
        seconds = time.time() - start
        print(table(rows))
        print(f"\n{seconds:.1f} s; seed {args.seed}; {args.samples} factor batches, {args.series_samples} "
              f"silhouette batches ({args.noisy_samples} with noise); response gap {args.gap_mm:g} mm")
        if args.json:
            write_json(args.json, {"script": "scripts/ceiling.py", "version": VERSION, "command": sys.argv,
                                   "seconds": seconds, "seed": args.seed, "samples": args.samples,
                                   "series_samples": args.series_samples, "noisy_samples": args.noisy_samples,
                                   "gap_mm": args.gap_mm, "rows": rows})
    except Refused as e:
        print(f"ceiling.py: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
