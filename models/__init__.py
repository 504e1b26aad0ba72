"""Classifiers: scikit-learn baselines on hand-crafted features and a 1D CNN on raw signals."""
