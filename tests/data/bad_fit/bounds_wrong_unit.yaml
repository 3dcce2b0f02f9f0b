# expect: expected a plain number or a percentage
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  gamma_r1: {bounds: [0.01 %, 2 kPa]}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/multistage_creep.yaml
    data: ../../../examples/synthetic/multistage_creep.csv
