"""Write rate_jumps.csv and multistage_creep.csv: the two protocols run with Miho sand's own
parameters, read every 10 s like a data logger, with 0.5 % noise on q and 1e-5 on axial strain."""

import sys
from pathlib import Path

import numpy as np

from triaxlab.calibration.synthetic import add_noise, logger_readings, write_gdslab_csv
from triaxlab.protocol import load_protocol

here = Path(__file__).resolve().parent
seed = int(sys.argv[1]) if len(sys.argv) > 1 else 1
rng = np.random.default_rng(seed)
for name in ("rate_jumps", "multistage_creep"):
    readings = add_noise(logger_readings(load_protocol(here / f"{name}.yaml"), 10.0), rng)
    print(write_gdslab_csv(readings, here / f"{name}.csv", test_name=name))
