# expect: unpaired surrogate
triaxlab: 1
name: "a\ud800b"
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: 5 kPa, duration: 1 min}
