#!/usr/bin/env python3
"""Whether two output folders of causal-probe hold the same results, bit for bit: every field
of results.json but wall times and provenance (command, commit, time) and the checksum over
them, and history.csv byte for byte. Floats are compared as JSON text, which the writer prints
exactly (round-trip). Exit 0 when equal, 1 with the first differences listed.

With --except-faults the fault counters are left out too (results.json's `faults` objects,
history.csv's fault columns): for a run with faults injected against one without. With
--except-failure-text a stopped seed's `last` (the latest failed trial's reason, in the
harness's words) is left out: the firmware reports a failure's kind, not that text. With
--except-kinds each seed's `heldout_kinds` and `heldout_gap_kinds` are left out: the harness
counts the kinds of its held-out series, the firmware's report carries labels only (`target`
writes none).

    python3 scripts/same_results.py [--except-faults] [--except-failure-text] [--except-kinds] OUT_A OUT_B
"""
import csv
import io
import json
import sys
from pathlib import Path

IGNORED = {"seconds", "provenance", "checksum"}
# history.csv's fault counter columns (FaultCounts), and the count of failed actions.
FAULT_COLUMNS = {"failed", "sensor_lost", "actuator_fault", "timeout", "out_of_range", "non_finite", "other",
                 "bridged", "retries", "failed_trials"}


def strip(v, ignored):
    if isinstance(v, dict):
        return {k: strip(x, ignored) for k, x in v.items() if k not in ignored}
    if isinstance(v, list):
        return [strip(x, ignored) for x in v]
    return v


def history(path, except_faults):
    text = path.read_text()
    if not except_faults:
        return text
    rows = list(csv.DictReader(io.StringIO(text)))
    return [{k: v for k, v in r.items() if k not in FAULT_COLUMNS} for r in rows]


def differences(a, b, path=""):
    if type(a) is not type(b):
        yield f"{path}: {a!r} != {b!r}"
    elif isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                yield f"{path}.{k}: only in {'the first' if k in a else 'the second'}"
            else:
                yield from differences(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        if len(a) != len(b):
            yield f"{path}: {len(a)} entries != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            yield from differences(x, y, f"{path}[{i}]")
    elif a != b:
        yield f"{path}: {a!r} != {b!r}"


def main():
    args = sys.argv[1:]
    except_faults = "--except-faults" in args
    except_text = "--except-failure-text" in args
    except_kinds = "--except-kinds" in args
    args = [x for x in args if x not in ("--except-faults", "--except-failure-text", "--except-kinds")]
    if len(args) != 2:
        sys.exit(__doc__)
    a, b = Path(args[0]), Path(args[1])
    ignored = IGNORED | ({"faults"} if except_faults else set())

    def load(d):
        doc = json.loads((d / "results.json").read_text(), parse_float=str)
        for run in doc.get("runs", []):
            if except_kinds:
                run.pop("heldout_kinds", None)
                run.pop("heldout_gap_kinds", None)
            for stop in run["stop"].values() if except_text and isinstance(run.get("stop"), dict) else []:
                stop.pop("last", None)
        return strip(doc, ignored)

    diffs = list(differences(load(a), load(b)))
    if history(a / "history.csv", except_faults) != history(b / "history.csv", except_faults):
        diffs.append("history.csv differs")
    if diffs:
        print(f"{a} and {b} differ:", *diffs[:20], sep="\n  ")
        sys.exit(1)
    what = "but wall times, provenance" + (", fault counts" if except_faults else "") + (
        ", a stopped seed's failure text" if except_text else "") + (", held-out kinds" if except_kinds else "")
    print(f"{a} and {b}: the same results, bit for bit (results.json {what}; history.csv)")


if __name__ == "__main__":
    main()
