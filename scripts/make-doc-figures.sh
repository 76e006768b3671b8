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
