#!/usr/bin/env bash
# Compare controllers (docs/tutorials/compare.md): the paper's controller A against the default QP
# controller on the rotating surface, ankle and hip limited to 10 N m, over a small grid of initial
# tilts. Writes OUT/results.parquet, OUT/basin.csv, OUT/compare.json, OUT/compare.png.
# Usage: bash examples/compare.sh [OUT]   (default out/compare; OUT must be new or empty)
set -euo pipefail
out=${1:-out/compare}
uneven compare rotating-surface --controllers inertial-coupling,inertial-coupling-qp \
  --param 'initial.phi_deg=90.5:91.5:3' --set 'robot_options.torque_limits=[10.0,10.0,inf]' \
  --origin 90 --workers 1 --out "$out"
