# Random forest on the raw features (trees need no scaling).
name: rf
kind: sklearn
estimator: random_forest
params:
  n_estimators: 300
  min_samples_leaf: 1
  n_jobs: 2
