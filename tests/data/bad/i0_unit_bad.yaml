# expect: expected one of Pa, kPa
triaxlab: 1
material: {base: miho, I0_pressure_unit: MPa}
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.5 %}}
  - creep: {dq: 10 kPa, duration: 10 min}
