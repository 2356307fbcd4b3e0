# Which scene `snakemake` builds; pick another with `--config scene=NAME`.
scene: paper

# Scenes: everything that sets the physics and the sample sizes of one study.
# Outputs go under results/<scene>/, logs under logs/<scene>/, timings under benchmarks/<scene>/.
scenes:
  paper:
    # The paper's DEM: 17,000 discs, diameters uniform in [1.0, 1.5], hard-walled square cell.
    n_grains: 17000
    diameter_min: 1.0
    diameter_max: 1.5
    seeds: [1, 2, 3, 4, 5, 6, 7, 8]
    pressure: 1.0e-4            # target isotropic pressure P/k (dimensionless in 2-D)
    force_tolerance: 1.0e-9     # blocked: max |net force| <= this x mean contact force
    pressure_tolerance: 1.0e-6  # blocked: |P / pressure - 1| <= this
    boundary_width: 4.0         # discarded layer along each wall, in mean diameters
    loadings: [isotropic]       # one transport solve per name (see `loadings:` below)
    theory:
      n_fabrics: 20000
      n_loads: 128
    fit:
      n_bootstrap: 1000
  smoke:
    # A quick look and the scene the tests run: the whole workflow in about a minute.
    n_grains: 600
    diameter_min: 1.0
    diameter_max: 1.5
    seeds: [1, 2]
    pressure: 1.0e-3
    force_tolerance: 1.0e-9
    pressure_tolerance: 1.0e-6
    boundary_width: 4.0
    loadings: [isotropic, compressed_x]
    theory:
      n_fabrics: 2000
      n_loads: 16
      max_iterations: 60
    fit:
      n_bootstrap: 200

# Mechanical loadings for the transport equation: the target ratio <w_x>/<w_y>.
# ratio 1 is the paper's isotropic case; the solver finds the Lagrange multipliers.
loadings:
  isotropic:
    ratio: 1.0
  compressed_x:
    ratio: 1.5

# DEM integrator settings shared by all scenes (see README, "The DEM engine").
dem:
  dt_max: 0.5
  max_steps: 3000000
