#!/usr/bin/env python3
"""Builds the reproduction tables of docs/results.md from the per-row `results.json` files of
one or more `causal-probe reproduce` output folders (default out/reproduce), and copies the
reward-curve figures and one clustered-series figure per case into docs/figures/.
Usage: scripts/finalize_results.py [OUT_DIR ...]"""
import csv, json, re, shutil, sys, pathlib

# The paper's Tables 2-4, from the one data file the program reads too.
PAPER = {}
with open(pathlib.Path(__file__).resolve().parent.parent / "assets" / "paper_tables.csv") as f:
    for row in csv.DictReader(f):
        PAPER.setdefault(row["case"], {})[int(row["actions"])] = (
            float(row["reward"]), float(row["f1"]), float(row["silhouette"]))
PROFILES = {
    "default": "default profile (1 mm sensor, options beyond the paper)",
    "rescore": "default profile + `--rescore 2` (measured, not the default)",
    "paper": "paper-faithful profile (exact positions, the paper's method)",
}
outs = [pathlib.Path(p) for p in (sys.argv[1:] or ["out/reproduce"])]
docs = pathlib.Path(__file__).resolve().parent.parent / "docs"
figs = docs / "figures"
figs.mkdir(exist_ok=True)
rows = {}
for out in outs:
    for f in out.glob("*-*-*/results.json"):
        case, profile, actions = f.parent.name.split("-")
        d = json.load(open(f))
        rows[(case, profile, int(actions))] = (d["summary"], f.parent)
    for png in out.glob("curves-*.png"):
        shutil.copy(png, figs / png.name)
lines = []
total_s = 0.0
for case in ["mass", "friction", "gravity"]:
    for profile in ["default", "rescore", "paper"]:
        keys = sorted(a for (c, p, a) in rows if c == case and p == profile)
        if not keys:
            continue
        lines.append(f"### {case}: {PROFILES[profile]}\n")
        lines.append("| actions | paper R | paper F | paper S | R | F | S | last-iter mean R | held-out R | F | S | seeds |")
        lines.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for a in keys:
            s, _ = rows[(case, profile, a)]
            total_s += s["seconds"]
            p = tuple(f"{v:.3f}" for v in PAPER[case][a]) if a in PAPER[case] else ("-", "-", "-")
            r, f_, si = s["final_rfs"]; m = s["last_iteration_mean_rfs"][0]; hr, hf, hs = s["heldout_rfs"]
            lines.append(f"| {a} | {p[0]} | {p[1]} | {p[2]} | {r:.3f} | {f_:.3f} | {si:.3f} | {m:.3f} | {hr:.3f} | {hf:.3f} | {hs:.3f} | {s['seeds']} |")
        lines.append("")
        curve = figs / f"curves-{case}-{profile}.png"
        if curve.exists():
            lines.append(f"![{case} {profile}](figures/{curve.name})\n")
    src = next((d / "clustered_series.png" for (c, p, a), (_, d) in sorted(rows.items()) if c == case and p == "default"), None)
    if src and src.exists():
        shutil.copy(src, figs / f"series-{case}.png")
        lines.append(f"![{case}: a learned action's clustered held-out series](figures/series-{case}.png)\n")
lines.append(f"Sum of the runs' wall times: {total_s / 60:.0f} min on this 2-core machine.")
md = "\n".join(lines)
text = (docs / "results.md").read_text()
start, end = "<!-- reproduction -->", "<!-- /reproduction -->"
block = f"{start}\n{md}\n{end}"
if "__REPRODUCTION__" in text:
    text = text.replace("__REPRODUCTION__", block)
else:
    text = re.sub(re.escape(start) + ".*?" + re.escape(end), lambda _: block, text, flags=re.S)
(docs / "results.md").write_text(text)
print(md)

# The ablation table (scripts/ablation.sh writes out/ablation/<case>-<actions>-<variant>/).
VARIANTS = [
    ("paper", "paper's method"),
    ("keep-best", "+ keep the best action so far (`keep_best`)"),
    ("hold", "+ no CEM update when every action tied (`hold_when_uninformative`)"),
    ("first-40", "+ 40 actions in the uniform first iteration (`first_actions`)"),
    ("rescore-2", "+ the best 2 actions of each iteration scored again on fresh environments (`rescore`)"),
    ("all", "keep-best + hold + first-40 (the default profile)"),
    ("all-rescore-2", "keep-best + hold + first-40 + rescore 2 (not the default)"),
]
abl = pathlib.Path("out/ablation")
groups = {}
for p in (sorted(abl.glob("*-*-*")) if abl.exists() else []):
    if (p / "results.json").exists():
        case, actions, variant = p.name.split("-", 2)
        groups.setdefault((case, int(actions)), {})[variant] = p
if groups:
    out = []
    for (case, actions), found in sorted(groups.items(), key=lambda kv: (["mass", "friction", "gravity"].index(kv[0][0]), kv[0][1])):
        seeds = {json.load(open(p / "results.json"))["summary"]["seeds"] for p in found.values()}
        out.append(f"**{case}, {actions} actions per iteration, {'/'.join(str(x) for x in sorted(seeds))} seeds**\n")
        out.append("| variant | final R | F | S | last-iteration mean R | held-out R | F | S | rollouts |")
        out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for key, label in VARIANTS:
            if key not in found:
                continue
            s = json.load(open(found[key] / "results.json"))["summary"]
            r, f_, si = s["final_rfs"]; m = s["last_iteration_mean_rfs"][0]; hr, hf, hs = s["heldout_rfs"]
            out.append(f"| {label} | {r:.3f} | {f_:.3f} | {si:.3f} | {m:.3f} | {hr:.3f} | {hf:.3f} | {hs:.3f} | {s['rollouts']:,} |")
        out.append("")
    block = "<!-- ablation -->\n" + "\n".join(out) + "<!-- /ablation -->"
    text = (docs / "results.md").read_text()
    if "<!-- ablation -->" in text:
        text = re.sub(r"<!-- ablation -->.*?<!-- /ablation -->", lambda _: block, text, flags=re.S)
        (docs / "results.md").write_text(text)
    print(block)
