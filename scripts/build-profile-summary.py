#!/usr/bin/env python3
"""Summary of a timed build (scripts/build-profile.sh): CPU seconds by kind
of step and the largest steps. Usage: build-profile-summary.py TIME_LOG [SOURCE_ROOT]"""
import collections
import sys


def kind(out):
    # Outputs are relative to the target's directory: tests' objects are
    # CMakeFiles/test_<folder>.dir/test_<folder>_<unit>.cpp.o, links their names.
    name = out.rsplit("/", 1)[-1]
    if out.endswith(".o"):
        for folder, prefix in (("tests", "test_"), ("bench", "bench_")):
            if f"/{folder}/" in out or out.startswith(f"{folder}/") or f"CMakeFiles/{prefix}" in out:
                return f"compile {folder}/"
        if "pointcal_app.dir" in out or "pointcal.dir" in out:
            return "compile app/"
        return "compile libraries"
    if out.endswith(".a"):
        return "archive libraries"
    if name.startswith("test_") or "/tests/" in out or out.startswith("tests/"):
        return "link tests/"
    if name.startswith("bench_") or "/bench/" in out or out.startswith("bench/"):
        return "link bench/"
    return "link other"


def main(path):
    steps = []
    for line in open(path):
        parts = line.split(maxsplit=3)
        if len(parts) < 4 or not parts[0].replace(".", "").isdigit():
            continue  # /usr/bin/time notes ("Command exited with non-zero status")
        user, system, wall, out = float(parts[0]), float(parts[1]), float(parts[2]), parts[3].strip()
        steps.append((user + system, wall, out))
    total = sum(s[0] for s in steps)
    by_kind = collections.defaultdict(lambda: [0.0, 0])
    for cpu, _, out in steps:
        by_kind[kind(out)][0] += cpu
        by_kind[kind(out)][1] += 1
    print(f"{len(steps)} steps, {total:.0f} s of CPU")
    print("| kind | steps | CPU s | share |\n|---|---|---|---|")
    for k, (cpu, n) in sorted(by_kind.items(), key=lambda kv: -kv[1][0]):
        print(f"| {k} | {n} | {cpu:.0f} | {cpu / total:.1%} |")
    print("\nlargest steps (CPU s, share):")
    for cpu, _, out in sorted(steps, reverse=True)[:25]:
        print(f"  {cpu:7.1f}  {cpu / total:5.1%}  {out}")


if __name__ == "__main__":
    main(sys.argv[1])
