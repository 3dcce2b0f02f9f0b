# expect: d50: a bare number has no unit: write it with one, e.g. '0.2 mm'
triaxlab: 1
material: {base: miho, d50: 0.2}
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
