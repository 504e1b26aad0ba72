# rubdx train data=DIR model=M: fit a classifier, log one MLflow run, print the model URI last.
defaults:
  - model: logreg
  - features@features: default
  - _self_

data: ???                   # DATASET directory (rubdx generate)
seed: 0                     # split and estimator seed
split:
  val_fraction: 0.15        # by record, stratified by class
  test_fraction: 0.15       # held out: never used for model selection
augment:                    # training side only (models/train.py _augmented)
  noise_copies: 4           # noisy copies of each training record (0: none); 4 at -10..20 dB against 2 at
  noise_snr_db: [-10.0, 20.0]  # -5..20: hgb -5 dB 0.863 -> 0.905 (benchmarks/results/evaluation_noise_c4.md)
                            # SNR range of the added white noise, dB re. the record's RMS
  severity_copies: 2        # further noisy copies of each training rub record, for the severity regressor
  severity_snr_db: [-10.0, 0.0]  # only: with the onset readings, -5 dB fraction MAE 0.087 -> 0.076 offline
                            # (0.083 with the copies alone; benchmarks/results/severity.md, session 14)
tracking_uri: null          # null: sqlite mlflow.db in the directory rubdx starts in
experiment: rubdx           # MLflow experiment
run_name: null              # default: MODEL on DATASET-NAME

hydra:
  job:
    name: train
    chdir: false
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/train/${now:%Y-%m-%d_%H-%M-%S}
