#!/usr/bin/env python3
"""Tabulates evaluation reports (fdp_learner eval --json) of the experiment scripts.

  results.py table --md OUT.md --json OUT.json --title T [--note N]... \
      --group LABEL R1.json R2.json ... [--group LABEL ...]
      One column per group (a method), one row per task: mean success over the group's reports
      (one per training seed) +- standard error over seeds, and the episodes behind it; a last
      row with the mean over tasks. Every report must be on held-out seeds.
  results.py pool OUT.json R1.json R2.json ...
      One report whose per-task counts are the sums of the inputs' (for plot-success).
  results.py select OUT.json REPORT.json TASK,TASK,...
      The report restricted to the named tasks (one table per group of tasks).
  results.py routing R1.json R2.json ...
      How differently the router weighs the tasks: from each report's mean router weight per
      task (metrics router_weight.TASK.I), the task-level routing information
      H(mean over tasks of w_task) - mean over tasks of H(w_task) in nats (0: every task gets
      the same weights; ln K at most) and the largest mean weight; prints
      "I ± se | max w" over the reports (one per training seed).
  results.py budget RUNS_DIR
      The wall time of every finished run archived in RUNS_DIR (docs/results/runs): a
      Markdown table of seconds summed per kind of run (training by config, steps and
      dataset count; adaptation by mode, steps and replay; evaluations), with run counts.

Python's standard library only (Debian's python3)."""
import json
import math
import os
import sys


def load(path):
    with open(path) as f:
        r = json.load(f)
    if r.get("held_out") is not True:
        sys.exit(f"{path}: not a held-out evaluation (held_out = {r.get('held_out')})")
    return r


def rates(report):
    return {t["task"]: (t["successes"], t["episodes"]) for t in report["tasks"]}


def mean_se(values):
    n = len(values)
    m = sum(values) / n
    if n < 2:
        return m, float("nan")
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return m, math.sqrt(var / n)


def fmt(m, se):
    return f"{100 * m:.1f}" if math.isnan(se) else f"{100 * m:.1f} ± {100 * se:.1f}"


