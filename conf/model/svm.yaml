# RBF support-vector machine on standardised features; probabilities by Platt scaling
# (sigmoid calibration over 3 folds: SVC(probability=True) is deprecated from scikit-learn 1.9).
name: svm
kind: sklearn
estimator: svc
params:
  C: 10.0
  gamma: scale
calibration:
  method: sigmoid
  cv: 3
