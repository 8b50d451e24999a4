"""Rewrite the README's claim table from a reproduction's metrics.json.

python analysis/update_readme_claims.py [out/metrics.json]
"""

import json
import sys
from pathlib import Path

from biped_zmp.report.readme_claims import replace_claims_table

README = Path(__file__).resolve().parents[1] / "README.md"


def main(argv: list[str]) -> int:
    metrics_path = Path(argv[0] if argv else "out/metrics.json")
    metrics = json.loads(metrics_path.read_text())
    README.write_text(replace_claims_table(README.read_text(), metrics))
    print(f"README.md: claim table rewritten from {metrics_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
