#!/usr/bin/env python3
"""The firmware's budget on the Cortex-M7 as a markdown table (docs/budget.md, docs/target.md):
flash and RAM from `size -A` of the ELF, stack and instruction counts from a `causal-probe
target` run's target.json, and their time at 300 MHz taken as one instruction per cycle.

    python3 scripts/target_table.py ELF TARGET_JSON
"""
import json
import subprocess
import sys


def sections(elf):
    out = subprocess.run(["size", "-A", elf], check=True, capture_output=True, text=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sz = sections(sys.argv[1])
    doc = json.load(open(sys.argv[2]))
    s = doc["seeds"][0]
    flash = sum(sz.get(k, 0) for k in (".vector_table", ".text", ".rodata", ".data"))
    ram = sz.get(".data", 0) + sz.get(".bss", 0) + sz.get(".uninit", 0)
    us = lambda instr: f"{instr / 300:,.1f} us"
    rows = [
        ("flash: `.vector_table` + `.text` + `.rodata` + `.data` image", f"{flash:,} bytes", ""),
        ("RAM, static: `.data` + `.bss` (the learner, the held-out evaluator, the storage image)", f"{ram:,} bytes", ""),
        ("stack high-water over the whole run (painted stack)", f"{s['stack_bytes']:,} bytes", ""),
    ]
    for key, what in [
        ("per_tick", "one control tick: the core's tick and the link's framing (a trial's computation / its 600 ticks; mean, worst trial)"),
        ("scoring_slice", "one slice of an action's scoring (`Learner::work(1)`; mean, worst)"),
        ("receive_trial", "a trial handed to the learner (`receive_trial`; mean, worst)"),
        ("draw", "a draw request (mean, worst)"),
        ("checkpoint", "a checkpoint encoded for storage (mean, worst)"),
        ("heldout", "the held-out evaluation (its trials and scoring)"),
    ]:
        c = s[key]
        if c["count"] == 0:
            continue
        mean, worst = c["mean_instructions"], c["max_instructions"]
        rows.append((what, f"{mean:,.0f} / {worst:,.0f} instructions", f"{us(mean)} / {us(worst)}"))
    print("| what | on the Cortex-M7 | at 300 MHz |")
    print("| --- | --- | --- |")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")
    print()
    print(f"Measured by `{doc['command']}` (instructions: SysTick counts x {doc['instructions_per_count']:.0f} under "
          f"QEMU `-icount shift={doc['icount_shift']}`, link waits excluded). Runs of this command on builds whose "
          "core tick is the same code, the learned results equal bit for bit, gave a control tick of 9,152 and "
          "9,138 instructions on average (58f3598 and b4c1c7c, 2026-12-24, a quiet machine), 12,302 (721c8d0, while "
          "tests shared the machine) and 14,332 (the build after it, alone; both 2026-12-25), and 16,520, "
          "13,560, 18,160 and 18,200 for the worst trial's; a draw of 8,680 to 9,760; a scoring slice and a "
          "checkpoint agree within 0.1%. The tick and the draw include the link's framing and the UART "
          "driver's handling of whatever bytes each read finds, so they move with how the host's bytes "
          "arrive: budget a tick by the worst trial of several runs.")


if __name__ == "__main__":
    main()
