#!/usr/bin/env python3
"""List the longest Rust functions (outside #[cfg(test)] modules) and files.

Usage: tools/fn-lengths.py [SRC_DIR] [--top N]
A function's length is counted from its `fn` line to its closing brace.
"""
import os
import re
import sys

FN = re.compile(r'^\s*(pub(\([a-z]+\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)')


def functions(path):
    lines = open(path, encoding="utf-8").read().split("\n")
    end = next((i for i, l in enumerate(lines) if l.strip() == "#[cfg(test)]"), len(lines))
    i = 0
    while i < end:
        m = FN.match(lines[i])
        if not m:
            i += 1
            continue
        depth, started, j = 0, False, i
        while j < len(lines):
            code = re.sub(r'"(\\.|[^"\\])*"', '""', lines[j].split("//")[0])
            # char literals (`b'{'`) are not braces either
            code = re.sub(r"'(\\.|[^'\\])'", "''", code)
            depth += code.count("{") - code.count("}")
            started = started or "{" in code
            if started and depth <= 0:
                break
            if not started and code.rstrip().endswith(";"):
                break  # a declaration without a body
            j += 1
        if started:
            yield m.group(6), i + 1, j - i + 1
        i += 1


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    top = int(sys.argv[sys.argv.index("--top") + 1]) if "--top" in sys.argv else 10
    src = args[0] if args else "src"
    fns, files = [], []
    for root, _, names in os.walk(src):
        for n in names:
            if n.endswith(".rs"):
                p = os.path.join(root, n)
                files.append((sum(1 for _ in open(p, encoding="utf-8")), p))
                fns.extend((length, f"{p}:{line} {name}") for name, line, length in functions(p))
    print("longest functions:")
    for length, where in sorted(fns, reverse=True)[:top]:
        print(f"  {length:4d}  {where}")
    print("largest files:")
    for length, p in sorted(files, reverse=True)[:top]:
        print(f"  {length:4d}  {p}")


if __name__ == "__main__":
    main()