def table(argv):
    md = js = title = None
    notes, groups = [], []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--md":
            md = argv[i + 1]; i += 2
        elif a == "--json":
            js = argv[i + 1]; i += 2
        elif a == "--title":
            title = argv[i + 1]; i += 2
        elif a == "--note":
            notes.append(argv[i + 1]); i += 2
        elif a == "--group":
            groups.append((argv[i + 1], [])); i += 2
        else:
            if not groups:
                sys.exit(f"report {a} before any --group")
            groups[-1][1].append(a); i += 1
    tasks = []
    data = {}
    for label, paths in groups:
        per_seed = [rates(load(p)) for p in paths]
        for r in per_seed:
            for t in r:
                if t not in tasks:
                    tasks.append(t)
        data[label] = per_seed
    out = {"title": title, "notes": notes, "tasks": tasks, "groups": {}}
    lines = [f"# {title}", ""] + [n for n in notes] + ([""] if notes else [])
    lines.append("| task | " + " | ".join(label for label, _ in groups) + " |")
    lines.append("|---|" + "---|" * len(groups))
    for t in tasks:
        row = [t]
        for label, _ in groups:
            vals = [r[t][0] / r[t][1] for r in data[label] if t in r]
            if not vals:
                row.append("–")
                continue
            m, se = mean_se(vals)
            eps = [r[t][1] for r in data[label] if t in r]
            row.append(f"{fmt(m, se)} ({len(vals)}×{eps[0]})")
            out["groups"].setdefault(label, {})[t] = {"mean": m, "se": se, "seeds": len(vals),
                                                      "episodes_per_seed": eps[0]}
        lines.append("| " + " | ".join(row) + " |")
    row = ["**mean over tasks**"]
    for label, _ in groups:
        per_seed_means = [sum(r[t][0] / r[t][1] for t in r) / len(r) for r in data[label]]
        m, se = mean_se(per_seed_means)
        row.append(f"**{fmt(m, se)}**")
        out["groups"].setdefault(label, {})["mean"] = {"mean": m, "se": se,
                                                       "seeds": len(per_seed_means)}
    lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    lines.append("Success rate in % on held-out initial states: mean ± standard error over "
                 "training seeds (seeds × episodes per task in brackets).")
    with open(md + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(js + ".tmp", "w") as f:
        json.dump(finite(out), f, indent=1, allow_nan=False)
    os.replace(md + ".tmp", md)
    os.replace(js + ".tmp", js)
    print("\n".join(lines))


def pool(argv):
    out, paths = argv[0], argv[1:]
    merged = None
    for p in paths:
        r = load(p)
        if merged is None:
            merged = r
            continue
        by = {t["task"]: t for t in merged["tasks"]}
        for t in r["tasks"]:
            m = by.get(t["task"])
            if m is None:
                merged["tasks"].append(t)
                continue
            # Everything per-episode is pooled too, so the report stays consistent (its counts
            # are its episodes', which fdp_learner checks).
            n0 = m["episodes"]
            m["episodes"] += t["episodes"]
            m["successes"] += t["successes"]
            m["success_rate"] = m["successes"] / m["episodes"]
            for key in ("mean_steps", "mean_length"):
                if key in m and key in t and m["episodes"]:
                    m[key] = (m[key] * n0 + t[key] * t["episodes"]) / m["episodes"]
            m["episodes_detail"] = m.get("episodes_detail", []) + t.get("episodes_detail", [])
            for tag, c in t.get("per_tag", {}).items():
                mc = m.setdefault("per_tag", {}).setdefault(tag, {"episodes": 0, "successes": 0})
                mc["episodes"] += c["episodes"]
                mc["successes"] += c["successes"]
            m["not_run"] = m.get("not_run", 0) + t.get("not_run", 0)
    merged["policy_detail"] = f"{len(paths)} training seeds pooled"
    write_json(out, merged)


def select(argv):
    out, path, names = argv[0], argv[1], argv[2].split(",")
    r = load(path)
    by = {t["task"]: t for t in r["tasks"]}
    missing = [n for n in names if n not in by]
    if missing:
        sys.exit(f"{path}: no results for task(s) {', '.join(missing)}")
    r["tasks"] = [by[n] for n in names]
    write_json(out, r)


def routing(argv):
    def entropy(p):
        return -sum(x * math.log(x) for x in p if x > 0)

    infos, peaks = [], []
    for path in argv:
        by_task = {}
        for name, value in load(path)["metrics"].items():
            if not name.startswith("router_weight."):
                continue
            task, index = name[len("router_weight."):].rsplit(".", 1)
            by_task.setdefault(task, {})[int(index)] = value
        if not by_task:
            sys.exit(f"{path}: no router_weight metrics")
        k = 1 + max(max(w) for w in by_task.values())
        weights = [[w.get(i, 0.0) for i in range(k)] for w in by_task.values()]
        mean = [sum(w[i] for w in weights) / len(weights) for i in range(k)]
        infos.append(entropy(mean) - sum(entropy(w) for w in weights) / len(weights))
        peaks.append(max(max(w) for w in weights))
    m, se = mean_se(infos)
    spread = f"{m:.3f}" if math.isnan(se) else f"{m:.3f} ± {se:.3f}"
    print(f"{spread} | {max(peaks):.2f}")


def budget(argv):
    if len(argv) != 1:
        sys.exit("usage: results.py budget RUNS_DIR")
    root = argv[0]
    rows, total = {}, [0, 0]
    for sub in ("runs", "evals"):
        base = os.path.join(root, sub)
        for key in sorted(os.listdir(base)) if os.path.isdir(base) else []:
            d = os.path.join(base, key)
            if not os.path.exists(os.path.join(d, "done")):
                continue
            try:
                lines = open(os.path.join(d, "spec")).read().splitlines()
                spec = dict(l.split(" ", 1) for l in lines[1:] if " " in l)
                seconds = int(open(os.path.join(d, "seconds")).read().split()[0])
                kind = lines[0]
                keys = {"train": ("config", "steps"), "adapt": ("mode", "steps"), "eval": ()}[kind]
                missing = [k for k in keys if k not in spec]
                if missing or seconds < 0:
                    raise ValueError("no %s in spec" % ",".join(missing) if missing
                                     else "seconds %d" % seconds)
            except (OSError, IndexError, KeyError, ValueError) as e:
                sys.exit("results.py budget: archived run %s: %s (%s)" % (d, type(e).__name__, e))
            data = spec.get("data", "")
            if kind == "train":
                what = "train %s, %s steps, %d datasets%s" % (
                    os.path.basename(spec["config"]), spec["steps"], len(data.split(",")),
                    " (images)" if "images" in data else "")
            elif kind == "adapt":
                what = "adapt %s, %s steps%s" % (spec["mode"], spec["steps"],
                                                  ", replay" if spec.get("replay") else "")
            else:
                what = "eval" + (" " + spec["flags"] if spec.get("flags") else "")
            row = rows.setdefault(what, [0, 0])
            row[0] += seconds
            row[1] += 1
            total[0] += seconds
            total[1] += 1
    print("| runs | count | seconds (sum) | hours |")
    print("|---|---|---|---|")
    for what, (sec, n) in sorted(rows.items()):
        print("| %s | %d | %d | %.2f |" % (what, n, sec, sec / 3600))
    print("| **all** | **%d** | **%d** | **%.2f** |" % (total[1], total[0], total[0] / 3600))


def finite(value):
    """NaN (e.g. the standard error of one seed) is not JSON: null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [finite(v) for v in value]
    return value


def write_json(out, value):
    with open(out + ".tmp", "w") as f:
        json.dump(finite(value), f, allow_nan=False)
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    commands = {"table": table, "pool": pool, "select": select, "routing": routing,
                "budget": budget}
    if len(sys.argv) < 2 or sys.argv[1] not in commands:
        sys.exit(__doc__)
    commands[sys.argv[1]](sys.argv[2:])
