triaxlab: 1
name: dobrany-CID-50kPa
description: >
  Drained triaxial compression of Dobrany sand (SW, reconstituted by tamping) at an
  effective cell pressure of 50 kPa, void ratio 0.524 at the start of shear. The
  laboratory sheet gives no rate; a slow 0.05 %/min stands for it (the viscous part is
  negligible at this rate, so the choice does not change q).
material: dobrany_start.yaml
path: drained
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.05 %/min, until: {axial_strain: 24 %}}
