#!/usr/bin/env python3
"""Every test docs/requirements.md cites exists (.ci/run): in its "how verified" cells, each
`path.rs` names a file of the repository, each `path.rs::name` or `module::tests::name` a
function `name` (in that file when the path is given), and each bare snake_case name of five
words or more a function somewhere in the crates. Exit 1, naming each stale reference."""
import pathlib, re, sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SKIP = {"target", "vendor", ".git", "out"}
sources = [p for p in ROOT.rglob("*.rs") if not SKIP & set(p.relative_to(ROOT).parts)]
sources += [p for p in ROOT.rglob("*.c") if not SKIP & set(p.relative_to(ROOT).parts)]
text = {p: p.read_text(errors="replace") for p in sources}
FN = lambda name: re.compile(r"\b(fn|void)\s+" + re.escape(name) + r"\s*[(<]")


def files_named(path):
    """Repository files whose path ends with `path` (a path from the root, or a shorter tail)."""
    return [p for p in sources if str(p.relative_to(ROOT)).endswith(path)]


def has_fn(name, files):
    return any(FN(name).search(text[p]) for p in files)


def check(cell):
    stale = []
    for tok in re.findall(r"`([^`]+)`", cell):
        tok = tok.strip()
        m = re.fullmatch(r"([\w/.-]+\.(?:rs|c))(?:::(\w+|\*))?", tok)
        if m:
            path, name = m.groups()
            files = files_named(path)
            if not files:
                stale.append(f"{tok}: no file {path}")
            elif name and name != "*" and not has_fn(name, files):
                stale.append(f"{tok}: no fn {name} in {path}")
            continue
        m = re.fullmatch(r"(?:\w+::)+(\w+)", tok)
        if m and re.search(r"::tests?::|::regressions::", tok) and m.group(1) != "*":
            if not has_fn(m.group(1), sources):
                stale.append(f"{tok}: no fn {m.group(1)}")
            continue
        if re.fullmatch(r"[a-z0-9]+(?:_[a-z0-9]+){4,}", tok) and not has_fn(tok, sources):
            stale.append(f"{tok}: no fn {tok}")
    return stale


def main():
    stale, rows = [], 0
    for line in (ROOT / "docs/requirements.md").read_text().splitlines():
        cells = line.split(" | ")
        if not re.match(r"\| [A-Z]+-\d+ ", line) or len(cells) < 3:
            continue
        rows += 1
        stale += [f"{cells[0][2:]}: {s}" for s in check(cells[-1])]
    for s in stale:
        print(f"docs/requirements.md: {s}", file=sys.stderr)
    print(f"docs/requirements.md: {rows} requirements, {'every cited test exists' if not stale else f'{len(stale)} stale references'}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
