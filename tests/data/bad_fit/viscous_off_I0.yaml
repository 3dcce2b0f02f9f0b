# expect: is not read by the law every test runs
triaxlab_fit: 1
name: bad
material: ../../../examples/synthetic/synthetic_sand.yaml
parameters:
  I0: {bounds: [1e-10, 1e-6], scale: log}
tests:
  - name: creep
    protocol: ../../../examples/synthetic/../../tests/data/bad_fit/rate_independent.yaml
    data: ../../../examples/synthetic/rate_jumps.csv
