"""Regenerate ``tests/data/isotropic_reference.npz``: a small packing of the isotropic loading
(``stress_ratio = 1``), against which the DEM protocol is compared bit for bit (a regression
pin of the whole driver).

Run ``python tests/make_isotropic_reference.py`` only when the DEM is changed on purpose (then
every packing changes too).
"""

from pathlib import Path

import numpy as np

from edwards import dem

#: The reference packing's arguments (n_grains, diameter_min, diameter_max, pressure, seed).
ARGS = (200, 1.0, 1.5, 1e-3, 5)
PATH = Path(__file__).with_name("data") / "isotropic_reference.npz"


def main():
    pk = dem.pack(*ARGS).packing
    np.savez_compressed(
        PATH,
        positions=pk.positions,
        radii=pk.radii,
        walls=pk.walls,
        residual_force=pk.residual_force,
        contact_i=pk.contact_i,
        contact_j=pk.contact_j,
        contact_overlap=pk.contact_overlap,
        fire_steps=pk.attrs["fire_steps"],
        pressure=pk.attrs["pressure"],
    )


if __name__ == "__main__":
    main()
