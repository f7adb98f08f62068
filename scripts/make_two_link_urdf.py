"""Write robots/two_link.urdf from the paper's Table 1 (ctc.two_link.params.TABLE1)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctc.two_link.urdf import two_link_urdf_text

DEFAULT_OUT = ROOT / "robots" / "two_link.urdf"


def main(argv: list[str] | None = None) -> int:
    """Write the URDF; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output file (default {DEFAULT_OUT})")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(two_link_urdf_text())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
