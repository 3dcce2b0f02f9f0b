triaxlab: 1
name: fig6b-toyoura-rate-jumps
description: >
  Strain-rate jump test on dense Toyoura sand at sigma3 = 400 kPa, after Enomoto
  et al. (paper, Fig. 6b). The axial strain rate varies between 0.1 and 20 times
  eps0 = 0.005 %/min. Assumed sequence (the paper gives the rate range, not the
  switch strains): eps0 to 0.5 %, 20 eps0 to 1.0 %, eps0 to 1.5 %, 0.1 eps0 to
  2.0 %, 10 eps0 to 2.5 %, eps0 to 3.0 %.
material: toyoura
path: drained
initial: {cell_pressure: 400 kPa}
solver: {accuracy: default}
output: {max_interval: 60 s}
stages:
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 0.5 %}}
  - strain_rate: {rate: 0.1 %/min, until: {axial_strain: 1.0 %}}
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 1.5 %}}
  - strain_rate: {rate: 0.0005 %/min, until: {axial_strain: 2.0 %}}
  - strain_rate: {rate: 0.05 %/min, until: {axial_strain: 2.5 %}}
  - strain_rate: {rate: 0.005 %/min, until: {axial_strain: 3.0 %}}
