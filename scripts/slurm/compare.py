#!/usr/bin/env python3
"""Compares two reproduction folders by the rule of X-3 (docs/results-format.md, "Shards and
their merge"): the same files; each byte for byte, except results.json without its
`provenance` block and its `seconds` and `checksum` lines, and results.md without its last
line (`Wall time: ...`). Exits 1 naming the first file that differs.

    python3 scripts/slurm/compare.py MERGED_DIR SINGLE_RUN_DIR
"""
import sys
from pathlib import Path


def comparable(path: Path) -> bytes:
    data = path.read_bytes()
    if path.name == "results.json":
        kept, in_provenance = [], False
        for line in data.decode().split("\n"):
            in_provenance |= line.startswith('  "provenance": {')
            drop = in_provenance or line.lstrip().startswith('"seconds": ') or line.startswith('  "checksum": ')
            if in_provenance and line == "  },":
                in_provenance = False
            if not drop:
                kept.append(line)
        if in_provenance or len(kept) < 100:
            sys.exit(f"{path}: not a results.json of this program")
        return "\n".join(kept).encode()
    if path.name == "results.md":
        rest, _, last = data.decode().rstrip("\n").rpartition("\n")
        if not last.startswith("Wall time: "):
            sys.exit(f"{path}: its last line is not the wall time: {last!r}")
        return rest.encode()
    return data


def files(root: Path) -> list:
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.is_file())


def main() -> None:
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = Path(sys.argv[1]), Path(sys.argv[2])
    fa, fb = files(a), files(b)
    if fa != fb:
        sys.exit(f"{a} and {b} hold other files: only in {a}: {sorted(set(fa) - set(fb))}; only in {b}: {sorted(set(fb) - set(fa))}")
    for name in fa:
        if comparable(a / name) != comparable(b / name):
            sys.exit(f"{a / name} differs from {b / name}")
    print(f"{len(fa)} files equal ({a} vs {b}; X-3: all but results.json's provenance, seconds and checksum lines and results.md's wall-time line byte for byte)")


if __name__ == "__main__":
    main()
