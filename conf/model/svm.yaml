# RBF support-vector machine with Platt-scaled probabilities, on standardised features.
name: svm
kind: sklearn
estimator: svc
params:
  C: 10.0
  gamma: scale
  probability: true
