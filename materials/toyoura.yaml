name: toyoura
description: Toyoura sand, dense (Dr = 87.5 %), strain-rate jump tests at 400 kPa (Enomoto et al.).
e_min: 0.678
e_max: 0.992
relative_density: 87.5 %
d50: 0.196 mm
particle_density: 2640 kg/m^3
M: 1.82
A0: 1600
gamma_r1: 0.10 %
gamma_r2: 0.33 %
m0: 0.49
m1: 1.0
p_ref: 101.325 kPa
mu1: 1.068
I0: 4.0e-9
I0_pressure_unit: Pa
source:
  table: Table 1 of the paper (e_min, e_max, Dr, d, rho_s, M, A0, gamma_r1, gamma_r2, I0, mu1)
  m0: not printed; 0.49, the small-strain exponent of Oztoprak & Bolton's G0 fit
  m1: 1, forced by Eq. (12) so that q^s -> M p' at large strain
  p_ref: standard atmospheric pressure
  I0_printed: 4.0e-9
  I0_reading: >
    Pa (Eq. (4) in SI). Evidence: Fig. 6b shows only a weak rate effect at 400 kPa up
    to 20 times 0.005 %/min: a few per cent with this reading, about 100 % with the kPa
    reading.
