# Feature settings (features/extract.py FeatureSettings), stored with every trained model.
orders: [0.5, 1.0, 1.5, 2.0, 3.0]     # shaft orders read (paper: 1X, 2X, 3X and fractional orders)
order_tolerance: 0.02                  # peak search half-band, fraction of the line frequency
bpf_harmonics: 3                       # BPF and its multiples (paper Sec. 4.2)
n_sidebands: 3                         # BPF +- k f_r, k = 1..3 (paper Figs. 14-15)
floor_snr: 3.0                         # sideband "above the local floor" beyond 3x its median
rahmonics: 3                           # cepstral peaks at k / f_r (paper Fig. 16)
envelope_band_hz: [1000.0, 8000.0]     # casing-mode band (kHz modes): its envelope and its time-synchronous average
# band energies relative to the total: shaft orders (< 200 Hz) | blade pass and sidebands |
# casing modes (> 1 kHz, one band: splitting it at fixed kHz ties the feature to one casing's
# mode and generalises worse to an unseen casing mode: benchmarks/results/evaluation_defaults.md)
band_edges_hz: [0.0, 200.0, 1000.0, 10240.0]
chunk_size: 64
workers: 2
speed: true                            # the shaft speed itself (log10 Hz) as the last feature: the 1X level that parts
                                       # G2.5 from G6.3 depends on it; the protocol's hgb normal/unbalance errors 12 -> 9 of 500
                                       # (benchmarks/results/speed_feature.md)
