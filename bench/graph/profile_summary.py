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


def breakdown(header, key, keep, rows):
    """A table of the samples `keep` accepts, summed by `key`, the `rows` largest."""
    total_by = collections.Counter()
    for pid, tid, comm, period, sym, dso in samples:
        name = process(pid, comm)
        if keep(name):
            total_by[key(name, comm, sym, dso)] += period
    print(f"\n| {header} | % of all CPU time |\n|---|" + "---|" * header.count("|") + "---|")
    for k, p in total_by.most_common(rows):
        print("| " + " | ".join(k) + f" | {pct(p)} |")


in_graph = lambda name: name in graph
breakdown("process | thread", lambda n, comm, sym, dso: (n, comm), in_graph, 16)
breakdown("process | library (leaf frame)", lambda n, comm, sym, dso: (n, dso), in_graph, 16)
for proc in ("fdp_router", "fdp_actor"):
    breakdown(f"{proc}: leaf function | library", lambda n, comm, sym, dso: (f"`{sym[:70]}`", dso),
              lambda name, proc=proc: name == proc, 12)
