"""Rule `tradeoff_figure`: tradeoff.csv -> error against wall time, one curve per knob
(edwards.tradeoff.plot_error_vs_time)."""

import logging

import pandas as pd

from edwards import tradeoff

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO, filemode="w",
                    format="%(asctime)s %(levelname)s %(message)s")
try:
    df = pd.read_csv(snakemake.input.csv, keep_default_na=True)
    tradeoff.plot_error_vs_time(df, snakemake.params.base, [snakemake.output.pdf,
                                                             snakemake.output.png])
except Exception:
    logging.getLogger("tradeoff_figure").exception("tradeoff_figure failed")
    raise
