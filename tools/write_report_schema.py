#!/usr/bin/env python3
"""Write the JSON schema of the run report (``cobot_fill.task.report.RunReport``) to
``docs/report.schema.json``, or check that the file is up to date.

    python tools/write_report_schema.py           # write it
    python tools/write_report_schema.py --check   # exit 1 if docs/report.schema.json differs

``tests/test_report.py`` checks the file against the model, and every written report against the file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cobot_fill.task.report import report_json_schema  # noqa: E402

SCHEMA_PATH = ROOT / "docs" / "report.schema.json"


def schema_text() -> str:
    return json.dumps(report_json_schema(), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only check that the file is up to date")
    args = parser.parse_args(argv)
    text = schema_text()
    if args.check:
        current = SCHEMA_PATH.read_text() if SCHEMA_PATH.exists() else ""
        if current != text:
            print(f"{SCHEMA_PATH} is out of date: run python tools/write_report_schema.py", file=sys.stderr)
            return 1
        print(f"{SCHEMA_PATH} is up to date")
        return 0
    SCHEMA_PATH.write_text(text)
    print(f"wrote {SCHEMA_PATH} ({len(text)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
