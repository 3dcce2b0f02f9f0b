triaxlab: 1
name: rate-jump-10x
description: >
  Base protocol of the rate-effect study: loading at 0.0625 %/min to 1 %, then a
  sudden 10x rate increase to 1.5 %. The index column q_jump_1 is the relative
  jump of q at that rate change.
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 1 %}}
  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 1.5 %}}
