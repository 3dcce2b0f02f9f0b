# expect: is behind the current
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.1 %}}
