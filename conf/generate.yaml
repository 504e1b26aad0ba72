# rubdx generate: simulate a labelled DATASET (CONTRACT.md layout).
#   rubdx generate out=DIR n_per_class=N seed=S [workers=W] [dataset=smoke|paper_rig]
defaults:
  - rig: paper_rig          # the fixed rig every record starts from (conf/rig)
  - _self_
  - dataset: smoke          # size and randomisation preset (conf/dataset), overrides the keys below

out: ???                    # output DATASET directory (required)
seed: 0                     # dataset seed; record i uses the stream (seed, i, attempt)
n_per_class: 10             # records per class; 4 * n_per_class records in all
workers: 1                  # processes on this machine (executor=local) or dask workers
executor: local             # local (process pool) | dask (distributed; LocalCluster without dask_address)
dask_address: null          # tcp://host:8786 of a running dask scheduler
records_per_part: 32        # records per signals/part-NNNNN.npy (32 x 1 s x 20480 Hz float32 = 2.6 MB)
max_attempts: 40            # redraws allowed for a record whose outcome misses its class

# record shape (top level, CONTRACT.md)
speed_hz: [20.0, 50.0]      # shaft speed range, Hz: sub- and super-critical around the 24.8 Hz critical (Table 2)
n_blades: 12                # paper Sec. 4.1
fs_hz: 20480.0              # output sampling rate, Hz
duration_s: 1.0             # record length, s
transient_s: 0.5            # simulated and discarded before each record, s (rotor mode decays e^-3 in 0.5 s at zeta 0.04)
oversample: 4               # RK4 runs at fs_hz * oversample (81920 Hz: 12 us step, >=15 steps per blade contact)

# per-record randomisation of rig parameters: [low, high] uniform, or {low, high, log: true}
randomize:
  unbalance_phase_rad: [0.0, 6.283185307179586]
  blade_phase_rad: [0.0, 6.283185307179586]
  tip_error_std_m: [3.0e-6, 20.0e-6]          # blade length tolerance, std
  friction_coefficient: [0.1, 0.3]            # rub models' range (issue 2)
  contact_stiffness_n_m: {low: 2.0e5, high: 5.0e6, log: true}   # published rub contact stiffnesses 1e5-5e6 N/m
  contact_damping_s_m: [0.1, 0.5]             # Hunt-Crossley chi for restitution 0.5-0.9 at ~1 m/s
  casing_mode_hz: [2000.0, 5000.0]            # thin-casing local modes, kHz range
  casing_damping_ratio: [0.01, 0.04]
  bearing_clearance_m: [0.0, 10.0e-6]         # radial internal clearance, C0-C3 class for a 30-40 mm bore (ISO 5753)
  shaft_damping_ratio: [0.02, 0.06]
  sensor_noise_rms_m_s2: {low: 0.001, high: 0.02, log: true}
  sensor_gain: [0.97, 1.03]                   # calibrated accelerometer sensitivity within +-3 %

# per-class draws: unbalance grade (ISO 1940 e*Omega, mm/s) and blade clearance as a multiple of
# the predicted tip excursion (datagen/draw.py). Labels follow the simulated outcome (CONTRACT.md).
classes:
  normal:
    unbalance_grade_mm_s: [0.4, 2.5]
    clearance_scale: [1.5, 6.0]
  unbalance:
    unbalance_grade_mm_s: [6.3, 40.0]
    clearance_scale: [1.5, 6.0]
  light_rub:
    unbalance_grade_mm_s: [[0.4, 2.5], [6.3, 40.0]]
    clearance_scale: [0.2, 0.95]
  severe_rub:
    unbalance_grade_mm_s: [[0.4, 2.5], [6.3, 40.0]]
    clearance_scale: [-1.5, 0.0]

hydra:
  job:
    name: generate
    chdir: false
  run:
    dir: outputs/generate/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/generate/${now:%Y-%m-%d_%H-%M-%S}
