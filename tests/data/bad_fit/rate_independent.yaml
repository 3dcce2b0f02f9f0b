triaxlab: 1
material: miho
model: {viscous: false}
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 8 %}}
