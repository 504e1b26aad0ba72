# rubdx evaluate model=URI data=DIR: score a model on every record of a DATASET, log to MLflow.
model: ???                  # MLflow model URI (runs:/..., models:/...) or local model path
data: ???                   # DATASET directory
tracking_uri: null          # null: sqlite mlflow.db in the directory rubdx starts in
experiment: rubdx
run_name: null              # default: evaluate MODEL on DATASET-NAME
speed_margin: 0.05          # records this far (relative) outside the training speed range are out of domain (as rubdx predict)

hydra:
  job:
    name: evaluate
    chdir: false
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d_%H-%M-%S}
