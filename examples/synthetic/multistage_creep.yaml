triaxlab: 1
name: synthetic-multistage-creep
description: >
  Multi-stage drained creep of the synthetic sand (Miho sand with Eq. 12) at sigma3 = 50 kPa: five load steps of
  30 kPa, each held for 20 minutes.
material: synthetic_sand.yaml
path: drained
initial: {cell_pressure: 50 kPa}
stages:
  - repeat:
      times: 5
      stages:
        - creep: {dq: 30 kPa, duration: 20 min}
