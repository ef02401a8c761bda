#!/usr/bin/env python3
"""Summarises `perf script -F pid,tid,comm,period,ip,sym,dso` (one line per sample, leaf frame
only) of a system-wide profile: CPU share per process (named by its main thread), per thread
name within the graph's processes, per library, and the leaf functions that cost most in the
router and the actors. Markdown on stdout. Python's standard library only."""
import collections
import re
import sys

LINE = re.compile(r"^\s*(\S.*?)\s+(\d+)/(\d+)\s+(\d+)\s+([0-9a-f]+)\s+(.*?)\s+\((.*)\)\s*$")
samples = []  # (pid, tid, comm, period, sym, dso)
for line in sys.stdin:
    m = LINE.match(line)
    if not m:
        continue
    comm, pid, tid, period, _ip, sym, dso = m.groups()
    samples.append((int(pid), int(tid), comm, int(period), sym, dso.rsplit("/", 1)[-1]))
if not samples:
    sys.exit("profile_summary.py: no samples parsed")

main_name = {}
for pid, tid, comm, *_ in samples:
    if pid == tid:
        main_name[pid] = comm
def process(pid, comm):
    name = main_name.get(pid, comm)
    return "idle" if pid == 0 else name

total = sum(s[3] for s in samples)
def pct(x):
    return f"{100.0 * x / total:.1f}"

by_proc = collections.Counter()
count_proc = collections.defaultdict(set)
for pid, tid, comm, period, sym, dso in samples:
    name = process(pid, comm)
    by_proc[name] += period
    count_proc[name].add(pid)
print(f"\n{len(samples)} samples on all CPUs (2 cores; 'idle' is the kernel's idle loop).\n")
print("| process (main thread's name) | processes | % of all CPU time |\n|---|---|---|")
for name, p in by_proc.most_common(12):
    print(f"| {name} | {len(count_proc[name])} | {pct(p)} |")

graph = ("fdp_router", "fdp_actor", "fdp_bench_graph")
print("\n| process | thread | % of all CPU time |\n|---|---|---|")
threads = collections.Counter()
for pid, tid, comm, period, sym, dso in samples:
    name = process(pid, comm)
    if name in graph:
        threads[(name, comm)] += period
for (name, comm), p in threads.most_common(16):
    print(f"| {name} | {comm} | {pct(p)} |")

print("\n| process | library (leaf frame) | % of all CPU time |\n|---|---|---|")
dsos = collections.Counter()
for pid, tid, comm, period, sym, dso in samples:
    name = process(pid, comm)
    if name in graph:
        dsos[(name, dso)] += period
for (name, dso), p in dsos.most_common(16):
    print(f"| {name} | {dso} | {pct(p)} |")

for proc in ("fdp_router", "fdp_actor"):
    syms = collections.Counter()
    for pid, tid, comm, period, sym, dso in samples:
        if process(pid, comm) == proc:
            syms[(sym, dso)] += period
    print(f"\n| {proc}: leaf function | library | % of all CPU time |\n|---|---|---|")
    for (sym, dso), p in syms.most_common(12):
        print(f"| `{sym[:70]}` | {dso} | {pct(p)} |")
