# expect: p' is constant on a constant_p path
triaxlab: 1
material: miho
path: constant_p
initial: {p: 50 kPa}
stages:
  - strain_rate: {rate: 0.1 %/min, until: {p: 60 kPa}}
