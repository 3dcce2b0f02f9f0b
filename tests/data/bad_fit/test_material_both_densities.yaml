# expect: give either void_ratio or e_min
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  M: {bounds: [1.5, 2.9]}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/multistage_creep.yaml
    data: ../../../examples/synthetic/multistage_creep.csv
    material: {void_ratio: 0.6, relative_density: 50 %}
