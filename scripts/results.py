#!/usr/bin/env python3
"""The measured tables of docs/results.md, from compact per-seed summaries kept in results/.

  scripts/results.py collect OUT_DIR ...   per-seed summaries of `causal-probe reproduce` output
                                           folders (rows <case>-<profile>-<actions>/) and of
                                           scripts/ablation.sh folders (out/ablation/<case>-
                                           <actions>-<variant>/; under a folder named trials,
                                           <case>-<actions>-e<envs>f<first>i<iterations>/: the
                                           trials-to-solution study) into results/seeds.csv and
                                           results/curves.csv (rows already there are replaced);
                                           copies each case's clustered-series figure
  scripts/results.py render [--check]      docs/results.md's generated blocks and the reward-curve
                                           and trials figures from results/ alone; --check only compares
                                           the markdown (exit 1 when docs/results.md is stale)

Formats: docs/results-format.md, "The results folder". Python 3 standard library, plus
matplotlib for the figures (render without --check).
"""
import csv, json, math, pathlib, re, shutil, sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
RESULTS, DOCS = ROOT / "results", ROOT / "docs"
FIGS = DOCS / "figures"
SEED_FIELDS = ["table", "case", "profile", "actions", "seed", "heldout_r", "heldout_f", "heldout_s",
               "final_r", "final_f", "final_s", "rollouts", "seconds", "commit", "heldout_acc", "heldout_n"]
# Columns added later, empty in older rows: an empty heldout_n is 64 (the held-out count of every
# run before it was recorded), an empty heldout_acc is unknown.
LATER_FIELDS = ["heldout_acc", "heldout_n"]
OLD_HELDOUT_N = 64
CURVE_FIELDS = ["table", "case", "profile", "actions", "seed", "iteration", "best_r"]
CASES = ["mass", "friction", "gravity"]
PROFILES = {
    "default": "default profile (noisy 1 mm sensor, options beyond the paper, face pushes)",
    "no-face": "default profile without face pushes (the default until 2026-12-24)",
    "rescore": "default profile + `--rescore 2` (measured, not the default)",
    "no-face-rescore": "default profile without face pushes + `--rescore 2` (measured, not the default)",
    "paper": "paper-faithful profile (exact positions, the paper's method)",
}
VARIANTS = {
    "paper": "the paper's method (every option below off; stiff arm)",
    "keep-best": "+ keep the best action so far (`keep_best`) alone",
    "hold": "+ no CEM update when every action tied (`hold_when_uninformative`) alone",
    "first-40": "+ 40 actions in the uniform first iteration (`first_actions`) alone",
    "lead": "+ a searched contact lead (`search_lead`) alone",
    "rescore-2": "+ the best 2 actions of each iteration scored again (`rescore`) alone",
    "face": "+ face pushes proposed for the first iteration (`face_pushes`, stiff: 4 pushes) alone",
    "default": "the default profile (keep-best + hold + first-40 + lead + face pushes: 20 of the first 40 actions)",
    "no-keep-best": "default - keep-best",
    "no-hold": "default - hold",
    "no-first-40": "default - first-40 (10 face pushes)",
    "no-lead": "default - lead (stiff arm: 4 face pushes)",
    "no-face": "default - face pushes",
    "default-rescore-2": "default + the best 2 actions of each iteration scored again",
}
# The profiles the verdict line counts, with their names there.
VERDICT_PROFILES = {"default": "Default profile"}
# A trials-study budget: environments per action, actions in the first iteration, iterations.
BUDGET = re.compile(r"e(\d+)f(\d+)i(\d+)(-face)?")
# Two-sided 97.5% quantiles of Student's t, 1..30 degrees of freedom (as sim-harness/src/runner.rs).
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
        2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
        2.045, 2.042]


