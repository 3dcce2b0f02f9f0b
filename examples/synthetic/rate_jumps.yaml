triaxlab: 1
name: synthetic-rate-jumps
description: >
  Drained compression of the synthetic sand (Miho sand with Eq. 12) at sigma3 = 50 kPa with strain-rate jumps
  (x10 up, back, x0.1 down, back), carried to 8 % axial strain, where q approaches M p'.
material: synthetic_sand.yaml
path: drained
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1.0 %}}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1.5 %}}
  - strain_rate: {rate: 0.00625 %/min, until: {axial_strain: 1.75 %}}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 8 %}}
