# Multinomial logistic regression on standardised features.
name: logreg
kind: sklearn
estimator: logistic_regression
params:
  C: 1.0
  max_iter: 5000