def paper_tables():
    """The paper's Tables 2-4 from the one data file the program reads too."""
    paper = {}
    with open(ROOT / "assets" / "paper_tables.csv") as f:
        for row in csv.DictReader(f):
            paper[(row["case"], int(row["actions"]))] = tuple(float(row[k]) for k in ("reward", "f1", "silhouette"))
    return paper


def read_csv(path, fields):
    if not path.exists():
        return []
    with open(path) as f:
        rows = list(csv.DictReader(f))
    have = list(rows[0].keys()) if rows else fields
    older = [f for f in fields if f not in LATER_FIELDS]
    if have not in (fields, older):
        sys.exit(f"{path}: columns {have}, expected {fields}")
    return [{**{f: "" for f in fields}, **r} for r in rows]


def write_csv(path, fields, rows):
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def row_key(r):
    return (r["table"], r["case"], r["profile"], int(r["actions"]))


def score(s):
    """(R, F, S) of a stored score, zeros for a failed held-out run (as the program counts it)."""
    if s is None:
        return (0.0, 0.0, 0.0)
    return (s["reward"], s["f1"] if s["f1"] is not None else 0.0, s["silhouette"])


def folders(out):
    """(table, case, profile, actions, folder) of every result folder under `out`."""
    for f in sorted(out.glob("*-*-*/results.json")):
        parts = f.parent.name.split("-", 2)
        if parts[1].isdigit():  # <case>-<actions>-<variant>: scripts/ablation.sh, or the trials study
            table = "trials" if out.name == "trials" else "ablation"
            if table == "trials" and not BUDGET.fullmatch(parts[2]):
                sys.exit(f"{f.parent}: a trials folder is <case>-<actions>-e<envs>f<first>i<iterations>")
            yield (table, parts[0], parts[2], int(parts[1]), f.parent)
        else:  # <case>-<profile>-<actions>, the profile maybe with dashes (no-face)
            profile, actions = f.parent.name.split("-", 1)[1].rsplit("-", 1)
            if profile not in PROFILES or not actions.isdigit():
                sys.exit(f"{f.parent}: a reproduction folder is <case>-<profile>-<actions>, profiles {', '.join(PROFILES)}")
            yield ("reproduction", parts[0], profile, int(actions), f.parent)


def settings_label(learning):
    """The reproduction label of a run's default-profile settings (as `reproduce` names its rows:
    sim-harness/src/study/plan.rs, profile_label); a file without `face_pushes` predates it: off."""
    face, rescore = learning.get("face_pushes", False), learning.get("rescore", 0) > 0
    if rescore:
        return "rescore" if face else "no-face-rescore"
    return "default" if face else "no-face"


def check_label(folder, profile, d):
    """Exit when a reproduction folder's label is not what its runs' settings say (a folder of an
    older build whose default had other settings would otherwise land in the wrong table)."""
    if profile == "paper":
        return
    want = settings_label(d["scenario"]["learning"])
    if want != profile:
        sys.exit(f"{folder}: labelled {profile}, but its runs' learning settings (face_pushes, rescore) "
                 f"are those of {want}: rename the folder <case>-{want}-<actions>")


