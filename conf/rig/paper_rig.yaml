# The paper's test rig (Sec. 2.1, 2.3, 4.1; Tables 1-3) as the lumped-mass model of datagen/rig.py.
# Values the paper gives are marked with their table; the others are assumptions with a source.
# speed_hz and n_blades: the operating point of one simulation (rig_params); `rubdx generate` takes both from its
# own top-level speed_hz and n_blades instead (conf/generate.yaml), and refuses rig.speed_hz= / rig.n_blades=
speed_hz: 35.0                      # 2100 rpm (paper Sec. 2.3, 4.2)
n_blades: 12                        # 12 straight blades (paper Sec. 4.1)
disk_mass_kg: 6.0                   # M1: steel blisk ~ 250 mm dia x 15 mm, 7850 kg/m^3 (Table 1) -> 5.8 kg, + blades
casing_mass_kg: 2.0                 # M2: modal mass of the thin casing's local mode near the block (1-2 mm wall, paper Sec. 1)
shaft_mass_kg: 1.0                  # M3: shaft mass lumped at the bearing (steel, Table 1; 30 mm journal)
ring_mass_kg: 0.3                   # Mw: outer ring of a 60 mm pitch-diameter double-row bearing (catalogue mass ~0.3-0.6 kg)
pedestal_mass_kg: 10.0              # Mb: cast bearing pedestal (assumed)
shaft_stiffness_n_m: 1.4725e5       # K1: places the first lateral mode of the linearised rig at 24.786 Hz (Table 2); tests check it
shaft_damping_ratio: 0.04           # C1 as a ratio: rotor rigs with couplings 0.01-0.05 (Genta, Dynamics of Rotating Systems, 2005)
bearing_hertz_n_m1_5: 2.068e10      # K_n = 654000 N/mm^1.5 (Table 3) = 654000 * 1000^1.5 N/m^1.5
bearing_pitch_radius_m: 0.030       # R = 30 mm (Table 3)
bearing_center_distance_m: 0.58e-3  # A_p = 0.58 mm (Table 3)
bearing_contact_angle_deg: 35.0     # alpha_0 (Table 3)
bearing_ball_diameter_m: 11.1125e-3 # 7/16 in ball, usual for a 60 mm pitch-diameter (3208-size) bearing; not in the paper
bearing_balls_per_row: 12           # Z (Table 3)
bearing_rows: 2                     # double row (paper Sec. 2.1)
bearing_clearance_m: -1.0e-6        # internal clearance ALONG THE CONTACT NORMAL, m; negative = preload: each ball compressed 1 um at rest,
                                    # as the axial preload of a mounted angular-contact pair does (Harris 2001, Ch. 8). A positive c is a
                                    # radial play of c / cos(35 deg) = 1.22 c per side. Radial stiffness at 1 um: ~3e8 N/m (tests/test_realism.py)
bearing_damping_n_s_m: 1000.0       # radial damping with every ball loaded, (0.25-2.5)e-5 s times its ~1e8 N/m stiffness (Kramer, Dynamics
                                    # of Rotors and Foundations, 1993); spread over the balls, acting only on loaded ones (datagen/bearing.py)
bearing_cage_slip: 0.01             # cage speed 1 % below kinematic: rolling elements slip 1-2 % (Randall & Antoni, MSSP 25, 2011)
ring_stiffness_n_m: 7.0e8           # Kt: bearing (support) stiffness 7e8 N/m (Table 1)
ring_damping_ratio: 0.02            # Ct as a ratio. Table 1's 2.5e7 N s/m on a 0.3 kg ring would be a 1e8 1/s overdamped mode (a 30 ns step): not used
pedestal_stiffness_n_m: 2.0e7       # Kf: bolted pedestal on a rig bed plate (assumed); the pedestal-foundation mode of the model is at ~193 Hz
pedestal_damping_ratio: 0.05        # Cf as a ratio: bolted joints 0.02-0.07 (Beards, Structural Vibration, 1996)
casing_mode_hz: 3000.0              # sets Kc = M2 (2 pi f)^2: the casing's local shell mode on a RIGID pedestal, kHz range (paper Sec. 1,
                                    # Fig. 13 ringing); on the model's own pedestal the mode lands ~1.095x higher (3285 Hz for 3000)
casing_damping_ratio: 0.02          # thin welded/riveted sheet structure 0.01-0.03 (Beards, 1996)
unbalance_grade_mm_s: 6.3           # ISO 1940-1 grade G6.3 (e * Omega in mm/s)
unbalance_phase_rad: 0.0            # angle of the unbalance from blade 0
blade_tip_radius_m: 0.125           # R of the blade tips (assumed, matches the 250 mm disk)
blade_clearance_m: 20.0e-6          # delta_c, block face to nominal tip circle at equilibrium: light rub at G6.3 (contact in ~40 % of passes)
tip_error_std_m: 10.0e-6            # blade length machining tolerance, std (ISO 2768-f: +-0.05 mm up to 30 mm... here 3 sigma = 30 um)
tip_seed: 1988                      # seed of the tip errors when they are not given explicitly
contact_stiffness_n_m: 1.0e6        # k_c: published rub models span 1e5-5e6 N/m (e.g. Muszynska 1995, Chu & Lu 2005)
contact_damping_s_m: 0.3            # chi of Hunt-Crossley: 3(1-e^2)/(4 v0), e = 0.7 nylon-steel, v0 ~ 1 m/s (Lankarani & Nikravesh 1990)
friction_coefficient: 0.2           # f: steel on nylon 0.15-0.25; rub models use 0.1-0.3
block_half_width_deg: 10.0          # angular half-width of the nylon rub block (paper Sec. 4.1); contact lasts far less
blade_phase_rad: 0.0                # angle of blade 0 at t = 0
sensor_noise_rms_m_s2: 0.002        # broadband noise of an ICP accelerometer, 0.00015-0.0005 g rms (PCB 352C33 datasheet)
sensor_gain: 1.0                    # actual / nominal sensitivity (calibrated: within a few percent)
speed_fluctuation_frac: 0.001       # peak relative speed fluctuation within a record (0.1 %); speed_hz stays the record's mean speed
speed_fluctuation_hz: 1.5           # its frequency, Hz: slow drive/load wander of a nominally constant-speed machine (assumed)
speed_fluctuation_phase_rad: 0.0
background_rms_m_s2: 0.005          # broadband structural response to flow/turbulence/drive forcing, RMS m/s^2 (datagen/sensor.py)
background_mode_a_hz: 800.0         # two structural resonances that shape it (casing/frame modes, assumed)
background_mode_b_hz: 2500.0
background_damping_ratio: 0.03
mains_hz: 50.0                      # electrical line frequency picked up by the sensor cable (50 or 60 Hz)
mains_line_m_s2: 0.001              # amplitude of the mains fundamental, m/s^2 equivalent; harmonics 2-5 random (datagen/sensor.py)
aero_bpf_m_s2: 0.0                  # aerodynamic blade-passing tone at the sensor, m/s^2 (datagen/sensor.py): none on
                                    # the paper's rig (a slow 12-blade disk in still air); rubdx adapt sets it per machine
background_shape_hz: []             # the background's spectrum as a table (Hz, log10 amplitude) in place of the two modes
background_shape_log10: []          # above: empty here; rubdx adapt fills it from a machine's healthy recordings
