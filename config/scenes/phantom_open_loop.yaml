name: phantom_open_loop
description: >
  Paper section 6.2: the open-loop Phantom Premium 1.5 (first joint), no virtual environment
  (written as a spring-damper with K = B = 0), excited by the motor with a chirp force from
  0.1 to 25 Hz, for the five-run system identification that gave m = 94 g, b = 0.10 N s/m,
  k < 1 N/m. The device is the identified one; position noise of 0.5 um (our choice) makes
  the five runs differ as real runs do. The chirp amplitude (0.01 N peak, our choice) keeps
  the free mass within about 0.25 m of its start and still moves it 4 um at 25 Hz.
device: {mass_kg: 0.094, damping_Ns_per_m: 0.10}
environment: {type: spring_damper, stiffness_N_per_m: 0.0, damping_Ns_per_m: 0.0}
render: {sample_period_s: 0.001}
effects:
  sampling: {}
  noise: {std_m: 5.0e-7}
excitation: {type: chirp, amplitude_N: 0.01, duration_s: 60.0, f_start_hz: 0.1, f_stop_hz: 25.0, seed: 11}
band: {omega_min_rad_s: 0.6, omega_max_rad_s: 160.0}
