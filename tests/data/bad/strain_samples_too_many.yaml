# expect: more than the limit of 2,000,000 a stage
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
output: {max_strain_interval: 1e-300}
stages:
  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1 %}}
