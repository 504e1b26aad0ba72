# @package _global_
# A 40-record smoke dataset: 10 records per class, 1 s each, the default randomisation.
n_per_class: 10
