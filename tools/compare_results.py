"""Compare two runs' results, number by number: did a change of code change a result?

    python tools/compare_results.py OLD_RESULTS_DIR NEW_RESULTS_DIR [--ignore-key REGEX]

Every ``*.json`` of either folder is walked leaf by leaf; a leaf that differs is printed
with its path. Leaves with a key on their path that matches ``--ignore-key`` (by default
the measured timings: ``cpu_s``, ``*_cpu_s``, ``wall_s``, ``timing_s``, ``*_seconds``, and
everything under such a key), which no code change can keep equal, are counted but not
compared. Strings that differ only in a ``visgail.`` module
path are listed apart, as "module renames". Exit status: 0 when nothing else differs,
1 otherwise, 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

TIMINGS = r"(^|_)(cpu_s|wall_s|timing_s|seconds)$"
MODULE = re.compile(r"visgail(\.[a-z_]+)+")


def leaves(value: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    """``(path, leaf)`` of every scalar in a JSON value (``a.b[3].c`` paths)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from leaves(v, f"{path}.{k}" if path else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, value


def same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def compare(old: dict, new: dict, ignore: re.Pattern) -> tuple[list[str], list[str], int]:
    """``(differences, module_renames, ignored)`` between two JSON documents."""
    a, b = dict(leaves(old)), dict(leaves(new))
    diffs, renames, ignored = [], [], 0
    for path in sorted(a.keys() | b.keys()):
        keys = re.sub(r"\[\d+\]", "", path).split(".")
        if any(ignore.search(k) for k in keys):
            ignored += 1
            continue
        if path not in a or path not in b:
            diffs.append(f"{path}: only in {'new' if path not in a else 'old'}")
        elif not same(a[path], b[path]):
            x, y = a[path], b[path]
            if isinstance(x, str) and isinstance(y, str) and MODULE.sub("M", x) == MODULE.sub("M", y):
                renames.append(f"{path}: {x!r} -> {y!r}")
            else:
                diffs.append(f"{path}: {x!r} -> {y!r}")
    return diffs, renames, ignored


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", type=Path, help="folder of the reference results/*.json")
    parser.add_argument("new", type=Path, help="folder of the results to check")
    parser.add_argument("--ignore-key", default=TIMINGS, help=f"regex of leaf keys not compared (default {TIMINGS!r})")
    args = parser.parse_args(argv)
    for folder in (args.old, args.new):
        if not folder.is_dir():
            parser.error(f"{folder} is not a folder")
    ignore = re.compile(args.ignore_key)
    names = sorted({p.name for d in (args.old, args.new) for p in d.glob("*.json")})
    changed = 0
    for name in names:
        old, new = args.old / name, args.new / name
        if not (old.is_file() and new.is_file()):
            print(f"{name}: only in {'new' if not old.is_file() else 'old'}")
            changed += 1
            continue
        diffs, renames, ignored = compare(json.loads(old.read_text()), json.loads(new.read_text()), ignore)
        verdict = "same" if not diffs else f"{len(diffs)} differences"
        print(f"{name}: {verdict}; {len(renames)} module renames; {ignored} timings not compared")
        for line in diffs + [f"  (rename) {r}" for r in renames]:
            print(f"  {line}")
        changed += bool(diffs)
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
