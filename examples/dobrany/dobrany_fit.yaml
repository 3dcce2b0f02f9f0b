triaxlab_fit: 1
name: dobrany
description: >
  Dobrany sand fitted to two drained compression tests (50 and 200 kPa), each up to its
  peak. The model has no dilatancy and no softening: past the peak it cannot follow the
  data, so the comparison stops there.
material: dobrany_start.yaml
parameters:
  M: {bounds: [1.0, 2.9]}
  A0: {bounds: [100, 20000], scale: log}
  gamma_r1: {bounds: [0.01 %, 100 %], scale: log}
  gamma_r2: {bounds: [0.01 %, 20 %], scale: log}
  m0: {bounds: [0.0, 1.0]}
tests:
  - name: CID-50kPa
    protocol: dobrany_CID_50kPa.yaml
    data: dobrany_CID_50kPa.csv
    material: {void_ratio: 0.524}
    columns: {axial_strain: "epax=dh/h0 [%]", cell_pressure: "sigrad' [kPa]"}
    window: {axial_strain: [0, 2.67 %]}
  - name: CID-200kPa
    protocol: dobrany_CID_200kPa.yaml
    data: dobrany_CID_200kPa.csv
    material: {void_ratio: 0.588}
    columns: {axial_strain: "epax=dh/h0 [%]", cell_pressure: "sigrad' [kPa]"}
    window: {axial_strain: [0, 6.34 %]}
options: {starts: 16, polish: 2, cross_validate: true}
source: >
  Dobrany sand data: the SoilModels laboratory protocol for sand (soilmodels.com), as
  redistributed in the repository filippo-masi/ALERT-OlekZienkiewicz-ML (file
  dataset/SoilModels-labProtocol-Sand.xlsx), MIT licence, copyright (c) 2025 Filippo Masi.