def collect(outs):
    seeds, curves = read_csv(RESULTS / "seeds.csv", SEED_FIELDS), read_csv(RESULTS / "curves.csv", CURVE_FIELDS)
    new_seeds, new_curves, found = [], [], set()
    for out in outs:
        for table, case, profile, actions, folder in folders(out):
            d = json.load(open(folder / "results.json"))
            if table == "reproduction":
                check_label(folder, profile, d)
            found.add((table, case, profile, actions))
            commit = (d.get("provenance") or {}).get("commit") or ""
            for run in d["runs"]:
                head = {"table": table, "case": case, "profile": profile, "actions": actions, "seed": run["seed"]}
                last = run["history"][-1]["best"] if run["history"] else None
                h, fin = score(run["heldout"]), score(last)
                new_seeds.append({**head, "heldout_r": h[0], "heldout_f": h[1], "heldout_s": h[2],
                                  "final_r": fin[0], "final_f": fin[1], "final_s": fin[2],
                                  "rollouts": run["rollouts"], "seconds": f"{run['seconds']:.1f}", "commit": commit,
                                  "heldout_acc": "" if run.get("heldout_accuracy") is None else f"{run['heldout_accuracy']:.4f}",
                                  "heldout_n": run["heldout_environments"]})
                for it in run["history"]:
                    new_curves.append({**head, "iteration": it["iteration"], "best_r": it["best"]["reward"]})
            series = folder / "clustered_series.png"
            if table == "reproduction" and profile == "default" and series.exists():
                shutil.copy(series, FIGS / f"series-{case}.png")
    keep = lambda rows: [r for r in rows if row_key(r) not in found]
    order = lambda r: (r["table"], CASES.index(r["case"]), r["profile"], int(r["actions"]), int(r["seed"]),
                       int(r.get("iteration", 0)))
    RESULTS.mkdir(exist_ok=True)
    write_csv(RESULTS / "seeds.csv", SEED_FIELDS, sorted(keep(seeds) + new_seeds, key=order))
    write_csv(RESULTS / "curves.csv", CURVE_FIELDS, sorted(keep(curves) + new_curves, key=order))
    print(f"results/: {len(found)} rows collected, {len(new_seeds)} seeds")


def stats(values):
    """Mean and the half-width of its 95% confidence interval (None for one value)."""
    n = len(values)
    m = sum(values) / n
    if n < 2:
        return m, None
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return m, (T975[n - 2] if n - 2 < len(T975) else 1.960) * math.sqrt(var / n)


def seed_list(seeds):
    s = sorted(seeds)
    return f"{s[0]}-{s[-1]}" if s == list(range(s[0], s[-1] + 1)) and len(s) > 1 else ",".join(map(str, s))


def group(rows):
    groups = {}
    for r in rows:
        groups.setdefault(row_key(r), []).append(r)
    return groups


def f3(v):
    return f"{v:.3f}"


def builds(rs):
    """The commits a row's seeds ran on, abbreviated."""
    return ", ".join(sorted({r["commit"][:7] for r in rs if r["commit"]})) or "-"


def ceilings(case, n):
    """(R ceiling, Bayes accuracy) of `case` (its shipped scenario file) for a held-out score of
    n objects: the trials-weighted mean of scores of batches of at most HELDOUT_BATCH, as
    runner::evaluate_heldout computes it (scripts/ceiling.py, docs/ceiling.md)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import ceiling
    c = ceiling.load_case(ROOT / "assets" / "scenarios", case)
    batch = ceiling.HELDOUT_BATCH
    sizes = [batch] * (n // batch) + ([n % batch] if n % batch else [])
    f1 = sum(ceiling.f1_exact(k, c)[0] * k for k in sizes) / n
    _, e0, e1 = ceiling.class_errors(c)
    return (1 - c["alpha"]) * f1 + c["alpha"], 1 - (e0 + e1) / 2


def ceiling_environments(case):
    """The objects each in-sample score is on (`learning.environments` of the shipped file)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import ceiling
    return ceiling.load_case(ROOT / "assets" / "scenarios", case)["envs"][0]


def ceiling_cells(case, rs):
    """The R ceiling and 'accuracy (Bayes)' cells of a row's seeds."""
    ns = {int(r["heldout_n"] or OLD_HELDOUT_N) for r in rs if r["heldout_n"] != "0"}  # 0: stopped early
    if len(ns) != 1:
        sys.exit(f"results/seeds.csv: {case} row mixes held-out counts {sorted(ns)}")
    ceil_r, bayes = ceilings(case, ns.pop())
    acc = [float(r["heldout_acc"]) for r in rs if r["heldout_acc"]]
    return [f3(ceil_r), f"{f3(sum(acc) / len(acc)) if len(acc) == len(rs) else '-'} ({f3(bayes)})"]


