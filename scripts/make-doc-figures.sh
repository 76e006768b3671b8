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

uneven real-robots --out "$out/real" --quiet
for s in talos-rotating-surface romeo-rotating-surface; do
  cp "$out/real/$s/figure.png" "$fig/$s-figure.png"
  cp "$out/real/$s/snapshots.png" "$fig/$s-snapshots.png"
done
