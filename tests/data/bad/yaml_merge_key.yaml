# expect: merge keys (<<) are not read
triaxlab: 1
base: &b {cell_pressure: 50 kPa}
material: miho
initial: {<<: *b}
stages:
  - creep: {dq: 5 kPa, duration: 1 h}