def heldout_cells(case, rs):
    """(mean held-out R, its CI half-width, and the cells every table shows for it: held-out R,
    95% CI, R ceiling, held-out F, held-out S, accuracy (Bayes)) of a row's seeds."""
    col = lambda name: [float(r[name]) for r in rs]
    hr, ci = stats(col("heldout_r"))
    ceil_r, acc = ceiling_cells(case, rs)
    return hr, ci, [f3(hr), f"± {ci:.3f}" if ci is not None else "-", ceil_r,
                    f3(stats(col("heldout_f"))[0]), f3(stats(col("heldout_s"))[0]), acc]


def reproduction_md(groups, paper):
    lines, verdicts, total_s = [], [], 0.0
    for case in CASES:
        for profile in PROFILES:
            keys = sorted(k for k in groups if k[:3] == ("reproduction", case, profile))
            if not keys:
                continue
            lines += [f"### {case}: {PROFILES[profile]}\n",
                      "| actions | seeds | held-out R | 95% CI | R ceiling | held-out F | held-out S | accuracy (Bayes) | paper R | paper F | paper S | final R | final F | final S | rollouts | build |",
                      "|" + " --- |" * 16]
            for k in keys:
                rs = groups[k]
                col = lambda name: [float(r[name]) for r in rs]
                hr, ci, cells = heldout_cells(case, rs)
                p = paper.get((case, k[3]))
                total_s += sum(col("seconds"))
                lines.append("| " + " | ".join([
                    str(k[3]), seed_list(int(r["seed"]) for r in rs), *cells,
                    *([f3(v) for v in p] if p else ["-"] * 3),
                    f3(stats(col("final_r"))[0]), f3(stats(col("final_f"))[0]), f3(stats(col("final_s"))[0]),
                    f"{sum(int(r['rollouts']) for r in rs):,}", builds(rs)]) + " |")
                if p and profile in VERDICT_PROFILES:
                    verdicts.append((profile, case, k[3], hr, ci, stats(col("final_r"))[0], p[0]))
            lines.append("")
            lines.append(f"![{case} {profile}: mean best reward per iteration with its 95% band, paper's R marked]"
                         f"(figures/curves-{case}-{profile}.png)\n")
        if (FIGS / f"series-{case}.png").exists():
            lines.append(f"![{case}: the best held-out seed's learned action, its held-out series coloured by cluster]"
                         f"(figures/series-{case}.png)\n")
    lines.append(f"Sum of the seeds' wall times in these tables: {total_s / 60:.0f} min on a 2-core machine "
                 "(threads per seed: see \"Which code these rows ran on\").\n")
    return lines, verdicts


def verdict_md(verdicts):
    """Where the default profile stands against the paper, row by row."""
    out = []
    for profile, name in VERDICT_PROFILES.items():
        vs = [v[1:] for v in verdicts if v[0] == profile]
        if not vs:
            continue
        above_h = [v for v in vs if v[2] > v[5]]
        above_f = [v for v in vs if v[4] > v[5]]
        clear = [v for v in vs if v[3] is not None and v[2] - v[3] > v[5]]
        not_clear = [v for v in vs if v not in clear]
        line = [f"{name} against the paper's R, {len(vs)} rows: held-out R above it in "
                f"{len(above_h)} ({len(clear)} with the whole 95% interval above), final R above it in {len(above_f)}."]
        if not_clear:
            line.append("Held-out R not above the paper's with its whole interval: " + "; ".join(
                f"{c} {a} actions {f3(h)} ± {f3(ci) if ci is not None else '-'} vs {f3(p)}"
                for c, a, h, ci, _, p in not_clear) + ".")
        out += [" ".join(line), ""]
    return out


