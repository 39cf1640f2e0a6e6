#!/usr/bin/env bash
# Regenerate the golden tables of the fixture study (fixtures/study-small-golden/)
# after an intended change of the numbers; review the diff before committing.
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo run --quiet -- run fixtures/study-small --out "$work/out" --quiet
rm -rf fixtures/study-small-golden
mkdir -p fixtures/study-small-golden
cp "$work"/out/tables/*.csv "$work"/out/tables/*.md fixtures/study-small-golden/
