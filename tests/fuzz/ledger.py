#!/usr/bin/env python3
"""Counts a fuzz target's executions across campaigns, by the code they ran.

A target that must run 1,000,000 executions at a few dozen a second takes several campaigns
(several sessions) to get there. Their counts add up only while the code under test is the same,
so each campaign is recorded in docs/fuzz_ledger.tsv under a key that names that code: a hash of
every source and header the fuzz binary was compiled from (what ninja's records say it read,
under the source tree, for the object files the linker took), of the compiler's version and of
the sanitizer flags. A change to any of them starts the count again; the libFuzzer and ASan
options of each campaign are recorded but do not enter the key (they steer the search, not the
code).

  ledger.py key BUILD SOURCE TARGET FLAGS [--commit C]   the key (C: the files as in commit C)
  ledger.py add LEDGER KEY TARGET EXECUTIONS SECONDS RESULT DATE COMMIT OPTIONS
  ledger.py total LEDGER KEY TARGET    executions on KEY (ok campaigns); exit 1 if one failed
  ledger.py --self-test
"""
import hashlib
import os
import subprocess
import sys
import tempfile

FIELDS = ["target", "code", "executions", "seconds", "result", "date", "commit", "options"]


def defined_symbols(path, strong_only):
    """Global symbols PATH defines (nm); strong_only leaves out weak ones (inline functions and
    template instances, which every object that uses them defines)."""
    out = subprocess.run(["nm", "--defined-only", "-g", path], check=True, capture_output=True,
                         text=True).stdout.splitlines()
    keep = set("TDBRGSC") if strong_only else None
    return {f[2] for f in (line.split() for line in out)
            if len(f) == 3 and (keep is None or f[1] in keep)}


def source_files(build, source, target):
    """Paths (relative to SOURCE) of every file under SOURCE the target's binary was built from:
    the sources and headers of each object file the linker took (one defining a strong symbol
    the binary has; a library's other members are left out), and every .proto input."""
    binary = f"tests/fuzz/fuzz_{target}"
    inputs = subprocess.run(["ninja", "-C", build, "-t", "inputs", binary], check=True,
                            capture_output=True, text=True).stdout.split()
    if not os.path.exists(os.path.join(build, binary)):
        sys.exit(f"ledger: {binary} is not built in {build}")
    linked_symbols = defined_symbols(os.path.join(build, binary), strong_only=False)
    objects = []
    for p in inputs:
        if p.endswith(".o"):
            mine = defined_symbols(os.path.join(build, p), strong_only=True)
            if not mine or mine & linked_symbols:
                objects.append(p)
    deps = subprocess.run(["ninja", "-C", build, "-t", "deps"] + objects, check=True,
                          capture_output=True, text=True).stdout.splitlines()
    files = set(p for p in inputs if p.endswith(".proto"))
    files.update(line.strip() for line in deps if line.startswith("    "))
    root = os.path.realpath(source) + os.sep
    rel = set()
    for p in files:
        full = os.path.realpath(p if os.path.isabs(p) else os.path.join(build, p))
        if full.startswith(root):
            rel.add(full[len(root):])
    if not any(r.startswith("tests/fuzz/") for r in rel):
        sys.exit(f"ledger: ninja in {build} records no source of {binary}")
    return sorted(rel)


def key(build, source, target, flags, commit=None):
    h = hashlib.sha256()
    for rel in source_files(build, source, target):
        if commit:
            got = subprocess.run(["git", "-C", source, "show", f"{commit}:{rel}"],
                                 capture_output=True)
            data = got.stdout if got.returncode == 0 else b"(absent)"
        else:
            with open(os.path.join(source, rel), "rb") as f:
                data = f.read()
        h.update(rel.encode() + b"\0" + hashlib.sha256(data).digest())
    try:
        compiler = subprocess.run(["clang++", "--version"], capture_output=True, text=True).stdout
    except OSError:
        compiler = ""
    h.update(b"compiler\0" + (compiler.splitlines()[0].encode() if compiler else b"none"))
    h.update(b"flags\0" + flags.encode())
    return h.hexdigest()[:16]


def rows(path):
    if not os.path.exists(path):
        return []
    out = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if n == 1 or not line:
                continue
            cells = line.split("\t")
            if len(cells) != len(FIELDS):
                sys.exit(f"ledger: {path}:{n} has {len(cells)} fields, not {len(FIELDS)}")
            out.append(dict(zip(FIELDS, cells)))
    return out


def add(path, values):
    if len(values) != len(FIELDS):
        sys.exit(f"ledger: add takes {len(FIELDS)} values, got {len(values)}")
    row = dict(zip(FIELDS, values))
    for name in ("executions", "seconds"):
        if not row[name].isdigit():
            sys.exit(f"ledger: {name} must be a whole number, got {row[name]!r}")
    if any("\t" in v or "\n" in v for v in values):
        sys.exit("ledger: a value holds a tab or a newline")
    existing = rows(path)
    # Written whole to a temporary file and renamed: a campaign's row is never half there.
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), prefix=".ledger")
    with os.fdopen(fd, "w") as f:
        f.write("\t".join(FIELDS) + "\n")
        for r in existing + [row]:
            f.write("\t".join(r[k] for k in FIELDS) + "\n")
    os.replace(tmp, path)


