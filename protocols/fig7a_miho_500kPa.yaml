triaxlab: 1
name: fig7a-miho-500kPa
description: >
  Pressure and viscosity type (paper, Fig. 7a): Miho sand, drained at
  sigma3 = 500 kPa, loaded at eps0 = 0.0625 %/min (the reference rate of the
  paper's Fig. 6 for this sand) to 1 %, then the strain rate is suddenly raised
  100 times, to 6.25 %/min, up to 2 %. The paper prints no switch strain; 1 %
  is assumed.
material: miho
path: drained
initial: {cell_pressure: 500 kPa}
solver: {accuracy: default}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}
  - strain_rate: {rate: 6.25 %/min, until: {axial_strain: 2 %}}
