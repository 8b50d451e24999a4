"""Run the roundoff ensemble over every claim and write each printed value's spread.

python analysis/roundoff_ensemble.py [members] [out/roundoff_ensemble.json]
"""

import sys
import time
from pathlib import Path

from biped_zmp.experiments.roundoff import run_ensemble, spreads
from biped_zmp.util.jsonio import write_json


def main(argv: list[str]) -> int:
    members = int(argv[0]) if argv else 3
    path = Path(argv[1] if len(argv) > 1 else "out/roundoff_ensemble.json")
    t0 = time.perf_counter()
    ensemble = run_ensemble(members, out_dir=path.parent / "roundoff_runs", progress=None)
    rows = spreads(ensemble)
    write_json(
        path,
        {
            "members": members,
            "wall_s": time.perf_counter() - t0,
            "values": [
                dict(r.__dict__, reproducible=r.reproducible, spread=r.spread) for r in rows
            ],
            "verdicts": [[c.verdict for c in m] for m in ensemble],
        },
    )
    bad = [r for r in rows if not r.reproducible]
    for r in bad:
        print(f"{r.claim} {r.name}: {' / '.join(r.printed)} (spread {r.spread})")
    print(f"{len(rows)} values, {len(bad)} not reproducible; wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
