#!/usr/bin/env bash
# The main job on built-in defaults: render recipes/quickstart.yaml (built-in head, shipped motion
# model, randomised scenes) into datasets_out/quickstart, then write a contact sheet and videos.
set -euo pipefail
cd "$(dirname "$0")/.."
WORKERS=${WORKERS:-$(python3 -c "import os; print(min(4, os.cpu_count() or 1))")}
OUT=${OUT:-datasets_out}
if [ -d "$OUT/quickstart" ]; then
  augment run recipes/quickstart.yaml --out "$OUT" --workers "$WORKERS" --resume
else
  augment run recipes/quickstart.yaml --out "$OUT" --workers "$WORKERS"
fi
augment inspect "$OUT/quickstart"
augment preview "$OUT/quickstart"
echo "dataset: $OUT/quickstart  (contact sheet: $OUT/quickstart/preview/contact_sheet.png)"
