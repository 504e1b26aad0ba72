# @package _global_
# The paper's rig for training: 12 blades, 20480 Hz, 1 s records, speeds 20-50 Hz around the
# 35 Hz of the paper (sub- and super-critical), the default randomisation, 500 records per class.
n_per_class: 500
records_per_part: 64
