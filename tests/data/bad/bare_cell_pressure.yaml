# expect: cell_pressure: a bare number has no unit: write it with one, e.g. '100 kPa'
triaxlab: 1
material: miho
initial: {cell_pressure: 100}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
