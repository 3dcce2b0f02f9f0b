# expect: YAML tags such as '!kpa' are not read
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages:
  - creep: {dq: !kpa 50, duration: 1 h}
