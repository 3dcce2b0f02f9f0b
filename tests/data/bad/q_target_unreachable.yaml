# expect: q never reaches
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - strain_rate: {rate: 0.0625 %/min, until: {q: 10 MPa}}
  - creep: {dq: 10 kPa, duration: 10 min}
