# rubdx generate: simulate a labelled DATASET (docs/contract.md layout).
#   rubdx generate out=DIR n_per_class=N seed=S [workers=W] [dataset=smoke|paper_rig]
defaults:
  - rig: paper_rig          # the fixed rig every record starts from (conf/rig; override its values as rig.KEY=value)
  - _self_
  - dataset: smoke          # size and randomisation preset (conf/dataset), overrides the keys below

out: ???                    # output DATASET directory (required)
seed: 0                     # dataset seed; record i uses the stream (seed, i, attempt)
n_per_class: 10             # records per class; 4 * n_per_class records in all
workers: 1                  # processes on this machine (executor=local) or dask workers
executor: local             # local (process pool) | dask (distributed; LocalCluster without dask_address)
dask_address: null          # tcp://host:8786 of a running dask scheduler
records_per_part: 32        # records per signals/part-NNNNN.npy (32 x 1 s x 20480 Hz float32 = 2.6 MB)
max_attempts: 80            # redraws allowed for a record whose outcome misses its class (severe rubs are often
                            # infeasible under the interference cap and redrawn before any simulation)
interference_cap_m: 1.0e-4  # largest tip penetration into the block, m: tens of um up to ~0.1 mm is what a nylon block or an
                            # abradable seal takes (abradable rub tests: Bounazef et al., Wear 2004; Fois et al., Wear 2017);
                            # rub draws are capped at it and a record that exceeds it is redrawn
rub_visibility_min: 0.0     # > 0: a rub record whose rub adds under this share of the background's power in the casing band
                            # (1 kHz-0.45 fs, datagen/visibility.py) is redrawn, as no sensor could record it; 0 keeps
                            # every rub (and leaves the key out of manifest.json's config, so older datasets keep their hash)

# record shape (top level, docs/contract.md). The rig preset's own speed_hz and n_blades (its operating point for a
# single simulation) do not apply to a dataset, nor do rig values drawn per record (randomize, classes, tip errors):
# rig.KEY= is refused for them, and manifest.json records only the rig values that applied.
speed_hz: [20.0, 50.0]      # shaft speed range, Hz: sub- and super-critical around the 24.8 Hz critical (Table 2)
n_blades: 12                # blades of every record (paper Sec. 4.1)
fs_hz: 20480.0              # output sampling rate, Hz
duration_s: 1.0             # record length, s
transient_s: 0.5            # least simulated time discarded before each record, s
transient_time_constants: 5.0  # discard 5 time constants of the record's least-damped mode (e^-5: 0.7 % of the start's
                            # mismatch left; 0.8 s at zeta 0.04, 1.6 s at zeta 0.02 on the 24.8 Hz mode)
max_transient_s: 4.0        # upper bound of the discarded transient, s
oversample: 4               # RK4 runs at fs_hz * oversample (81920 Hz: 12 us step, >=15 steps per blade contact),
integration_rate_hz: 81920.0  # ... and at no less than this rate, Hz, whatever fs_hz: the factor is the larger of
                            # oversample and ceil(integration_rate_hz / fs_hz) (8 at 10.24 kHz, 7 at 12.8 kHz, 4 at
                            # 20.48-25.6 kHz), since the rig's stiffest mode (~9 kHz) and a blade contact set the step

# per-record randomisation of rig parameters: [low, high] uniform, or {low, high, log: true}
randomize:
  unbalance_phase_rad: [0.0, 6.283185307179586]
  blade_phase_rad: [0.0, 6.283185307179586]
  tip_error_std_m: [3.0e-6, 20.0e-6]          # blade length tolerance, std
  friction_coefficient: [0.1, 0.3]            # rub models' range (issue 2)
  contact_stiffness_n_m: {low: 2.0e5, high: 5.0e6, log: true}   # published rub contact stiffnesses 1e5-5e6 N/m
  contact_damping_s_m: [0.1, 0.5]             # Hunt-Crossley chi for restitution 0.5-0.9 at ~1 m/s
  casing_mode_hz: [2000.0, 5000.0]            # thin-casing local modes, kHz range (on a rigid pedestal; the model's lands ~1.1x higher)
  casing_damping_ratio: [0.01, 0.04]
  bearing_clearance_m: [-2.0e-6, -0.5e-6]     # contact-normal clearance, m; negative = preload of 0.5-2 um per ball, as the
                                              # axial preload of a mounted angular-contact pair gives (Harris 2001, Ch. 8)
  bearing_cage_slip: [0.005, 0.02]            # cage slip 0.5-2 % (Randall & Antoni, MSSP 25, 2011: typically 1-2 %)
  pedestal_stiffness_n_m: {low: 1.2e7, high: 3.5e7, log: true}   # transfer path: pedestal mode ~150-260 Hz
  speed_fluctuation_frac: [0.0005, 0.003]     # 0.05-0.3 % peak speed wander within a record; speed_hz is the record's mean
  speed_fluctuation_hz: [0.5, 4.0]
  speed_fluctuation_phase_rad: [0.0, 6.283185307179586]
  background_rms_m_s2: {low: 0.002, high: 0.03, log: true}   # broadband structural response (datagen/sensor.py)
  background_mode_a_hz: {low: 300.0, high: 1500.0, log: true}
  background_mode_b_hz: {low: 1500.0, high: 7000.0, log: true}
  background_damping_ratio: [0.02, 0.08]
  mains_hz: {low: 50.0, high: 60.0, choice: true}             # 50 or 60 Hz grids
  mains_line_m_s2: {low: 1.0e-4, high: 5.0e-3, log: true}     # mains pick-up, fundamental amplitude
  shaft_damping_ratio: [0.02, 0.06]
  sensor_noise_rms_m_s2: {low: 0.001, high: 0.02, log: true}
  sensor_gain: [0.6, 1.5]                     # sensitivity (+-3 % calibrated) times the transfer from the rub to the
                                              # sensor's mounting position, which varies by machine and mount (assumed)

# per-class draws: unbalance grade (ISO 1940 e*Omega, mm/s) and blade clearance as a multiple of
# the predicted tip excursion (datagen/draw.py). Labels follow the simulated outcome (docs/contract.md).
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
