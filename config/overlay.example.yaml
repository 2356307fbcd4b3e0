# An overlay: settings merged key by key onto config/config.yaml (nested blocks too), e.g.
#
#   snakemake --cores 2 --configfile config/overlay.example.yaml
#
# Only the keys given change; everything else keeps the value of config/config.yaml. Here the
# smoke scene's fits get 500 bootstrap replicates and the report's shape distances 100: after
# a run of the smoke scene this reruns the DEM fits, figs. 4 and 5 and the report, and no
# packing, table or theory solve (README, "Rerunning after a change").
scene: smoke
scenes:
  smoke:
    fit:
      n_bootstrap: 500
    report:
      n_bootstrap: 100
