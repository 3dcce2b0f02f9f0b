# expect: expected a list of stages
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages: {creep: {dq: 1 kPa, duration: 1 s}}
