#!/usr/bin/env bash
# The main job end to end on this machine: set up .venv, generate a small labelled dataset and a
# test set drawn with another seed, train the best baseline and the 1D CNN, evaluate them on the
# other seed, write
# held-out records out as recording files (WAV, CSV, NPY, MAT, TDMS, Parquet) with a metadata CSV,
# classify them with `rubdx predict`, and draw the paper's figures for a light-rub record.
# Idempotent: a complete dataset is not redone.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
rubdx=.venv/bin/rubdx
out="${RUBDX_DEMO_DIR:-runs/demo}"
logs="$out/logs"
workers="${RUBDX_WORKERS:-2}"

echo "== 1/8 generate: $out/data (50 records per class, seed 0)"
$rubdx generate out="$out/data" n_per_class=50 seed=0 workers="$workers" hydra.run.dir="$logs/generate-data"
echo "== 2/8 generate: $out/test (10 records per class, seed 1)"
$rubdx generate out="$out/test" n_per_class=10 seed=1 workers="$workers" hydra.run.dir="$logs/generate-test"
echo "== 3/8 train: hgb on $out/data (MLflow store: $root/mlflow.db)"
$rubdx train data="$out/data" model=hgb hydra.run.dir="$logs/train" | tee "$out/train.txt"
uri="$(tail -n 1 "$out/train.txt")"
echo "== 4/8 evaluate: $uri on $out/test"
$rubdx evaluate model="$uri" data="$out/test" hydra.run.dir="$logs/evaluate" | tee "$out/evaluate.txt"
echo "== 5/8 predict: held-out records written as recording files"
.venv/bin/python scripts/export_recordings.py "$out/test" "$out/recordings" --per-class 3
set +e
$rubdx predict model="$uri" input="$out/recordings" meta="$out/recordings/meta.csv" out="$out/predictions.csv" \
  hydra.run.dir="$logs/predict"
code=$?
set -e
[ "$code" -eq 0 ] || [ "$code" -eq 3 ] || exit "$code"
.venv/bin/python - "$out" <<'PY'
import sys
from pathlib import Path

import pandas as pd

out = Path(sys.argv[1])
pred = pd.read_csv(out / "predictions.csv", keep_default_na=False)
truth = pd.read_csv(out / "recordings_truth.csv")
pred["name"] = [Path(f).name for f in pred["file"]]
both = truth.merge(pred, left_on="file", right_on="name", suffixes=("", "_pred"))
print(both[["name", "label", "label_pred", "status", "speed_source"]].to_string(index=False))
print(f"predict: {int((both['label'] == both['label_pred']).sum())} of {len(both)} recordings labelled as simulated")
PY
echo "== 6/8 train: the 1D CNN on the raw signals and evaluate it on the same test set"
$rubdx train data="$out/data" model=cnn1d hydra.run.dir="$logs/train-cnn" | tee "$out/train_cnn.txt"
cnn_uri="$(tail -n 1 "$out/train_cnn.txt")"
$rubdx evaluate model="$cnn_uri" data="$out/test" hydra.run.dir="$logs/evaluate-cnn" | tee "$out/evaluate_cnn.txt"
echo "== 7/8 predict: both models read as one (an ensemble), and where they disagree"
$rubdx predict model="[$uri,$cnn_uri]" input="$out/recordings" meta="$out/recordings/meta.csv" \
  out="$out/predictions_ensemble.csv" hydra.run.dir="$logs/predict-ensemble"
.venv/bin/python -c "import pandas as pd; t = pd.read_csv('$out/predictions_ensemble.csv'); print(t[['file', 'label', 'member_labels', 'models_disagree']].to_string(index=False))"
record="$(.venv/bin/python -c "import pandas as pd; r = pd.read_parquet('$out/test/records.parquet'); print(r[r.label == 'light_rub'].record_id.iloc[0])")"
echo "== 8/8 report: record $record"
$rubdx report input="$out/test" record="$record" out="$out/report" hydra.run.dir="$logs/report"

cat <<TXT

Results
  datasets      $out/data, $out/test   (manifest.json, records.parquet, signals/)
  model         $uri   (mlflow ui --backend-store-uri sqlite:///$root/mlflow.db)
  evaluation    $out/evaluate.txt (hgb), $out/evaluate_cnn.txt (cnn1d: $cnn_uri)
  predictions   $out/predictions.csv   (recordings in $out/recordings)
  report        $out/report/index.html
TXT