# The reproduction profile whose rows an ablation table shows for a variant it has no rows of:
# the same program and settings (scripts/ablation.sh's `default` and `no-face` flags add nothing
# to `reproduce`'s default and --no-face-pushes rows).
ABLATION_FROM_REPRODUCTION = {"default": "default", "no-face": "no-face"}
# Each option's (alone over the paper's method, its change to the default) variants, paired by seed.
PAIRS = [("`keep_best`", "keep-best", "no-keep-best"), ("`hold_when_uninformative`", "hold", "no-hold"),
         ("`first_actions` = 40", "first-40", "no-first-40"), ("`search_lead`", "lead", "no-lead"),
         ("`rescore` = 2 (not in the default; added to it: last columns)", "rescore-2", "default-rescore-2"),
         ("`face_pushes`", "face", "no-face")]


def ablation_rows(groups, case, variant, actions):
    """A variant's seeds' rows in the ablation table, from the reproduction rows where
    ABLATION_FROM_REPRODUCTION names them and the ablation has none."""
    rs = groups.get(("ablation", case, variant, actions))
    if not rs and variant in ABLATION_FROM_REPRODUCTION:
        rs = groups.get(("reproduction", case, ABLATION_FROM_REPRODUCTION[variant], actions))
    return rs or []


def paired(rows, base):
    """'mean difference of held-out R (its standard error, seeds where `rows` is better)' of the
    seeds two rows share, or None when they share fewer than 2."""
    a = {int(r["seed"]): float(r["heldout_r"]) for r in rows}
    b = {int(r["seed"]): float(r["heldout_r"]) for r in base}
    d = [a[k] - b[k] for k in sorted(a.keys() & b.keys())]
    if len(d) < 2:
        return None
    if all(x == 0 for x in d):
        return f"0 (all {len(d)} identical)"
    m = sum(d) / len(d)
    se = math.sqrt(sum((x - m) ** 2 for x in d) / (len(d) - 1) / len(d))
    return f"{m:+.3f} ({se:.3f}, {sum(x > 0 for x in d)}{'' if len(d) == 16 else f' of {len(d)}'})"


def paired_md(groups, actions, cases):
    """The table of each option's paired differences at `actions` per iteration."""
    lines = [f"Paired by seed, {actions} actions per iteration (mean difference of held-out R, its standard "
             "error, seeds better of 16):\n",
             "| option | " + " | ".join([f"alone, over the paper's method: {cases[0]}", *cases[1:],
                                         f"removed from the default: {cases[0]}", *cases[1:]]) + " |",
             "|" + " --- |" * (1 + 2 * len(cases))]
    for label, alone, removed in PAIRS:
        cells = [paired(ablation_rows(groups, c, alone, actions), ablation_rows(groups, c, "paper", actions))
                 for c in cases]
        cells += [paired(ablation_rows(groups, c, removed, actions), ablation_rows(groups, c, "default", actions))
                  for c in cases]
        if any(cells):
            lines.append(f"| {label} | " + " | ".join(c or "not run" for c in cells) + " |")
    return lines + [""]


def ablation_md(groups):
    """The ablation's tables, a case's per actions per iteration, each actions' paired table after its cases'."""
    lines = []
    for actions in sorted({k[3] for k in groups if k[0] == "ablation"}):
        cases = [c for c in CASES if any(k[:2] == ("ablation", c) and k[3] == actions for k in groups)]
        for case in cases:
            present = [(label, rs) for v, label in VARIANTS.items() if (rs := ablation_rows(groups, case, v, actions))]
            n = sorted({len(rs) for _, rs in present})
            lines += [f"**{case}, {actions} actions per iteration, {'/'.join(map(str, n))} seeds**\n",
                      "| variant | held-out R | 95% CI | R ceiling | held-out F | held-out S | accuracy (Bayes) | final R | final F | final S | rollouts | build |",
                      "|" + " --- |" * 12]
            for label, rs in present:
                if rs[0]["table"] == "reproduction":
                    label += " (its reproduction row)"
                col = lambda name: [float(r[name]) for r in rs]
                lines.append("| " + " | ".join([
                    label, *heldout_cells(case, rs)[2], f3(stats(col("final_r"))[0]), f3(stats(col("final_f"))[0]),
                    f3(stats(col("final_s"))[0]), f"{sum(int(r['rollouts']) for r in rs):,}", builds(rs)]) + " |")
            lines.append("")
        lines += paired_md(groups, actions, cases)
    return lines


