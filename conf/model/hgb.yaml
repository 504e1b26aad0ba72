# Histogram gradient boosting on the raw features.
name: hgb
kind: sklearn
estimator: hist_gradient_boosting
params:
  max_iter: 300
  learning_rate: 0.1
  early_stopping: false
