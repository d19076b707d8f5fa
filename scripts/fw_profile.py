#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Instructions per function of a firmware run under QEMU, from its execution log.

QEMU's `-d in_asm,exec,nochain` logs every translated block's instructions (in_asm) and, with
chaining off, every execution of a block (exec: "Trace ... [..../PC/....]"). Executions times
the block's length, summed over the blocks of each function (arm-none-eabi-nm), is about the
instructions each function ran: every execution is counted, not sampled, but not exactly. Under
-icount QEMU stops a block at a device access it did not expect and re-runs the rest in new
blocks: the block that started is still counted whole, so code that polls or writes device
registers (the UART's TXE poll, the interrupts) is overcounted; and a block translated again at
the same address with another length is counted with the last one. For the codec and the
filter, which touch no device, the counts are the instructions they ran.

Usage: fw_profile.py LOG ELF [--ticks N] [--top K]
  LOG    the QEMU log (a file or a FIFO that QEMU writes while this reads)
  ELF    the image that ran (for its symbols)
  --ticks N  divide by N (the ticks of the run) to print instructions per tick
  --top K    the K costliest functions (default 25)
Only blocks in the image's flash (0x08000000-) are counted; interrupts and waits are counted
with the functions that run them (SysTick_Handler, USART1_IRQHandler, main's wfi loop).
"""

import argparse
import bisect
import collections
import re
import subprocess
import sys


def symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", "-C", "-S", "--defined-only", elf], check=True,
                         capture_output=True, text=True).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in "TtWw":
            syms.append((int(parts[0], 16), int(parts[1], 16), parts[3].strip()))
    syms.sort()
    return syms


def profile(log):
    block_length = {}
    executions = collections.Counter()
    current = None
    trace = re.compile(r"/([0-9a-f]{8})/")
    with open(log, errors="replace") as f:
        for line in f:
            if line.startswith("Trace"):
                m = trace.search(line)
                if m:
                    executions[int(m.group(1), 16)] += 1
            elif line.startswith("0x"):
                address = int(line.split(":", 1)[0], 16)
                if current is None:
                    current = address
                    block_length[current] = 0
                block_length[current] += 1
            else:
                current = None  # "IN: ..." or a blank line: the next block starts
    return block_length, executions


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("elf")
    ap.add_argument("--ticks", type=int, default=1)
    ap.add_argument("--top", type=int, default=25)
    a = ap.parse_args()
    if a.ticks < 1:
        sys.exit(f"fw_profile: --ticks must be at least 1, got {a.ticks}")
    syms = symbols(a.elf)
    starts = [s[0] for s in syms]
    block_length, executions = profile(a.log)
    if not executions:
        sys.exit(f"fw_profile: no executed blocks in '{a.log}' (was QEMU run with -d in_asm,exec,nochain?)")
    per_function = collections.Counter()
    for address, n in executions.items():
        i = bisect.bisect_right(starts, address) - 1
        inside = i >= 0 and address < syms[i][0] + syms[i][1]
        per_function[syms[i][2] if inside else f"{address:#010x}"] += n * block_length.get(address, 0)
    total = sum(per_function.values())
    if not any(not name.startswith("0x") for name in per_function):
        sys.exit(f"fw_profile: no executed block lies in a function of '{a.elf}' (another image ran?)")
    print(f"profile: {total} instructions executed, {total / a.ticks:.0f} per tick over {a.ticks} ticks "
          f"(waits and interrupts included)")
    print(f"{'per tick':>10} {'share':>7}  function")
    for name, n in per_function.most_common(a.top):
        print(f"{n / a.ticks:>10.1f} {100.0 * n / total:>6.1f}%  {name[:110]}")


if __name__ == "__main__":
    main()
