name: synthetic-sand
description: >
  Miho sand's parameters (Table 1 of the paper) with gamma_r2 left to Eq. (12), so that
  q^s tends to M p' at large strain, and I0 read in SI: the known truth of the synthetic
  calibration example.
e_min: 0.571
e_max: 0.938
relative_density: 85.1 %
d50: 0.161 mm
particle_density: 2663 kg/m^3
M: 2.267
A0: 1105
gamma_r1: 0.20 %
m0: 0.49
m1: 1.0
p_ref: 101.325 kPa
mu1: 1.235
I0: 1.2649e-8
I0_pressure_unit: Pa
source:
  values: Miho sand, Table 1 of the paper; I0 = 4.0e-7 (p' in kPa) converted to SI
