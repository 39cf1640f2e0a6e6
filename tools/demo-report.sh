#!/usr/bin/env bash
# Regenerate reports/demo-study/ from the synthetic study with a fixed seed:
# the tables, figures, METHODS.md and provenance.json (paths relative to the
# study). Uses the debug build (the same numbers as release; IEEE arithmetic
# without fast-math is the same at every optimisation level).
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo run --quiet -- synth "$work/study" --subjects 8 --seed 1
cargo run --quiet -- run "$work/study" --out "$work/out" --quiet
rm -rf reports/demo-study
mkdir -p reports/demo-study
cp -r "$work/out/tables" "$work/out/figures" "$work/out/METHODS.md" "$work/out/provenance.json" reports/demo-study/
cp "$work/study/truth.json" reports/demo-study/truth.json
