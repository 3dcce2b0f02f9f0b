# expect: the protocol has no stages
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
stages: []
