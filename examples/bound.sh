#!/usr/bin/env bash
# The optimal-control bound (docs/tutorials/bound.md): whether a tilt of the rotating surface is
# recoverable by any controller within the limits (box-FDDP on Crocoddyl, verified by uneven's own
# simulator), then two controllers against it. Needs the ocp extra: pip install 'uneven[ocp]'.
# One point keeps it to seconds; widen --param for a map.
# Usage: bash examples/bound.sh [OUT]   (default out/bound; writes OUT/bound and OUT/against)
set -euo pipefail
out=${1:-out/bound}
grid='initial.phi_deg=90.25:90.25:1'
uneven bound rotating-surface --param "$grid" --workers 1 --out "$out/bound"
uneven compare rotating-surface --controllers inertial-coupling,inertial-coupling-qp --param "$grid" \
  --bound "$out/bound" --workers 1 --out "$out/against"
