#!/usr/bin/env python3
"""Reference reports before and after a change that must not change behaviour (a redesign): the same
scenarios and seeds run on two trees, and their reports compared key by key, every key but the machine's
(wall times, provenance; ``cobot_fill.experiments.replay.NOT_COMPARED``).

    python tools/reference_reports.py --against REV [--cases NAME ...] [--set KEY=VALUE ...] [--json]
    python tools/reference_reports.py --write DIR [--cases NAME ...]
    python tools/reference_reports.py --compare OLD_DIR NEW_DIR [--allow-added-config]

``--against REV`` checks out ``REV`` (a commit, a tag, ``HEAD~3``) in a temporary git worktree, runs every
case there and in this tree (``--set`` overrides apply to this tree's runs only: ``--set
controller.damping_ratio=0.9`` shows that a changed gain is seen), and compares. ``--write`` runs the cases
in this tree into a directory, ``--compare`` compares two such directories. Each run is ``cobot-fill run
SCENARIO --seed N --report OUT.json`` in a fresh process whose ``PYTHONPATH`` is the tree's root.

A report's ``config`` holds every config key with its value. A redesign may add a key whose default is
the number the code used inline before (a timing number moved into a config section): with
``--allow-added-config`` a config key only the new report has is listed, not counted as a difference;
any other added, missing or changed key is. One verdict per case (PASS identical, FAIL with the first
differing key and both values, NOT MEASURED when a run failed); the exit code is 0 only when all pass.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cobot_fill.experiments.replay import first_difference
from cobot_fill.experiments.verdicts import Verdict, report_verdicts

ROOT = Path(__file__).resolve().parents[1]

#: name -> (scenario file under scenes/, seed): the redesign issue's list.
CASES: dict[str, tuple[str, int]] = {
    "autonomous-0": ("autonomous.toml", 0),
    "autonomous-1": ("autonomous.toml", 1),
    "collaborative-0": ("collaborative.toml", 0),
    "reorganize-0": ("reorganize.toml", 0),
    "busy_human-0": ("busy_human.toml", 0),
    "mixed-2": ("mixed.toml", 2),
    "two_layers-0": ("two_layers.toml", 0),
}


def run_case(tree: Path, name: str, out_dir: Path, overrides: list[str]) -> tuple[Path | None, float, str]:
    """Run one case with ``tree``'s package; (report path or None when the run failed, wall time, stderr)."""
    scenario, seed = CASES[name]
    out = out_dir / f"{name}.json"
    command = [sys.executable, "-c", "import sys; from cobot_fill.cli import main; sys.exit(main())", "run",
               str(tree / "scenes" / scenario), "--seed", str(seed), "--report", str(out), "--quiet"]
    for override in overrides:
        command += ["--set", override]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    start = time.perf_counter()
    done = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    # exit 3 is a run that failed mid-way with its partial report written: still a report to compare
    ok = done.returncode in (0, 3) and out.exists()
    return (out if ok else None), wall, done.stderr.strip()


def write_cases(tree: Path, names: list[str], out_dir: Path, overrides: list[str],
                label: str) -> dict[str, Path | None]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = {}
    for name in names:
        path, wall, err = run_case(tree, name, out_dir, overrides)
        state = "written" if path else f"FAILED: {err.splitlines()[-1] if err else 'no report'}"
        print(f"[{label}] {name}: {state} ({wall:.0f} s)", file=sys.stderr, flush=True)
        written[name] = path
    return written


def added_config_keys(old: dict, new: dict, prefix: str = "config") -> list[str]:
    """Config keys (dotted) that only ``new`` has, at any depth."""
    keys = []
    for key, value in new.items():
        if key not in old:
            keys.append(f"{prefix}.{key}")
        elif isinstance(value, dict) and isinstance(old[key], dict):
            keys += added_config_keys(old[key], value, f"{prefix}.{key}")
    return keys


def _drop(data: dict, dotted: str) -> None:
    parts = dotted.split(".")
    for part in parts[:-1]:
        data = data[part]
    del data[parts[-1]]


def compare_reports(old: dict, new: dict, *, allow_added_config: bool) -> tuple[Verdict, str, list[str]]:
    """(verdict, what differs, config keys only new has that were allowed)."""
    allowed: list[str] = []
    if allow_added_config and isinstance(old.get("config"), dict) and isinstance(new.get("config"), dict):
        allowed = added_config_keys(old["config"], new["config"])
        new = json.loads(json.dumps(new))
        for key in allowed:
            _drop(new, key)
    found = first_difference(old, new)
    return found is None, "identical" if found is None else found.text(), allowed


def compare_dirs(old: dict[str, Path | None], new: dict[str, Path | None], *, allow_added_config: bool) -> dict:
    results = {}
    for name in old:
        if old[name] is None or new.get(name) is None:
            results[name] = {"verdict": None, "difference": "a run failed", "added_config": []}
            continue
        verdict, text, allowed = compare_reports(json.loads(old[name].read_text()), json.loads(new[name].read_text()),
                                                 allow_added_config=allow_added_config)
        results[name] = {"verdict": verdict, "difference": text, "added_config": allowed}
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--against", metavar="REV", help="compare this tree with a git revision's")
    mode.add_argument("--write", metavar="DIR", type=Path, help="write this tree's reports to DIR")
    mode.add_argument("--compare", nargs=2, metavar=("OLD_DIR", "NEW_DIR"), type=Path)
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key in this tree's runs (not the revision's)")
    parser.add_argument("--allow-added-config", action="store_true",
                        help="a config key only the new report has is listed, not a difference")
    parser.add_argument("--keep", type=Path, help="with --against: keep both trees' reports under this directory")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    if args.write:
        written = write_cases(ROOT, args.cases, args.write, args.set, "this tree")
        return 0 if all(written.values()) else 1
    if args.compare:
        old_dir, new_dir = args.compare
        old = {n: (old_dir / f"{n}.json") if (old_dir / f"{n}.json").exists() else None for n in args.cases}
        new = {n: (new_dir / f"{n}.json") if (new_dir / f"{n}.json").exists() else None for n in args.cases}
        results = compare_dirs(old, new, allow_added_config=args.allow_added_config)
    else:
        with tempfile.TemporaryDirectory(prefix="cobot-fill-ref-") as scratch:
            scratch_path = Path(scratch)
            out = args.keep or scratch_path
            tree = scratch_path / "tree"
            subprocess.run(["git", "worktree", "add", "--detach", "-q", str(tree), args.against], cwd=ROOT, check=True)
            try:
                old = write_cases(tree, args.cases, out / "old", [], args.against)
            finally:
                subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False)
            new = write_cases(ROOT, args.cases, out / "new", args.set, "this tree")
            results = compare_dirs(old, new, allow_added_config=args.allow_added_config)

    checks = {f"{name} identical": r["verdict"] for name, r in results.items()}
    if args.json:
        print(json.dumps({"cases": results, "targets": checks}, indent=2))
    else:
        for name, r in results.items():
            print(f"{name}: {r['difference']}")
            if r["added_config"]:
                print(f"    config keys only the new report has: {', '.join(r['added_config'])}")
    return report_verdicts(checks, json_mode=args.json)


if __name__ == "__main__":
    sys.exit(main())
