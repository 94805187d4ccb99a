"""Real-time factor and sense->act latency of the whole pipeline, in both clocks.

Runs a scenario (default: the Table 1 stabilization) through real processes, once per clock,
and prints, from each run's timing.json:
- the real-time factor (simulated seconds per wall second; lockstep runs as fast as the
  processes answer, realtime is paced to 1),
- the sense->act latency: wall time from the world publishing a tick's sensors to the first
  wheel set-point built on them arriving back in the world, median and p99.

    python benchmarks/pipeline.py [--scenario FILE] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(scenario: Path, clock: str, out: Path) -> dict[str, float]:
    subprocess.run([sys.executable, "-m", "mermaid_lite.cli", "scenario", "run", str(scenario),
                    "--out", str(out), "--clock", clock], check=True, capture_output=True)
    return json.loads((out / "timing.json").read_text())["world"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "stabilize_table1.toml")
    parser.add_argument("--repeat", type=int, default=1, help="runs per clock (default: 1)")
    args = parser.parse_args()
    print(f"scenario {args.scenario.name}")
    print(f"{'clock':<10}{'run':>4}{'wall (s)':>10}{'RTF':>8}{'latency median (ms)':>22}{'p99 (ms)':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for clock in ("lockstep", "realtime"):
            for i in range(args.repeat):
                f = run(args.scenario, clock, Path(tmp) / f"{clock}{i}")
                print(f"{clock:<10}{i + 1:>4}{f['wall_s']:>10.2f}{f['real_time_factor']:>8.2f}"
                      f"{f.get('latency_median_ms', float('nan')):>22.2f}"
                      f"{f.get('latency_p99_ms', float('nan')):>10.2f}")


if __name__ == "__main__":
    main()