def learning_trials(budget, actions):
    """(environments, first actions, iterations, trials of one learning run) of a trials-study
    budget label: every action of every iteration on every environment, held-out trials apart."""
    m = BUDGET.fullmatch(budget)
    envs, first, iters = map(int, m.groups()[:3])
    first = max(first, actions)
    return envs, first, iters, envs * (first + (iters - 1) * actions), m.group(4) is not None


def trials_rows(groups, case):
    """(trials, environments, actions, first, iterations, seeds' rows, face pushes) of a case's
    study, fewest trials first."""
    rows = []
    for k, rs in groups.items():
        if k[:2] == ("trials", case):
            envs, first, iters, n, face = learning_trials(k[2], k[3])
            rows.append((n, envs, k[3], first, iters, rs, face))
    return sorted(rows, key=lambda r: (r[6], *r[:5]))


def trials_md(groups):
    lines = []
    for case in CASES:
        rows = trials_rows(groups, case)
        if not rows:
            continue
        lines += [f"**{case}**\n",
                  "| trials per run | environments | actions | first actions | iterations | face pushes | seeds | held-out R | 95% CI | R ceiling | held-out F | held-out S | accuracy (Bayes) | build |",
                  "|" + " --- |" * 14]
        for n, envs, actions, first, iters, rs, face in rows:
            lines.append("| " + " | ".join([
                f"{n:,}", str(envs), str(actions), str(first), str(iters), "yes" if face else "-",
                seed_list(int(r["seed"]) for r in rs),
                *heldout_cells(case, rs)[2], builds(rs)]) + " |")
        lines.append("")
    return lines


def dress(ax, xlabel, ylabel, title, ylim, legend_size):
    """The labels, range, grid and legend every figure of the page has."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=legend_size)


def save(plt, fig, name):
    fig.tight_layout()
    fig.savefig(FIGS / name)
    plt.close(fig)


def trials_figure(groups):
    """Held-out R against the trials of a learning run: each budget family (environments, actions,
    first actions) cut after several iterations as a line with its 95% band, a lone budget as a
    point with its interval."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = [c for c in CASES if trials_rows(groups, c)]
    if not cases:
        return
    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 7), dpi=110, squeeze=False)
    for ax, case in zip(axes[0], cases):
        rows = trials_rows(groups, case)
        families = {}
        for r in rows:
            families.setdefault((r[6], *r[1:4]), []).append(r)
        for i, ((face, envs, actions, first), fam) in enumerate(sorted(families.items(), reverse=True)):
            xs = [r[0] for r in fam]
            ms = [stats([float(x["heldout_r"]) for x in r[5]]) for r in fam]
            label = f"{envs} env. x {actions} actions, {first} first{', face pushes' if face else ''}, {'-'.join(str(r[4]) for r in fam)} it."
            color = f"C{i % 10}"
            if len(fam) > 1:
                ax.plot(xs, [m for m, _ in ms], color=color, marker=".", label=label, linestyle="-" if face else "--")
                ax.fill_between(xs, [m - (c or 0) for m, c in ms], [m + (c or 0) for m, c in ms],
                                color=color, alpha=0.12)
            else:
                ax.errorbar(xs, [ms[0][0]], yerr=[ms[0][1] or 0], color=color, marker="o" if face else "s",
                            capsize=3, linestyle="none", label=label)
        ceil_r = float(ceiling_cells(case, rows[0][5])[0])
        ax.axhline(ceil_r, color="0.35", linestyle="--", linewidth=1.2, label=f"Bayes ceiling R {ceil_r:.3f}")
        ax.axhline(0.90, color="C3", linestyle=":", linewidth=1.2, label="R 0.90")
        ax.axvline(1000, color="C3", linestyle=":", linewidth=1.0)
        ax.set_xscale("log")
        dress(ax, "trials of one learning run (held-out trials apart)", "held-out R of the final action",
              f"{case}: mean over seeds, 95% interval", (0.75, 1.0), 7)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=1, fontsize=7, frameon=False)
    save(plt, fig, "trials.png")


