#!/usr/bin/env bash
# The main job end to end on this machine: set up .venv, generate a small labelled dataset and a
# test set drawn with another seed, train the best baseline, evaluate it on the other seed, and
# draw the paper's figures for a light-rub record. Idempotent: a complete dataset is not redone.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
rubdx=.venv/bin/rubdx
out="${RUBDX_DEMO_DIR:-runs/demo}"
logs="$out/logs"
workers="${RUBDX_WORKERS:-2}"

echo "== 1/5 generate: $out/data (25 records per class, seed 0)"
$rubdx generate out="$out/data" n_per_class=25 seed=0 workers="$workers" hydra.run.dir="$logs/generate-data"
echo "== 2/5 generate: $out/test (10 records per class, seed 1)"
$rubdx generate out="$out/test" n_per_class=10 seed=1 workers="$workers" hydra.run.dir="$logs/generate-test"
echo "== 3/5 train: hgb on $out/data (MLflow store: $root/mlflow.db)"
$rubdx train data="$out/data" model=hgb hydra.run.dir="$logs/train" | tee "$out/train.txt"
uri="$(tail -n 1 "$out/train.txt")"
echo "== 4/5 evaluate: $uri on $out/test"
$rubdx evaluate model="$uri" data="$out/test" hydra.run.dir="$logs/evaluate" | tee "$out/evaluate.txt"
record="$(.venv/bin/python -c "import pandas as pd; r = pd.read_parquet('$out/test/records.parquet'); print(r[r.label == 'light_rub'].record_id.iloc[0])")"
echo "== 5/5 report: record $record"
$rubdx report input="$out/test" record="$record" out="$out/report" hydra.run.dir="$logs/report"

cat <<TXT

Results
  datasets      $out/data, $out/test   (manifest.json, records.parquet, signals/)
  model         $uri   (mlflow ui --backend-store-uri sqlite:///$root/mlflow.db)
  evaluation    $out/evaluate.txt
  report        $out/report/index.html
TXT