def total(path, code, target):
    """(executions of the ok campaigns on this code, whether any campaign on it failed)."""
    mine = [r for r in rows(path) if r["code"] == code and r["target"] == target]
    failed = any(not r["result"].startswith("ok") for r in mine)
    return sum(int(r["executions"]) for r in mine if r["result"].startswith("ok")), failed


def self_test():
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "ledger.tsv")
        assert total(path, "k1", "t") == (0, False)
        add(path, ["t", "k1", "100", "5", "ok", "2026-12-22", "abc", "-runs=100"])
        add(path, ["t", "k1", "250", "9", "ok; children's reports: 3", "2026-12-22", "abd", ""])
        add(path, ["t", "k2", "999", "9", "ok", "2026-12-22", "abe", ""])
        add(path, ["u", "k1", "7", "1", "ok", "2026-12-22", "abe", ""])
        assert total(path, "k1", "t") == (350, False), total(path, "k1", "t")
        add(path, ["t", "k1", "40", "2", "**failed**", "2026-12-22", "abf", ""])
        assert total(path, "k1", "t") == (350, True)
        assert total(path, "k2", "t") == (999, False)
        assert len(rows(path)) == 5
        for bad in (["t", "k", "1e3", "1", "ok", "d", "c", ""], ["t", "k", "1", "1", "o\tk", "d", "c", ""]):
            try:
                add(path, bad)
            except SystemExit:
                pass
            else:
                raise AssertionError(f"accepted {bad}")
        assert len(rows(path)) == 5
        key_self_test(d)
    print("ledger self-test ok")


def key_self_test(d):
    """key() on a real ninja build: a change to a header of a linked object or to the flags
    changes it; one to a file the binary does not contain (unused.h, or the header of a library
    member the linker left out) does not."""
    src = os.path.join(d, "src")
    os.makedirs(os.path.join(src, "tests", "fuzz"))
    os.makedirs(os.path.join(src, "build"))
    files = {"h.h": "#define X 0\n", "unused.h": "", "used.h": "#define U 1\n",
             "left.h": "#define L 1\n",
             "used.c": '#include "used.h"\nint used(void) { return U; }\n',
             "left.c": '#include "left.h"\nint left(void) { return L; }\n',
             "tests/fuzz/t_fuzz.c":
                 '#include "../../h.h"\nint used(void);\nint main(void) { return X + used(); }\n',
             "build/build.ninja": "rule cc\n  command = cc -MD -MF $out.d -c $in -o $out\n"
             "  depfile = $out.d\n  deps = gcc\nrule ar\n  command = ar rcs $out $in\n"
             "rule link\n  command = cc $in -o $out\n"
             "build t.o: cc ../tests/fuzz/t_fuzz.c\nbuild used.o: cc ../used.c\n"
             "build left.o: cc ../left.c\nbuild lib.a: ar used.o left.o\n"
             "build tests/fuzz/fuzz_t: link t.o lib.a\n"}
    for rel, text in files.items():
        with open(os.path.join(src, rel), "w") as f:
            f.write(text)
    build = os.path.join(src, "build")
    subprocess.run(["ninja", "-C", build], check=True, capture_output=True)
    got = source_files(build, src, "t")
    assert got == ["h.h", "tests/fuzz/t_fuzz.c", "used.c", "used.h"], got
    k = key(build, src, "t", "-g")
    assert key(build, src, "t", "-g") == k
    assert key(build, src, "t", "-g -O1") != k
    for rel in ("unused.h", "left.h"):
        with open(os.path.join(src, rel), "w") as f:
            f.write("/* changed */\n")
        assert key(build, src, "t", "-g") == k, f"{rel}, not in the binary, changed its key"
    for rel in ("used.h", "h.h"):
        with open(os.path.join(src, rel), "a") as f:
            f.write("/* changed */\n")
        k2 = key(build, src, "t", "-g")
        assert k2 != k, f"{rel}, in the binary, did not change its key"
        k = k2


def main(argv):
    if argv[1:] == ["--self-test"]:
        return self_test()
    cmd, args = argv[1], argv[2:]
    if cmd == "key" and len(args) in (4, 6):
        commit = args[5] if len(args) == 6 and args[4] == "--commit" else None
        print(key(*args[:4], commit=commit))
    elif cmd == "add" and len(args) == 1 + len(FIELDS):
        ledger, code, target, *rest = args
        add(ledger, [target, code] + rest)
    elif cmd == "total" and len(args) == 3:
        n, failed = total(*args)
        print(n)
        return 1 if failed else 0
    else:
        sys.exit(__doc__)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
