# expect: loss is one of
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  M: {bounds: [1.5, 2.9]}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/multistage_creep.yaml
    data: ../../../examples/synthetic/multistage_creep.csv
options: {loss: l1}
