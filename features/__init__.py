"""Hand-crafted features of casing acceleration: spectra, cepstra, orders and sidebands."""