def replace_block(text, name, lines):
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    if start not in text:
        sys.exit(f"docs/results.md: no `{start}` marker")
    block = start + "\n" + "\n".join(lines) + end
    return re.sub(re.escape(start) + ".*?" + re.escape(end), lambda _: block, text, flags=re.S)


def curves_figures(curves, paper):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    for case in CASES:
        for profile in PROFILES:
            keys = sorted({row_key(r) for r in curves if row_key(r)[:3] == ("reproduction", case, profile)})
            if not keys:
                continue
            fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
            seeds_seen = set()
            for i, k in enumerate(keys):
                rows = [r for r in curves if row_key(r) == k]
                seeds = sorted({int(r["seed"]) for r in rows})
                seeds_seen.update(seeds)
                iters = sorted({int(r["iteration"]) for r in rows})
                means, lo, hi = [], [], []
                for it in iters:
                    m, ci = stats([float(r["best_r"]) for r in rows if int(r["iteration"]) == it])
                    means.append(m); lo.append(m - (ci or 0)); hi.append(m + (ci or 0))
                color = f"C{i}"
                ax.plot(iters, means, color=color, label=f"{k[3]} actions (seeds {seed_list(seeds)})")
                ax.fill_between(iters, lo, hi, color=color, alpha=0.15)
                if (case, k[3]) in paper:
                    ax.plot([iters[-1]], [paper[(case, k[3])][0]], marker="*", markersize=12, color=color,
                            linestyle="none")
            ax.plot([], [], marker="*", color="gray", linestyle="none", label="paper's final R")
            n = ceiling_environments(case)
            ax.axhline(ceilings(case, n)[0], color="0.35", linestyle="--", linewidth=1.2,
                       label=f"Bayes ceiling R on {n} objects")
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
            dress(ax, "iteration", "best reward R of the iteration",
                  f"{case}, {profile} profile: mean over seeds, 95% band", (0.4, 1.02), 8)
            save(plt, fig, f"curves-{case}-{profile}.png")


def render(check):
    paper = paper_tables()
    seeds = read_csv(RESULTS / "seeds.csv", SEED_FIELDS)
    if not seeds:
        sys.exit("results/seeds.csv: missing or empty (run `scripts/results.py collect OUT_DIR ...` first)")
    groups = group(seeds)
    repro, verdicts = reproduction_md(groups, paper)
    path = DOCS / "results.md"
    text = path.read_text()
    new = replace_block(text, "verdict", verdict_md(verdicts))
    new = replace_block(new, "reproduction", repro)
    new = replace_block(new, "ablation", ablation_md(groups))
    new = replace_block(new, "trials", trials_md(groups))
    if check:
        if new != text:
            sys.exit("docs/results.md is stale: run `scripts/results.py render`")
        print("docs/results.md follows from results/")
        return
    path.write_text(new)
    curves_figures(read_csv(RESULTS / "curves.csv", CURVE_FIELDS), paper)
    trials_figure(groups)
    print("docs/results.md and docs/figures/{curves-*,trials}.png written from results/")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["collect"] and len(args) > 1:
        collect([pathlib.Path(a) for a in args[1:]])
    elif args[:1] == ["render"] and args[1:] in ([], ["--check"]):
        render(args[1:] == ["--check"])
    else:
        sys.exit(__doc__)
