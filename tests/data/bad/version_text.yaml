# expect: unsupported schema version 'one'
triaxlab: one
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
