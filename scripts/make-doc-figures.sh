#!/usr/bin/env bash
# Regenerate every figure in docs/figures from the code in this repository.
# Usage (from the repository root, with uneven installed): bash scripts/make-doc-figures.sh
set -euo pipefail
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
fig=docs/figures
mkdir -p "$fig"

uneven reproduce --out "$out/paper" --quiet
for s in rotating-surface jointed-toe; do
  cp "$out/paper/$s/figure.png" "$fig/$s-figure.png"
  cp "$out/paper/$s/snapshots.png" "$fig/$s-snapshots.png"
done

for s in rotating-surface jointed-toe; do
  uneven validate "$s" --out "$out/validate-$s" --quiet
  cp "$out/validate-$s/validation.png" "$fig/validation-$s.png"
done

uneven sweep rotating-surface --param 'robot_options.torque_limits[0,1]=4:40:10' \
  --param 'initial.phi_deg=90.2:92.6:13' --out "$out/tilt-vs-limit" --quiet
cp "$out/tilt-vs-limit/map.png" "$fig/sweep-tilt-vs-torque-limit.png"

uneven compare rotating-surface --controllers inertial-coupling,inertial-coupling-qp,wbc-qp,joint-pd \
  --param 'robot_options.torque_limits[0,1]=4:40:7' --param 'initial.phi_deg=90.5:97:14' \
  --out "$out/compare-map" --quiet
cp "$out/compare-map/compare.png" "$fig/compare-tilt-vs-torque-limit.png"
uneven compare rotating-surface --controllers inertial-coupling,inertial-coupling-qp,wbc-qp,joint-pd \
  --param 'initial.phi_deg=90.25:97:28' --set 'robot_options.torque_limits=[10.0,10.0,inf]' \
  --out "$out/compare-basin10" --quiet
cp "$out/compare-basin10/compare.png" "$fig/compare-basin-10Nm.png"
uneven compare jointed-toe --controllers com-knee,inertial-coupling-qp,wbc-qp \
  --param 'robot_options.torque_limits[0,1,2]=1:5:5' --param 'initial.phi_deg=100:118:10' \
  --out "$out/compare-toe" --quiet
cp "$out/compare-toe/compare.png" "$fig/compare-jointed-toe.png"
