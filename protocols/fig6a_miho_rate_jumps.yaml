triaxlab: 1
name: fig6a-miho-rate-jumps
description: >
  Strain-rate jump test on dense Miho sand at sigma3 = 50 kPa, after Enomoto et al.
  (paper, Fig. 6a). The axial strain rate varies between 0.1 and 10 times
  eps0 = 0.0625 %/min. Assumed sequence (the paper gives the rates, the creep
  stress and its duration, not the switch strains): eps0 to 0.25 %, 10 eps0 to
  0.5 %, eps0 to 0.75 %, 0.1 eps0 to 1.0 %, eps0 until q = 174.0 kPa; creep at
  q = 174.0 kPa for one hour; reloading at eps0 to 2.5 %, then 10 eps0 to 3.0 %
  and 0.1 eps0 to 3.5 %.
material: miho
path: drained
initial: {cell_pressure: 50 kPa}
solver: {accuracy: default}
output: {max_interval: 20 s}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.25 %}}
  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 0.5 %}}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 0.75 %}}
  - strain_rate: {rate: 0.00625 %/min, until: {axial_strain: 1.0 %}}
  - strain_rate: {rate: 0.0625 %/min, until: {q: 174.0 kPa}}
  - creep: {q: 174.0 kPa, duration: 1 h}
  - strain_rate: {rate: 0.0625 %/min, until: {axial_strain: 2.5 %}}
  - strain_rate: {rate: 0.625 %/min, until: {axial_strain: 3.0 %}}
  - strain_rate: {rate: 0.00625 %/min, until: {axial_strain: 3.5 %}}
