triaxlab: 1
name: dobrany-CID-200kPa
description: >
  Drained triaxial compression of Dobrany sand (SW, reconstituted by tamping) at an
  effective cell pressure of 200 kPa, void ratio 0.588 at the start of shear. The
  laboratory sheet gives no rate; a slow 0.05 %/min stands for it. The choice matters: the
  viscous part is a few per cent of q at this rate, and `triaxlab fit` reports how far each
  fitted parameter moves at 10x and 0.1x this rate. Where the rate is unknown, fit with
  model: {law: rate_independent}.
material: dobrany_start.yaml
path: drained
initial: {cell_pressure: 200 kPa}
stages:
  - strain_rate: {rate: 0.05 %/min, until: {axial_strain: 22 %}}
