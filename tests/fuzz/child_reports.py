#!/usr/bin/env python3
"""Sorts the sanitizer reports in a fuzzing log by where they happened.

A target whose inputs are first read by a throw-away child (the dataset reader) has reports
that are not the fuzzer's findings: the child dies of them and the input is refused, which is
what it is for when the fault is libhdf5's. The same containment would hide a fault in fdp's
own code. So every ASan report is attributed to the first stack frame outside the sanitizer
runtime and libc: a frame in libhdf5 is the library's (contained), a frame in the target binary
is fdp's (a finding). Every UBSan report is fdp's (libhdf5 is not instrumented).

  child_reports.py BINARY LOG...    prints one line per kind and place; exits 1 on a finding
  child_reports.py --self-test BINARY   checks the sorting on made-up reports against BINARY
"""
import collections
import re
import subprocess
import sys

REPORT = re.compile(r"==\d+==ERROR: AddressSanitizer: ([\w-]+)")
FRAME = re.compile(r"^\s*#\d+ 0x[0-9a-f]+ .*\((\S+)\+(0x[0-9a-f]+)\)")
UBSAN = re.compile(r": runtime error: ")
RUNTIME = ("__interceptor_", "__asan", "__sanitizer", "__lsan", "__ubsan", "__ieee754")


def reports(paths):
    """(kind, [(module, offset), ...]) for every ASan report; the number of UBSan reports."""
    out, ubsan = [], 0
    for path in paths:
        current = None
        with open(path, errors="replace") as f:
            for line in f:
                if UBSAN.search(line):
                    ubsan += 1
                m = REPORT.search(line)
                if m:
                    current = (m.group(1), [])
                    out.append(current)
                    continue
                if current is None:
                    continue
                fm = FRAME.match(line)
                if fm:
                    current[1].append((fm.group(1), fm.group(2)))
                elif current[1]:
                    current = None  # the first stack ended
    return out, ubsan


def symbolize(binary, offsets):
    """offset -> 'function file:line' for frames in the target binary (llvm-symbolizer)."""
    if not offsets:
        return {}
    offsets = sorted(offsets)
    text = subprocess.run(["llvm-symbolizer", "--obj=" + binary], input="\n".join(offsets) + "\n",
                          capture_output=True, text=True, check=True).stdout
    blocks = [b.split("\n") for b in text.strip().split("\n\n")]
    if len(blocks) != len(offsets):
        sys.exit(f"child_reports: llvm-symbolizer answered {len(blocks)} of {len(offsets)} frames")
    return {o: f"{b[0]} {b[1] if len(b) > 1 else ''}".strip() for o, b in zip(offsets, blocks)}


def classify(binary, logs):
    """Prints the places; returns (ASan reports in fdp code, UBSan reports)."""
    found, ubsan = reports(logs)
    names = symbolize(binary, {o for _, fr in found for mod, o in fr if mod == binary})
    places = collections.Counter()
    findings = 0
    for kind, frames in found:
        place = "no frame"
        for mod, off in frames:
            if mod == binary:
                name = names[off]
                # fdp's code is built with -g: a frame of the binary without a source line is the
                # sanitizer runtime's (its interceptors symbolize as the libc names they replace:
                # "strdup ??:0:0", "operator new(unsigned long) ??:0:0").
                if name.startswith(RUNTIME) or name.rsplit(" ", 1)[-1].startswith("??"):
                    continue
                place, findings = f"fdp: {name}", findings + 1
            elif "libhdf5" in mod:
                place = "libhdf5 (contained)"
            elif "/libc.so" in mod or "/libm.so" in mod or "/libstdc++" in mod:
                continue
            else:
                place = mod
            break
        places[(kind, place)] += 1
    for (kind, place), n in sorted(places.items(), key=lambda kv: -kv[1]):
        print(f"{n:8d}  {kind:28s} {place}")
    print(f"{len(found)} ASan reports, {findings} in fdp code; {ubsan} UBSan reports")
    return findings, ubsan


def self_test(binary):
    """Made-up reports with real addresses of BINARY: a fault under libhdf5 is contained (also
    through an interceptor named as libc's), one whose first frame past an interceptor is the
    fuzz target's entry point is a finding."""
    import os
    import tempfile

    def address(symbol):
        nm = subprocess.run(["nm", "--defined-only", binary], capture_output=True, text=True,
                            check=True).stdout
        for line in nm.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[2] == symbol:
                return hex(int(parts[0], 16) + 1)
        sys.exit(f"child_reports: {binary} has no symbol {symbol}")

    entry, memcpy = address("LLVMFuzzerTestOneInput"), address("__interceptor_memcpy")
    strdup = address("strdup")  # the interceptor under its libc name
    hdf5 = "/lib/x86_64-linux-gnu/libhdf5_serial.so.103"

    def log(frames, extra=""):
        lines = ["==1==ERROR: AddressSanitizer: heap-use-after-free on address 0x1 at pc 0x2"]
        lines += [f"    #{i} 0x7f00 ({m}+{o}) (BuildId: 00)" for i, (m, o) in enumerate(frames)]
        return "\n".join(lines + ["", extra, ""])

    cases = [(log([(binary, memcpy), (hdf5, "0x190f18"), (binary, entry)]), (0, 0)),
             (log([(binary, memcpy), (binary, entry), (hdf5, "0x190f18")]), (1, 0)),
             (log([(binary, strdup), (hdf5, "0x190f18"), (binary, entry)]), (0, 0)),
             (log([(hdf5, "0x10")], "x.cc:3:5: runtime error: signed integer overflow"), (0, 1))]
    for text, expected in cases:
        with tempfile.NamedTemporaryFile("w", suffix=".log", delete=False) as f:
            f.write(text)
        try:
            got = classify(binary, [f.name])
        finally:
            os.unlink(f.name)
        if got != expected:
            sys.exit(f"child_reports: self-test: {got} for {expected}:\n{text}")
    print("child_reports: self-test passed")


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--self-test":
        self_test(sys.argv[2])
        return
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    findings, ubsan = classify(sys.argv[1], sys.argv[2:])
    sys.exit(1 if findings or ubsan else 0)


if __name__ == "__main__":
    main()
