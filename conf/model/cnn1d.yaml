# 1D CNN on raw casing acceleration, WDCNN-style (models/cnn_*.py), on CPU.
#   rubdx train data=DIR model=cnn1d [model.order_tracking.enabled=true] [model.resume=true]
name: cnn1d
kind: torch
window: 2048                # samples per window (after order tracking when it is on)

input:                      # first, fixed layer of the network; no per-window standardisation
  scale: signed_log         # signed_log: sign(x) log1p(|x|/a0), keeps the absolute level | linear: x/a0
  a0_m_s2: 0.01             # m/s^2: linear below (sensor noise is 1e-3..2e-2 m/s^2 rms), logarithmic above

order_tracking:             # resample each record to a fixed number of samples per shaft revolution
  enabled: false            # off: as good or worse, benchmarks/results/cnn_order_tracking.md
  samples_per_rev: 512      # 2048-sample window = 4 revolutions; 20-50 Hz -> x0.5 .. x1.25 of 20480 Hz
  speed: known              # known: the record's speed_hz (estimated where missing) | estimated: always estimate
                            # (estimates: features/speed.py estimate_record_speed, in the training domain's speed_search_hz)

architecture:
  first_kernel: 64          # wide first kernel: a learned filter bank over 64 samples (3.1 ms at 20480 Hz)
  first_stride: 16          # ...that also shortens the sequence 16-fold (WDCNN)
  channels: [16, 32, 64, 64, 64]   # filters of each conv (+BN, ReLU, max-pool 2); last conv unpadded
  kernel: 3                 # kernel of every conv after the first
  fc: 100                   # hidden dense units
  dropout: 0.3              # before the output layer

training:
  epochs: 40                # at most
  patience: 8               # early stopping: epochs without a better validation macro-F1 (ties: lower log-loss)
  batch_size: 128
  train_hop: 1024           # nominal offsets of training windows (then jittered): 19 windows per 1 s record
  eval_hop: 2048            # windows for validation, test and inference (non-overlapping)
  optimizer: adamw
  lr: 0.003                 # peak learning rate of the schedule
  weight_decay: 0.01        # AdamW's decoupled decay (its default)
  schedule: onecycle        # onecycle (per batch, over epochs) | cosine (per batch, to 0 at the last epoch)
  pct_start: 0.3            # onecycle: share of steps spent warming up
  label_smoothing: 0.1      # with weight_decay 0.01: better calibrated, same macro-F1 (benchmarks/results/cnn_order_tracking.md)
  val_noise_snr_db: [-5.0, 0.0]  # epochs chosen on the validation records clean and with white noise at
                            # these SNRs (mean macro-F1; [] for clean only): -5 dB 0.753 -> 0.901 on
                            # another seed (benchmarks/results/cnn_val_noise.md)
  augment:                  # training side only
    enabled: true
    gain: 0.03              # x *= 1 + U(-0.03, 0.03): the sensors' calibration tolerance
    noise_prob: 0.5         # share of windows that get white noise...
    snr_db: [-5.0, 40.0]    # ...at an SNR uniform in this range, relative to the window's rms (down to the protocol's -5 dB)
    jitter: true            # each window moves by U(-train_hop/2, +train_hop/2) samples
    stretch_prob: 0.5       # share of windows resampled in time, x(a t): speed, BPF and casing modes x a
    stretch: [0.7, 1.6]     # a, log-uniform (another machine's size and speed); what it does to an unseen
                            # casing mode: benchmarks/results/evaluation_cnn1d_stretch_n500.md
    eq_prob: 0.5            # share of windows given another casing's transfer path: the spectrum times
    eq_db: 12.0             # eq_bumps Gaussian bumps in log frequency, gains uniform in +-eq_db dB,
    eq_band_hz: [500.0, 9000.0]  # centres log-uniform in this band (casing shell modes are kHz, paper Sec. 1),
    eq_bumps: 2             # (a mode removed where it was, another added elsewhere)
    eq_width_oct: 0.5       # std of each bump, octaves. 0.5 and 12 dB: unseen casing 0.802 -> 0.90-0.97,
                            # 0.8 and 18 dB worse: benchmarks/results/cnn_transfer_eq.md

record_head:                # a record read from the mean of its windows' embeddings by a logistic regression fitted
  enabled: true             # after the network, on the training records clean and in train.yaml's noisy copies
                            # (augment.noise_copies, noise_snr_db), each given one draw of training.augment's
                            # transfer path, gain and stretch (models/cnn_record_head.py). false: the mean of
                            # the windows' log-probabilities. -5 dB 0.901 -> 0.920, 0.920 -> 0.933 on another
                            # seed (benchmarks/results/cnn_record_head.md)
  C: [0.01, 0.03, 0.1, 0.3, 1.0]  # inverse L2 strength: the one of these with the lowest log-loss in 5-fold
                            # cross-validation that keeps a record's copies in one fold (or one number)
  speed_knots: 6            # the head also reads the record's shaft speed, as hat functions of log speed with this many
                            # knots over the training speeds (0: none): the 1X level that parts G2.5 from G6.3 depends
                            # on speed. Normal/unbalance errors on another seed 11 -> 10 of 500, at 0 and -5 dB 12 -> 8
                            # (benchmarks/results/speed_feature.md)

threads: 2                  # torch.set_num_threads (CPU)
device: auto                # auto: a CUDA GPU when torch sees one, else cpu | cpu | cuda (refused without a GPU)
deterministic: true         # torch.use_deterministic_algorithms(True)
checkpoint_dir: cnn_runs    # run folders go here (relative to the directory rubdx starts in)...
run_dir: null               # ...as CHECKPOINT_DIR/cnn1d-<hash of data, seed, split and this config>, or here
resume: false               # true: continue the run folder's checkpoint (same config) to the same result
halt_after_epoch: null      # testing: stop as if killed right after this epoch's checkpoint
