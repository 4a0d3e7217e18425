#!/usr/bin/env python3
"""Whether two Cargo.lock files agree on every package they share (name and version), so the
firmware (its own workspace, core/firmware/Cargo.lock) builds the core with the versions the
host's tests ran. Exit 1 naming each package whose versions differ.

    python3 scripts/lock_agree.py Cargo.lock core/firmware/Cargo.lock
"""
import sys
import tomllib


def versions(path):
    with open(path, "rb") as f:
        lock = tomllib.load(f)
    out = {}
    for p in lock.get("package", []):
        out.setdefault(p["name"], set()).add(p["version"])
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = versions(sys.argv[1]), versions(sys.argv[2])
    bad = [f"{n}: {sorted(a[n])} in {sys.argv[1]}, {sorted(b[n])} in {sys.argv[2]}" for n in sorted(set(a) & set(b)) if not b[n] <= a[n]]
    if bad:
        print("the lock files disagree:", *bad, sep="\n  ")
        sys.exit(1)
    print(f"{sys.argv[2]} and {sys.argv[1]} agree on the {len(set(a) & set(b))} packages they share")


if __name__ == "__main__":
    main()
