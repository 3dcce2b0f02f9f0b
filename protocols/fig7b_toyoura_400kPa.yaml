triaxlab: 1
name: fig7b-toyoura-400kPa
description: >
  Pressure and viscosity type (paper, Fig. 7b): Toyoura sand, drained at
  sigma3 = 400 kPa, loaded at eps0 = 0.005 %/min to 1 %, then the deviatoric
  stress is suddenly raised by 20 % of sigma3 (dq = 80 kPa) and held for one
  hour. The paper prints neither the step nor the hold; both are assumed, and the
  step scales with sigma3 so that the two pressures compare like for like.
material: toyoura
path: drained
initial: {cell_pressure: 400 kPa}
solver: {accuracy: default}
stages:
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 1 %}}
  - creep: {dq: 80 kPa, duration: 1 h}
