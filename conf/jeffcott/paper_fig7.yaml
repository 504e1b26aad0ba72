# Jeffcott rub model, Eq. (4), at the paper's Fig. 7 setting: 2100 rpm, Omega = 1.39, no rub.
# The paper gives no values for rho, d, xi, beta, f or gamma; these are chosen so that the same
# rotor (beta, d, f, gamma as in paper_fig8) shows the paper's two behaviours.
speed_ratio: 1.39      # Omega at 2100 rpm (paper Sec. 3, Fig. 7)
rho: 0.3               # e / delta: Eq. (7) gives A = 0.61 < 1, so no contact
d: 0.018               # rotor damping; with beta = 0.3 a damping ratio C1 / (2 sqrt(m K1)) = d / beta = 0.06
xi: 0.0                # casing radial damping
beta: 0.3              # sqrt(K1 / Kr): casing about 11 times stiffer than the shaft
beta1: 1.0             # Kx = Ky (paper, below Eq. 6)
beta2: 1.0
friction: 0.05         # Coulomb friction factor f
gamma: 1.0             # R / delta in the paper's friction lever term (1 + gamma / nu)
gravity: 0.0           # s, neglected as in Eq. (5)
alpha_rad: 0.0         # alpha = 0 (paper, above Eq. 4)
n_revs: 150            # 150 shaft periods ...
keep_revs: 100         # ... of which the latter 100 are analysed (paper Sec. 3)
steps_per_rev: 150     # step 1/150 of the period (paper Sec. 3)
