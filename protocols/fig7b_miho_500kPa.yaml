triaxlab: 1
name: fig7b-miho-500kPa
description: >
  Pressure and viscosity type (paper, Fig. 7b): Miho sand, drained at
  sigma3 = 500 kPa, loaded at eps0 = 0.0625 %/min to 1 %, then the deviatoric
  stress is suddenly raised by 20 % of sigma3 (dq = 100 kPa) and held for one
  hour. The paper prints neither the step nor the hold; both are assumed, and the
  step scales with sigma3 so that the two pressures compare like for like.
material: miho
path: drained
initial: {cell_pressure: 500 kPa}
solver: {accuracy: default}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}
  - creep: {dq: 100 kPa, duration: 1 h}
