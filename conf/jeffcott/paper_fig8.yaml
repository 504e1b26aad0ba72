# Jeffcott rub model, Eq. (4), at the paper's Fig. 8 setting: 24000 rpm, Omega = 15.9, rub.
# The paper gives no values for rho, d, xi, beta, f or gamma; these are chosen so that the same
# rotor (beta, d, f, gamma as in paper_fig7) shows the paper's two behaviours.
speed_ratio: 15.9      # Omega at 24000 rpm (paper Sec. 3, Fig. 8)
rho: 1.3               # e / delta: far above the critical the orbit radius tends to rho > 1, so it rubs
d: 0.018               # rotor damping; with beta = 0.3 a damping ratio C1 / (2 sqrt(m K1)) = d / beta = 0.06
xi: 0.0                # casing radial damping
beta: 0.3              # sqrt(K1 / Kr): casing about 11 times stiffer than the shaft
beta1: 1.0             # Kx = Ky (paper, below Eq. 6)
beta2: 1.0
friction: 0.05         # Coulomb friction factor f
gamma: 1.0             # R / delta in the paper's friction lever term (1 + gamma / nu)
gravity: 0.0           # s, neglected as in Eq. (5)
alpha_rad: 0.0         # alpha = 0 (paper, above Eq. 4)
n_revs: 250            # 150 periods in the paper; 100 more let the rub orbit settle from the no-rub start
keep_revs: 100         # ... of which the latter 100 are analysed (paper Sec. 3)
steps_per_rev: 150     # step 1/150 of the period (paper Sec. 3)
