"""Keep the README's parameter tables generated from the nodes' schemas (one source of truth).

``python -m tools.docs --write`` rewrites the tables between the README's markers;
``python -m tools.docs --check`` (run by the tests) fails when they are out of date.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from lwr_fri.parameters import SCHEMA as FRI_SCHEMA
from lwr_sim.sim_parameters import SCHEMA as SIM_SCHEMA
from saip_common.realtime import SCHEMA as REALTIME_SCHEMA
from saip_controller.core import SCHEMA as CONTROLLER_SCHEMA
from saip_controller.diagnostics import REPORT_SCHEMA
from saip_controller.link import LINK_SCHEMA

README = Path(__file__).resolve().parents[1] / "README.md"
TABLES = {"saip_controller": CONTROLLER_SCHEMA, "saip_controller link": LINK_SCHEMA,
          "saip_controller diagnostics": REPORT_SCHEMA,
          "lwr_sim": SIM_SCHEMA, "lwr_fri": FRI_SCHEMA, "realtime": REALTIME_SCHEMA}


def _block(node: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- BEGIN {node} parameters -->\n).*?(<!-- END {node} parameters -->)",
                      re.DOTALL)


def render(text: str) -> str:
    """The README text with every parameter table regenerated."""
    for node, schema in TABLES.items():
        pattern = _block(node)
        if not pattern.search(text):
            raise ValueError(f"README has no '<!-- BEGIN {node} parameters -->' block")
        text = pattern.sub(lambda m, s=schema: m.group(1) + s.markdown_table() + "\n"
                           + m.group(2), text)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true")
    mode.add_argument("--check", action="store_true")
    args = parser.parse_args(argv)
    text = README.read_text(encoding="utf-8")
    new = render(text)
    if args.write:
        README.write_text(new, encoding="utf-8")
        return 0
    if new != text:
        print("README parameter tables are out of date: run python -m tools.docs --write",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
