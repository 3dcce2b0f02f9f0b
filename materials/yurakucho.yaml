name: yurakucho
description: Yurakucho sand, loose (Dr = 30.6 %), multi-stage creep at low effective stress (Towhata et al.).
e_min: 0.780
e_max: 1.268
relative_density: 30.6 %
d50: 0.240 mm
particle_density: 2700 kg/m^3
M: 2.01
A0: 2400
gamma_r1: 0.15 %
gamma_r2: 0.48 %          # as printed; Eq. (12) gives 0.46 %, so q^s/p' tends to 2.10 before the M p' cap
m0: 0.49
m1: 1.0
p_ref: 101.325 kPa
mu1: 1.428
I0: 4.0e-7
I0_pressure_unit: Pa
source:
  table: Table 1 of the paper (e_min, e_max, Dr, d, rho_s, M, A0, gamma_r1, gamma_r2, I0, mu1)
  m0: not printed; 0.49, the small-strain exponent of Oztoprak & Bolton's G0 fit
  m1: 1, forced by Eq. (12) so that q^s -> M p' at large strain
  p_ref: standard atmospheric pressure
  I0_printed: 4.0e-7
  I0_reading: >
    Pa (Eq. (4) in SI). Evidence: Fig. 4a shows q^v/q^s_c -> 0 below 1e-5 1/s at
    50-1000 kPa (SI: at most 0.2 %; kPa reading: 1-5 %), and the conclusions call the
    viscous part negligible up to 1e-4 1/s at laboratory stresses (SI: at most 1.7 %;
    kPa reading: 11-38 %). Against it: the text's "I of about 1e-8 in ordinary tests".
