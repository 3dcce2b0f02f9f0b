name: miho
description: Miho sand, dense (Dr = 85.1 %), strain-rate jump tests at 50 kPa (Enomoto et al.).
e_min: 0.571
e_max: 0.938
relative_density: 85.1 %
d50: 0.161 mm
particle_density: 2663 kg/m^3
M: 2.267
A0: 1105
gamma_r1: 0.20 %
gamma_r2: 0.51 %
m0: 0.49
m1: 1.0
p_ref: 101.325 kPa
mu1: 1.235                # below mu_s = M/sqrt(3) = 1.309: the viscous term changes sign once mu_m > mu1
I0: 4.0e-7
I0_pressure_unit: kPa
source:
  table: Table 1 of the paper (e_min, e_max, Dr, d, rho_s, M, A0, gamma_r1, gamma_r2, I0, mu1)
  m0: not printed; 0.49, the small-strain exponent of Oztoprak & Bolton's G0 fit
  m1: 1, forced by Eq. (12) so that q^s -> M p' at large strain
  p_ref: standard atmospheric pressure
  I0_printed: 4.0e-7
  I0_reading: >
    kPa (p' in kPa in Eq. (4) when I0 was fitted, so I0_SI = 4.0e-7/sqrt(1000)).
    Evidence: Fig. 6a shows strong Isotach jumps at 50 kPa between 0.1 and 10 times
    0.0625 %/min, about 20 kPa with this reading and under 1 kPa with the SI reading.
