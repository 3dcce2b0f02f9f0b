# expect: did you mean 'rate_independent'
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
model: {law: rate_indepedent}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
