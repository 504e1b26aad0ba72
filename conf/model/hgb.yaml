# Histogram gradient boosting on the raw features.
name: hgb
kind: sklearn
estimator: hist_gradient_boosting
params:
  max_iter: 300
  learning_rate: 0.1
  early_stopping: false
  min_samples_leaf: 5      # sklearn's 20 leaves a 40-record smoke set unsplittable; 5 is safe at any size here
