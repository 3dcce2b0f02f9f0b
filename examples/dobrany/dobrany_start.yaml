name: dobrany-start
description: >
  Dobrany sand (well graded sand with scattered gravel, SW): a starting point for a fit.
  Grain properties from the laboratory sheet; the stiffness and strength values are
  placeholders that the fit replaces; the viscous parameters are Toyoura sand's.
void_ratio: 0.524
d50: 0.45 mm
particle_density: 2650 kg/m^3
M: 1.6
A0: 1000
gamma_r1: 0.1 %
m0: 0.49
m1: 1.0
p_ref: 101.325 kPa
mu1: 1.068
I0: 4.0e-9
I0_pressure_unit: Pa
source:
  d50: about 0.45 mm, interpolated from the grading curve (55 % passing 0.5 mm, 20 % passing 0.25 mm)
  particle_density: specific gravity 2.65
  viscous parameters: mu1 and I0 of Toyoura sand (Table 1 of the paper); not constrained by slow monotonic tests
  gamma_r2: derived by Eq. (12) from M, e and A0
