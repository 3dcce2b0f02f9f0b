triaxlab: 1
name: fig7a-toyoura-400kPa
description: >
  Pressure and viscosity type (paper, Fig. 7a): Toyoura sand, drained at
  sigma3 = 400 kPa, loaded at eps0 = 0.005 %/min (the reference rate of the
  paper's Fig. 6 for this sand) to 1 %, then the strain rate is suddenly raised
  100 times, to 0.5 %/min, up to 2 %. The paper prints no switch strain; 1 %
  is assumed.
material: toyoura
path: drained
initial: {cell_pressure: 400 kPa}
solver: {accuracy: default}
stages:
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 1 %}}
  - strain_rate: {rate: 0.5 %/min, until: {axial_strain: 2 %}}
