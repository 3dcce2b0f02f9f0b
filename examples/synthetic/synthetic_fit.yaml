triaxlab_fit: 1
name: synthetic-miho
description: >
  Four parameters of Miho sand recovered from a rate-jump test and a multi-stage creep
  test made by triaxlab itself (make_data.py), read from GDSLAB-style exports.
material: synthetic_sand.yaml
parameters:
  M: {bounds: [1.5, 2.9]}
  A0: {bounds: [300, 5000], scale: log}
  gamma_r1: {bounds: [0.02 %, 2 %], scale: log}
  I0: {bounds: [1e-10, 1e-6], scale: log}
tests:
  - name: rate-jumps
    protocol: rate_jumps.yaml
    data: rate_jumps.csv
  - name: creep
    protocol: multistage_creep.yaml
    data: multistage_creep.csv
options: {starts: 16, polish: 2}
