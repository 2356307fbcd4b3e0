"""Read one scene's results and compare the DEM with the theory, through edwards.open_results.

    python examples/read_results.py results/smoke      # after: snakemake --cores 2 --config scene=smoke

Prints the scene's sample sizes, the DEM's sigma (Gaussian parameter of the paper's P_s form)
and beta per coordination number Z with 95% intervals beside the paper's 1/Z and 2Z - 4, the
theory's sigma and beta (paper's mode), the mean of P_t from the theory's density and its
coordinates, P_f at a few forces for the DEM (fig. 1's plotted numbers) and the theory, and the
report's verdict counts.
"""

import sys

import numpy as np

import edwards


def main(path: str) -> None:
    res = edwards.open_results(path)
    grains, fits = res.grains, res.fits
    print(f"scene {res.scene}: {len(res.seeds)} packings, {len(grains)} interior grains, "
          f"{int((~grains['rattler']).sum())} non-rattlers")

    print("DEM by Z          sigma [95%]               paper 1/Z   beta [95%]              paper 2Z-4")
    for z in ("3", "4", "5"):
        s, b = fits.estimate("sigma", z), fits.estimate("beta", z)
        print(f"  Z = {z} (n = {s.n:4d})  {s.value:.4f} [{s.ci95[0]:.4f}, {s.ci95[1]:.4f}]"
              f"   {1 / int(z):.4f}      {b.value:.3f} [{b.ci95[0]:.3f}, {b.ci95[1]:.3f}]"
              f"   {2 * int(z) - 4}")

    th = res.theory()                       # isotropic loading, the paper's separable mode
    print(f"theory ({th.loading}, {th.mode}, converged {th.converged} in {th.iterations} "
          f"iterations): sigma = {th.sigma['mle']:.4f}, beta (lsq_log) = {th.beta['lsq_log']:.3f}")
    d = res.densities(th.loading, th.mode)
    pt = d["P_t"]
    mean_t = float(np.sum(pt["centre"] * pt["density"] * (pt["hi"] - pt["lo"])))
    print(f"theory <t/<t>> from P_t and its bins: {mean_t:.4f} (1 up to binning)")

    fig1 = res.figure("fig1_force_distribution")
    dem = fig1[(fig1.panel == "P_f") & (fig1.curve == "DEM")]
    pf = d["P_f"]
    print("f/<f>   P_f DEM (+- 1 s.e.)   P_f theory")
    for f in (0.05, 0.5, 1.0, 2.0, 3.0):
        i = int(np.argmin(np.abs(dem["x"].to_numpy() - f)))
        j = int(np.searchsorted(pf["hi"].to_numpy(), dem["x"].iloc[i]))
        print(f"  {dem['x'].iloc[i]:.3f}  {dem['y'].iloc[i]:.4f} (+- {dem['yerr'].iloc[i]:.4f})"
              f"      {pf['density'].iloc[j]:.4f}")

    counts = res.claims.query("counts")["verdict"].value_counts()
    print("report verdicts (claim rows that count for the summary):",
          ", ".join(f"{v} {n}" for v, n in counts.items()))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/smoke")
